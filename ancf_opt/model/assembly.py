"""The back ends of a model: residual, tangent and stresses. The compiled one runs
loops that gather the element coordinates from the full vector and add forces and
stiffness straight into the residual and the band
(:meth:`.codegen.NativeFunction.assembly`); the numpy one evaluates the mapped functions
(CasADi's VM) and adds their outputs with numpy.

One call for the elements and one per load batch (:attr:`.LoadTerms.batches`: the
moments, each kind of cable piece, ...; their parameters are an input); the constant
loads are one matrix product. Each takes what it reads as data: the model's
:class:`.dofs.Discretization`, its :class:`.evaluation.Evaluation` of the element
functions and its :class:`.load_terms.LoadTerms`.
"""
from __future__ import annotations

import numpy as np

from .dofs import Discretization
from .evaluation import Evaluation
from .load_terms import LoadTerms


class CompiledAssembly:
    """The compiled loops of one model, bound to its index arrays and buffers (the
    element functions of ``elements`` must be compiled)."""

    def __init__(self, mesh: Discretization, elements: Evaluation, load_terms: LoadTerms):
        self.mesh = mesh
        self.n_stresses = elements.n_stresses
        dofs, free, free_map = mesh.element_dofs, mesh.free_map.index, mesh.free_map
        pattern = mesh.band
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

        size, n_elements = mesh.coordinates_per_element, mesh.n_elements
        offset = n_elements * size * size
        self.e = mesh.reference.copy()
        self.de = np.zeros_like(self.e)
        inputs = [self.e, np.asfortranarray(mesh.element_reference),
                  np.asfortranarray(mesh.properties.T)]
        self.element_tangent = elements.tangent.assembly(
            n_elements, [dofs, None, None, None], [free[dofs], band_positions[:offset]],
            inputs + [None], [None, None], weights=weights(dofs, slice(0, offset)))
        self.element_forces = elements.forces.assembly(
            n_elements, [dofs, None, None], [free[dofs]], inputs, [None],
            weights=weights(dofs))
        self.stress = elements.stress.assembly(
            n_elements, [dofs, None, None, dofs], [None], inputs + [self.de], [None])
        # Per load batch: (residual loop, tangent loop, parameter buffer, slots in u).
        self.loads = []
        for batch, (residual, tangent, _) in zip(load_terms.batches, load_terms.numeric):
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
        self.constant = free_map.reduce(load_terms.constant)

    def stresses(self, e: np.ndarray, de: np.ndarray | None) -> np.ndarray:
        self.e[:] = e
        self.de[:] = 0.0 if de is None else de
        out = np.empty((self.n_stresses, self.mesh.n_elements), order="F")
        self.stress(out)
        return out

    def _start(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Set e and the load parameters from (p, u); the residual's constant-load part."""
        self.mesh.free_map.place(self.e, p)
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
        band = np.zeros((self.mesh.band_rows, self.mesh.n_free), order="F")
        self.element_tangent(np.asfortranarray(sigma, dtype=float), r, band)
        self.add_load_tangents(r, band)
        return r, band


class NumpyAssembly:
    """The residual, tangent and stresses of a model from its mapped element and load
    functions, assembled in numpy (the VM back end, and the reference the compiled one
    is tested against)."""

    def __init__(self, mesh: Discretization, elements: Evaluation, load_terms: LoadTerms):
        self.mesh = mesh
        self.elements = elements
        self.load_terms = load_terms
        self._element_dofs = mesh.element_dofs.ravel()

    def _assemble(self, element_vectors) -> np.ndarray:
        """Sum element vectors (24, n_elements) into the full coordinate vector (B1^T)."""
        return np.bincount(self._element_dofs,
                           weights=np.asarray(element_vectors).ravel(order="F"),
                           minlength=self.mesh.n_coords)

    def stresses(self, e: np.ndarray, de: np.ndarray | None) -> np.ndarray:
        mesh = self.mesh
        ee = e[mesh.element_dofs].T
        dd = np.zeros_like(ee) if de is None else de[mesh.element_dofs].T
        return np.array(self.elements.stress(ee, mesh.element_reference, mesh.properties.T,
                                             dd))

    def full_residual(self, e: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Q_k - Q_ext (n_coords,) on every coordinate, the held ones included."""
        mesh = self.mesh
        qk = self.elements.forces(e[mesh.element_dofs].T, mesh.element_reference,
                                  mesh.properties.T)
        return self._assemble(qk) + self.load_terms.residual(e, u, with_tangent=False)[0]

    def residual(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.mesh.free_map.reduce(self.full_residual(
            self.mesh.free_map.coordinates(p), u))

    def residual_and_tangent(self, p: np.ndarray, u: np.ndarray, sigma: np.ndarray):
        mesh = self.mesh
        e = mesh.free_map.coordinates(p)
        qk, kk = self.elements.tangent(e[mesh.element_dofs].T, mesh.element_reference,
                                       mesh.properties.T, sigma)
        loads, tangents = self.load_terms.residual(e, u, with_tangent=True)
        r = self._assemble(qk) + loads
        values = np.concatenate([np.asarray(kk).ravel(order="F"), tangents])
        return mesh.free_map.reduce(r), mesh.band.band(values, mesh.n_free)
