"""How a model's element functions are evaluated: compiled C called through ctypes, or
CasADi's virtual machine mapped over the elements.

:class:`Evaluation` is built from the element functions and the number of elements (the
model builds it and hands it to the back ends, :mod:`.back_ends`); asking for compiled
functions where compiling fails is not an error: the evaluation falls back to the VM,
records why in ``fallback`` and warns once per function.
"""
from __future__ import annotations

import warnings
from functools import cached_property

import casadi as ca

from ..element.elastic import ElasticModel
from ..element.element_functions import ElementFunctions, adjoint_hessian
from .codegen import CompileError, NativeFunction


class Evaluation:
    """The numeric element functions of one model over its ``n_elements`` elements.

    elastic: the elastic model the ``functions`` were built from (its adjoint Hessian is
    built on first use); compile: evaluate them as compiled C (:mod:`.codegen`);
    fallback: why compiling failed (None while it has not), in which case they run in
    CasADi's VM.
    """

    def __init__(self, elastic: ElasticModel, functions: ElementFunctions, n_elements: int,
                 compile: bool):
        self.elastic = elastic
        self.functions = functions
        self.n_elements = n_elements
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
                self.fall_back(err, "evaluating element functions in CasADi's virtual "
                                     "machine instead")
        return function.map(count)

    def fall_back(self, err: CompileError, instead: str) -> None:
        """Record why compiling failed and warn; what runs ``instead`` is the caller's."""
        self.fallback = str(err)
        warnings.warn(f"solver.compile: {err}; {instead}", RuntimeWarning, stacklevel=4)

    @cached_property
    def tangent(self) -> ca.Function:
        """The element tangent (forces and stiffness) over all elements."""
        return self.evaluated(self.functions.tangent, self.n_elements)

    @cached_property
    def forces(self) -> ca.Function:
        """The element elastic forces over all elements."""
        return self.evaluated(self.functions.elastic_forces, self.n_elements)

    @cached_property
    def stress(self) -> ca.Function:
        """The element generalized stresses over all elements."""
        return self.evaluated(self.functions.stress, self.n_elements)

    @cached_property
    def adjoint_hessian(self) -> ca.Function:
        """d^2 (lam . Q_k) / de^2 over all elements
        (:func:`.element_functions.adjoint_hessian`), built on first use: only an inverse
        solve with exact second derivatives needs it."""
        return self.evaluated(adjoint_hessian(self.elastic), self.n_elements)

    @property
    def n_stresses(self) -> int:
        """Generalized stresses per element (all its strain groups)."""
        return self.functions.stress.size1_out(0)

    @property
    def native(self) -> bool:
        """Whether the element functions run as compiled C (so can the assembly loops)."""
        return isinstance(self.tangent, NativeFunction)

    def prepare(self) -> None:
        """Build (and compile) every function now, not on first use."""
        for name in ("tangent", "forces", "stress"):
            getattr(self, name)
