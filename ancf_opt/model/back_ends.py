"""What evaluates a model: the compiled loops of :mod:`.assembly` where its element
functions run as compiled C, numpy over CasADi's virtual machine otherwise (or where the
loops do not compile), and the symbolic residual of :mod:`.symbolic`. Built from the
model's data (:class:`.dofs.Discretization`, :class:`.evaluation.Evaluation`,
:class:`.load_terms.LoadTerms`), never from the model itself."""
from __future__ import annotations

from functools import cached_property

import casadi as ca

from .assembly import CompiledAssembly, NumpyAssembly
from .codegen import CompileError
from .dofs import Discretization
from .evaluation import Evaluation
from .load_terms import LoadTerms
from .symbolic import residual_function


class BackEnds:
    """The back ends of one model, each built on first use."""

    def __init__(self, mesh: Discretization, evaluation: Evaluation, load_terms: LoadTerms):
        self.mesh = mesh
        self.evaluation = evaluation
        self.load_terms = load_terms

    @cached_property
    def assembly(self) -> CompiledAssembly | None:
        """The compiled gather-evaluate-scatter of the residual and tangent, or None in
        the VM or where its loops do not compile (the evaluation then records why)."""
        if not self.evaluation.native:
            return None
        try:
            return CompiledAssembly(self.mesh, self.evaluation, self.load_terms)
        except CompileError as err:
            self.evaluation.fall_back(err, "assembling in numpy from the mapped functions "
                                           "instead")
            return None

    @cached_property
    def numpy(self) -> NumpyAssembly:
        """The numpy back end (also the reference the compiled one is tested against)."""
        return NumpyAssembly(self.mesh, self.evaluation, self.load_terms)

    @property
    def active(self) -> CompiledAssembly | NumpyAssembly:
        """What evaluates the residual, tangent and stresses: the compiled loops, or
        numpy over the mapped functions."""
        return self.assembly if self.assembly is not None else self.numpy

    @cached_property
    def residual_function(self) -> ca.Function:
        """R(p, u) (MX Function) = Q_k(p) - Q_ext(p, u) on the free coordinates."""
        return residual_function(self.mesh, self.evaluation.functions, self.load_terms)
