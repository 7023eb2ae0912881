"""How a model's element functions are evaluated: compiled C called through ctypes, or
CasADi's virtual machine mapped over the elements, and the back end (compiled loops or
numpy) that assembles the residual, tangent and stresses from them.

:class:`Evaluation` is built from a :class:`.model.BeamModel` and read by it; asking for
compiled functions where compiling fails is not an error: the evaluation falls back to
the VM, records why in ``fallback`` and warns once per function.
"""
from __future__ import annotations

import warnings
from functools import cached_property
from typing import TYPE_CHECKING

import casadi as ca

from .codegen import CompileError, NativeFunction
from .element_functions import adjoint_hessian

if TYPE_CHECKING:
    from .assembly import CompiledAssembly, NumpyAssembly
    from .model import BeamModel


class Evaluation:
    """The numeric element functions of one model and what assembles them.

    compile: evaluate them as compiled C (:mod:`.codegen`); fallback: why compiling
    failed (None while it has not), in which case they run in CasADi's VM.
    """

    def __init__(self, model: "BeamModel", compile: bool):
        self.model = model
        self.compile = compile
        self.fallback: str | None = None

    @property
    def compiled(self) -> bool:
        """Whether numeric functions are compiled: asked for and not fallen back."""
        return self.compile and self.fallback is None

    def evaluated(self, function: ca.Function, count: int):
        """``function`` mapped over ``count`` instances: compiled and called through ctypes
        (:class:`.codegen.NativeFunction`) when compiling, else in CasADi's VM."""
        if self.compiled:
            try:
                return NativeFunction(function)
            except CompileError as err:
                self._fall_back(err, "evaluating element functions in CasADi's virtual "
                                     "machine instead")
        return function.map(count)

    def _fall_back(self, err: CompileError, instead: str) -> None:
        self.fallback = str(err)
        warnings.warn(f"solver.compile: {err}; {instead}", RuntimeWarning, stacklevel=4)

    @cached_property
    def tangent(self) -> ca.Function:
        """The element tangent (forces and stiffness) over all elements."""
        return self.evaluated(self.model.element_functions.tangent, self.model.n_elements)

    @cached_property
    def forces(self) -> ca.Function:
        """The element elastic forces over all elements."""
        return self.evaluated(self.model.element_functions.elastic_forces,
                              self.model.n_elements)

    @cached_property
    def stress(self) -> ca.Function:
        """The element generalized stresses over all elements."""
        return self.evaluated(self.model.element_functions.stress, self.model.n_elements)

    @cached_property
    def adjoint_hessian(self) -> ca.Function:
        """d^2 (lam . Q_k) / de^2 over all elements
        (:func:`.element_functions.adjoint_hessian`), built on first use: only an inverse
        solve with exact second derivatives needs it."""
        return self.evaluated(adjoint_hessian(self.model.elastic), self.model.n_elements)

    @cached_property
    def assembly(self) -> "CompiledAssembly | None":
        """The compiled gather-evaluate-scatter of the residual and tangent
        (:class:`.assembly.CompiledAssembly`), or None in the VM."""
        if not isinstance(self.tangent, NativeFunction):
            return None
        from .assembly import CompiledAssembly
        try:
            return CompiledAssembly(self.model)
        except CompileError as err:
            self._fall_back(err, "assembling in numpy from the mapped functions instead")
            return None

    @cached_property
    def numpy_assembly(self) -> "NumpyAssembly":
        from .assembly import NumpyAssembly
        return NumpyAssembly(self.model)

    @property
    def backend(self) -> "CompiledAssembly | NumpyAssembly":
        """What evaluates the residual, tangent and stresses: the compiled loops, or numpy
        over the mapped functions."""
        return self.assembly if self.assembly is not None else self.numpy_assembly

    def prepare(self) -> None:
        """Build (and compile) every function now, not on first use."""
        for name in ("tangent", "forces", "stress", "assembly"):
            getattr(self, name)
