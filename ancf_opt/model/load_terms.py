"""The loads of a model as its back ends see them: where each load's parameters sit in
u, the constant matrix of the loads independent of the configuration, and the
configuration-dependent blocks batched by their functions (:mod:`.loads`), with their
numeric evaluation in numpy. The numpy, symbolic and compiled back ends all loop over
these batches; none of them knows a load kind."""
from __future__ import annotations

from functools import cached_property
from typing import Callable

import casadi as ca
import numpy as np

from ..loads.routing import Cable
from ..loads import Batch, CableLoad, Load, Mesh, batch_blocks


class LoadTerms:
    """The loads (in u's order) on a mesh; ``evaluate(function, count)`` gives a
    function as evaluated (compiled, or mapped over ``count`` instances); ``constant``
    overrides the constant matrix (the planar twin keeps the 3D one's rows)."""

    def __init__(self, loads: list[Load], mesh: Mesh,
                 evaluate: Callable[[ca.Function, int], object],
                 constant: np.ndarray | None = None):
        self.loads, self.mesh, self.evaluate = loads, mesh, evaluate
        if constant is not None:
            self.constant = constant

    @property
    def n_parameters(self) -> int:
        """Entries of the load vector u."""
        return sum(load.n_parameters for load in self.loads)

    @cached_property
    def load_slices(self) -> list[slice]:
        """Where each load's parameters sit in u."""
        ends = np.cumsum([load.n_parameters for load in self.loads], dtype=int)
        return [slice(int(end) - load.n_parameters, int(end))
                for end, load in zip(ends, self.loads)]

    @cached_property
    def constant(self) -> np.ndarray:
        """(n_coords, n_load_parameters): dQ_ext/du of the loads independent of e (forces,
        gravity), zero for the configuration-dependent loads."""
        out = np.zeros((self.mesh.n_coordinates, self.n_parameters))
        for load, part in zip(self.loads, self.load_slices):
            for block in load.constant_blocks(self.mesh, np.arange(part.start, part.stop)):
                out[np.ix_(block.dofs, block.slots)] += block.matrix
        return out

    @cached_property
    def batches(self) -> tuple[Batch, ...]:
        """The configuration-dependent blocks of all loads, batched by their functions."""
        return batch_blocks([(k, block) for k, (load, part) in
                             enumerate(zip(self.loads, self.load_slices))
                             for block in load.blocks(self.mesh,
                                                      np.arange(part.start, part.stop))])

    @cached_property
    def numeric(self) -> list[tuple]:
        """Per batch: (residual, tangent, parameter Jacobian) as evaluated: compiled, or
        mapped over its blocks."""
        return [tuple(self.evaluate(f, batch.count) for f in (
            batch.functions.residual, batch.functions.tangent,
            batch.functions.parameter_jacobian)) for batch in self.batches]

    @cached_property
    def hessians(self) -> list:
        """Per batch: d^2 (lam . R) / d[q; parameters]^2 (:attr:`.TermFunctions.hessian`)
        as evaluated; built on first use (an inverse solve's second derivatives)."""
        return [self.evaluate(batch.functions.hessian, batch.count) for batch in self.batches]

    def residual(self, e: np.ndarray, u: np.ndarray, with_tangent: bool):
        """-Q_ext (n_coords,) [N, N m] at full coordinates e under u and, if asked, the
        values of d(-Q_ext)/de of the configuration-dependent loads in the order of the
        tangent pattern (flat; else None)."""
        r = -(self.constant @ u)
        values = []
        for batch, (residual, tangent, _) in zip(self.batches, self.numeric):
            inputs = (e[batch.dofs].T, batch.geometry.T, u[batch.slots].T)
            if with_tangent:
                rb, kb = tangent(*inputs)
                values.append(np.asarray(kb).ravel(order="F"))
            else:
                rb = residual(*inputs)
            np.add.at(r, batch.dofs.T, np.asarray(rb))
        return r, (np.concatenate(values) if values else np.zeros(0)) if with_tangent else None

    def matrix(self, e: np.ndarray) -> np.ndarray:
        """dQ_ext/du (n_coords, n_parameters) at full coordinates e: Q_ext = matrix @ u
        (every load is linear in its parameters)."""
        out = self.constant.copy()
        for batch, (_, _, parameters) in zip(self.batches, self.numeric):
            n, k = batch.dofs.shape
            m = batch.slots.shape[1]
            jac = np.asarray(parameters(e[batch.dofs].T, batch.geometry.T, np.zeros((m, n))))
            # (k, m n) -> (n, k, m): dR/du of each block, R = -Q_ext.
            blocks = jac.reshape(k, n, m).transpose(1, 0, 2)
            np.add.at(out, (batch.dofs[:, :, None], batch.slots[:, None, :]), -blocks)
        return out

    @cached_property
    def _cable_loads(self) -> list[int]:
        return [k for k, load in enumerate(self.loads) if isinstance(load, CableLoad)]

    @property
    def cables(self) -> list[Cable]:
        """The cables of the cable loads, in order."""
        return [self.loads[k].cable for k in self._cable_loads]

    @cached_property
    def cable_slots(self) -> np.ndarray:
        """(n_cables,) index in u of every cable's tension, in the order of the cables."""
        return np.array([self.load_slices[k].start for k in self._cable_loads], dtype=int)

    @cached_property
    def _measures(self) -> list[tuple[Batch, ca.Function]]:
        """The batches that have a measure, with it mapped over their blocks (once)."""
        return [(batch, batch.functions.measure.map(batch.count)) for batch in self.batches
                if batch.functions.measure is not None]

    def cable_lengths(self, e: np.ndarray) -> np.ndarray:
        """(n_cables,) length l(q) [m] of every cable at full coordinates e, in the order
        of the cable loads: the sum of its pieces' measures."""
        per_load = np.zeros(len(self.loads))
        for batch, measure in self._measures:
            values = measure(e[batch.dofs].T, batch.geometry.T)
            np.add.at(per_load, batch.loads, np.asarray(values).ravel())
        return per_load[self._cable_loads]

    def prepare(self) -> None:
        """Build (and compile) the numeric functions now."""
        self.constant
        self.numeric
