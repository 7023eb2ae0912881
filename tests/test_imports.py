"""The package's architecture from its imports (issue 35): layer subpackages, no import
circle, no arrow up a layer, the drawing in docs/ current. (0.17's forwarding of the
0.16 module paths ended in 0.18.0, as announced.)"""
import ast
import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
import import_graph  # noqa: E402  (tests/ is no package)

DOCS = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def test_no_import_circle_and_no_arrow_up_a_floor():
    found = import_graph.arrows()
    assert import_graph.circles(found) == []
    assert [f"{a.source}:{a.line} -> {a.target}" for a in import_graph.upward(found)] == []


def test_every_module_sits_in_a_subpackage_that_stands_on_a_floor():
    packages = {import_graph.package_of(m) for m in import_graph.modules()} - {None}
    for name in sorted(packages):
        import_graph.floor(name)   # KeyError names a package no floor holds


def test_every_subpackage_says_what_it_owns_and_what_it_may_import():
    for path in sorted(import_graph.PACKAGE.glob("*/__init__.py")):
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        assert len(doc.split()) >= 20, path
        assert "import" in doc, f"{path}: says nothing of what it may import"


def test_the_independent_references_import_nothing_of_the_solvers():
    harnesses = {"ancf_opt.validation.termination"}   # runs the solver against them
    leaks = [f"{a.source} -> {a.target}" for a in import_graph.arrows()
             if a.source.startswith("ancf_opt.validation.") and a.source not in harnesses
             and not a.target.startswith("ancf_opt.validation")]
    assert leaks == []


def test_the_drawing_in_docs_is_current():
    assert DOCS.read_text() == import_graph.drawing(), \
        "run: python3 tests/import_graph.py > docs/architecture.md"


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "ancf_opt"
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_the_check_finds_a_circle_through_a_type_checking_import(tmp_path):
    root = _package(tmp_path, {
        "__init__.py": "", "model/__init__.py": "", "statics/__init__.py": "",
        "model/beam.py": "from .assembly import Assembly\n",
        "model/assembly.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                             "    from .beam import BeamModel\n",
        "statics/forward.py": "def solve():\n    from ..model import beam\n"})
    found = import_graph.arrows(root)
    assert import_graph.circles(found) == [["ancf_opt.model.assembly", "ancf_opt.model.beam"]]
    assert import_graph.upward(found) == []


def test_the_check_finds_an_import_up_a_floor_even_inside_a_function(tmp_path):
    root = _package(tmp_path, {
        "__init__.py": "", "model/__init__.py": "", "statics/__init__.py": "",
        "statics/forward.py": "", "element/__init__.py": "",
        "model/beam.py": "def later():\n    from ..statics.forward import solve\n",
        "element/kinematics.py": "from ..targets import shape\n",
        "targets/__init__.py": "", "targets/shape.py": ""})
    bad = import_graph.upward(import_graph.arrows(root))
    assert [(a.source, a.target, a.module_level) for a in bad] == [
        ("ancf_opt.element.kinematics", "ancf_opt.targets.shape", True),   # a neighbour
        ("ancf_opt.model.beam", "ancf_opt.statics.forward", False)]

