"""The import paths of 0.16, kept for one version (0.17) as deprecated re-exports.

Issue 35 moved the top-level modules into layer subpackages (``ancf_opt.forward`` is now
``ancf_opt.statics.forward``, and so on: :data:`MOVED`). Importing an old path still
works and warns (DeprecationWarning) with the new one; the names are the new module's.
Old modules whose path is now a package (``ancf_opt.element``, ``ancf_opt.output``)
forward their names from the package's ``__getattr__`` (:func:`forwarding`). Both go in
0.18.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from types import ModuleType

MOVED = {f"ancf_opt.{old}": f"ancf_opt.{new}" for old, new in {
    "errors": "core.errors", "options": "core.options", "arguments": "core.arguments",
    "interrupts": "core.interrupts", "elastic": "element.elastic",
    "element_functions": "element.element_functions",
    "section_integral": "element.section_integral", "material": "element.material",
    "cross_section": "element.cross_section", "cables": "loads.routing",
    "dofs": "model.dofs", "assembly": "model.assembly", "evaluation": "model.evaluation",
    "load_terms": "model.load_terms", "symbolic": "model.symbolic",
    "codegen": "model.codegen", "planar": "model.planar", "strain": "model.strain",
    "forward": "statics.forward", "load_path": "statics.load_path",
    "length_control": "statics.length_control", "curvature": "statics.curvature",
    "banded": "statics.banded", "settings": "statics.settings",
    "stability": "contact.stability", "bspline": "targets.bspline",
    "target": "targets.shape", "outputs": "output.registry", "results": "output.records",
    "plots": "output.plots", "animation": "output.animation", "export": "output.export",
    "run": "cli.solve", "contact.drawing": "output.contact_drawing"}.items()}
"""Old module path -> new module path."""


def _warn(old: str, new: str) -> None:
    warnings.warn(f"{old} moved to {new} in ancf-opt 0.17; the old path goes in 0.18",
                  DeprecationWarning, stacklevel=3)


class _Forwarder(importlib.abc.Loader):
    """Loads an old path as a module that forwards every name to the new module (the new
    module itself keeps its own name and spec)."""

    def __init__(self, new: str):
        self.new = new

    def create_module(self, spec):
        return None

    def exec_module(self, module: ModuleType) -> None:
        target = importlib.import_module(self.new)
        _warn(module.__name__, self.new)
        module.__getattr__ = lambda name: getattr(target, name)
        module.__dir__ = lambda: dir(target)


class _OldPaths(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name not in MOVED:
            return None
        return importlib.util.spec_from_loader(name, _Forwarder(MOVED[name]))


def install() -> None:
    """Let the old paths be imported (once per interpreter)."""
    if not any(isinstance(finder, _OldPaths) for finder in sys.meta_path):
        sys.meta_path.append(_OldPaths())


def forwarding(package: str, module: str):
    """A package ``__getattr__`` that gives the names of ``module`` (the old module of
    the same path, now inside the package) with a DeprecationWarning."""
    def __getattr__(name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        target = importlib.import_module(module)
        if not hasattr(target, name):
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        _warn(f"{package}.{name}", f"{module}.{name}")
        return getattr(target, name)
    return __getattr__
