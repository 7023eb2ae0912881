"""The back ends of a BeamModel: residual, tangent and stresses. The compiled one runs
loops that gather the element coordinates from the full vector and add forces and
stiffness straight into the residual and the band
(:meth:`.codegen.NativeFunction.assembly`); the numpy one evaluates the mapped functions
(CasADi's VM) and adds their outputs with numpy.

One call for the elements and one per load batch (:attr:`.LoadTerms.batches`: the
moments, each kind of cable piece, ...; their parameters are an input); the constant
loads are one matrix product. It reads the model's public index maps only.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .model import BeamModel


class CompiledAssembly:
    """The compiled loops of one model, bound to its index arrays and buffers."""

    def __init__(self, model: "BeamModel"):
        self.model = model
        dofs, free, free_map = model.element_dofs, model.free_map.index, model.free_map
        pattern = model.band_pattern
        keep, entry_weights = pattern.keep, pattern.entry_weights
        band_positions = np.full(keep.size, -1, dtype=np.int64)
        band_positions[keep] = pattern.flat

        def weights(rows, entries=None):
            """The scatter weights of a block: the free map's W of its rows, and of the
            tangent entries (slice of the pattern) W[row] W[col]; None for a plain map."""
            if free_map.plain:
                return [None] if entries is None else [None, None]
            row_weights = free_map.weight[rows]
            return [row_weights] if entries is None else [row_weights, entry_weights[entries]]

        size = model.coordinates_per_element
        offset = model.n_elements * size * size
        self.e = model.reference_coordinates.copy()
        self.de = np.zeros_like(self.e)
        elements = [self.e, np.asfortranarray(model.element_reference),
                    np.asfortranarray(model.properties.T)]
        self.element_tangent = model.evaluation.tangent.assembly(
            model.n_elements, [dofs, None, None, None], [free[dofs], band_positions[:offset]],
            elements + [None], [None, None], weights=weights(dofs, slice(0, offset)))
        self.element_forces = model.evaluation.forces.assembly(
            model.n_elements, [dofs, None, None], [free[dofs]], elements, [None],
            weights=weights(dofs))
        self.stress = model.evaluation.stress.assembly(
            model.n_elements, [dofs, None, None, dofs], [None], elements + [self.de], [None])
        # Per load batch: (residual loop, tangent loop, parameter buffer, slots in u).
        self.loads = []
        for batch, (residual, tangent, _) in zip(model.load_terms.batches, model.load_terms.numeric):
            count, size = batch.dofs.shape
            parameters = np.zeros((batch.slots.shape[1], count), order="F")
            where = [self.e, np.asfortranarray(batch.geometry.T), parameters]
            entries = slice(offset, offset + count * size * size)
            offset += count * size * size
            self.loads.append((
                residual.assembly(
                    count, [batch.dofs, None, None], [free[batch.dofs]], where, [None],
                    weights=weights(batch.dofs)),
                tangent.assembly(
                    count, [batch.dofs, None, None],
                    [free[batch.dofs], band_positions[entries]], where, [None, None],
                    weights=weights(batch.dofs, entries)),
                parameters, batch.slots.T))
        self.constant = free_map.reduce(model.load_terms.constant)
        self.band_rows = 3 * model.half_bandwidth + 1

    def stresses(self, e: np.ndarray, de: np.ndarray | None) -> np.ndarray:
        self.e[:] = e
        self.de[:] = 0.0 if de is None else de
        out = np.empty((self.model.n_stresses, self.model.n_elements), order="F")
        self.stress(out)
        return out

    def _start(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Set e and the load parameters from (p, u); the residual's constant-load part."""
        self.model.free_map.place(self.e, p)
        for _, _, parameters, slots in self.loads:
            parameters[:] = u[slots]
        return -(self.constant @ u)

    def residual(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        r = self._start(p, u)
        self.element_forces(r)
        for forces, _, _, _ in self.loads:
            forces(r)
        return r

    def add_load_tangents(self, r: np.ndarray, band: np.ndarray) -> None:
        """Add every load batch's residual and tangent at the current state into r, band."""
        for _, tangent, _, _ in self.loads:
            tangent(r, band)

    def residual_and_tangent(self, p: np.ndarray, u: np.ndarray, sigma: np.ndarray):
        r = self._start(p, u)
        band = np.zeros((self.band_rows, self.model.n_free), order="F")
        self.element_tangent(np.asfortranarray(sigma, dtype=float), r, band)
        self.add_load_tangents(r, band)
        return r, band


class NumpyAssembly:
    """The residual, tangent and stresses of a model from its mapped element and load
    functions, assembled in numpy (the VM back end, and the reference the compiled one
    is tested against)."""

    def __init__(self, model: "BeamModel"):
        self.model = model
        self._element_dofs = model.element_dofs.ravel()

    def _assemble(self, element_vectors) -> np.ndarray:
        """Sum element vectors (24, n_elements) into the full coordinate vector (B1^T)."""
        return np.bincount(self._element_dofs,
                           weights=np.asarray(element_vectors).ravel(order="F"),
                           minlength=self.model.reference_coordinates.size)

    def stresses(self, e: np.ndarray, de: np.ndarray | None) -> np.ndarray:
        model = self.model
        ee = e[model.element_dofs].T
        dd = np.zeros_like(ee) if de is None else de[model.element_dofs].T
        return np.array(model.evaluation.stress(ee, model.element_reference, model.properties.T,
                                             dd))

    def full_residual(self, e: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Q_k - Q_ext (n_coords,) on every coordinate, the held ones included."""
        model = self.model
        qk = model.evaluation.forces(e[model.element_dofs].T, model.element_reference,
                                  model.properties.T)
        return self._assemble(qk) + model.load_terms.residual(e, u, with_tangent=False)[0]

    def residual(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.model.free_map.reduce(self.full_residual(
            self.model.nodal_coordinates(p), u))

    def residual_and_tangent(self, p: np.ndarray, u: np.ndarray, sigma: np.ndarray):
        model = self.model
        e = model.nodal_coordinates(p)
        qk, kk = model.evaluation.tangent(e[model.element_dofs].T, model.element_reference,
                                       model.properties.T, sigma)
        loads, tangents = model.load_terms.residual(e, u, with_tangent=True)
        r = self._assemble(qk) + loads
        values = np.concatenate([np.asarray(kk).ravel(order="F"), tangents])
        return model.free_map.reduce(r), model.band_pattern.band(values, model.n_free)
