"""First and second derivatives of the equilibrium p(x) of Eq. 38 along load directions.

For loads u(x) = u_0 + D x (D (n_load_parameters, k), any k directions) the equilibrium
Q(p(x), u(x)) = 0 has, by the implicit function theorem,

    dp/dx = S = K^-1 dQ_ext/du D                         (K = dQ/dp, exact, at p),

and for any linear functional g . p (g (n_free,)) the second derivative

    d^2 (g . p) / dx^2 = Z^T [d^2 (lam . Q) / d(p, u)^2] Z,   K^T lam = -g,   Z = [S; D],

the adjoint lam contracted with the third derivative of the strain energy
(:func:`.element_functions.adjoint_hessian`) and the second derivatives of the
configuration-dependent loads (:attr:`.TermFunctions.hessian`) over the elements and load
blocks: k x k numbers from per-element functions, no global Hessian is formed. This is
what an exact reduced Hessian of the inverse needs (:mod:`.inverse.newton`).

On the planar element everything is computed in the kernel's coordinates and mapped to
the 3D model's by the derivative of :meth:`.PlanarBeamModel.spatial`; that map is linear
in the positions, so g must act on nodal positions only there (the inverse's tip and
shape terms do).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .banded import BandedLU

if TYPE_CHECKING:
    from ..model.beam import BeamModel


@dataclass(frozen=True)
class EquilibriumDerivatives:
    """The derivatives of one converged equilibrium along load directions D.

    sensitivity: dp/dx (n_free, k) in the 3D model's free coordinates [m or -, per unit
    of x]; the rest is the kernel's state that :meth:`second_derivative` reuses: its
    model, full coordinates e (n_coords,), load vector u, the LU of K, dp_kernel/dx and D.
    """

    sensitivity: np.ndarray
    kernel: "BeamModel" = field(repr=False)
    coordinates: np.ndarray = field(repr=False)
    loads: np.ndarray = field(repr=False)
    factorization: BandedLU = field(repr=False)
    kernel_sensitivity: np.ndarray = field(repr=False)
    directions: np.ndarray = field(repr=False)
    planar: bool = False

    def second_derivative(self, g: np.ndarray) -> np.ndarray:
        """d^2 (g . p(x)) / dx^2 (k, k) for g (n_free,) over the 3D free coordinates (on
        the planar element: nonzero on nodal positions only)."""
        g = np.asarray(g, dtype=float)
        if self.planar:
            # The planar map's only nonlinear rows are r_z's; positions map linearly.
            g = self._spatial_jacobian.T @ g
        lam = -self.factorization.solve(g, transposed=True)
        return adjoint_curvature(self.kernel, self.coordinates, self.loads, lam,
                                 self.kernel_sensitivity, self.directions)

    @property
    def _spatial_jacobian(self) -> np.ndarray:
        return self.kernel.spatial_step(self.coordinates, np.eye(self.kernel.n_free))


def adjoint_curvature(model: "BeamModel", e: np.ndarray, u: np.ndarray, lam: np.ndarray,
                      sensitivity: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Z^T [d^2 (lam . Q) / d(p, u)^2] Z (k, k), Z = [dp/dx; D], at full coordinates e and
    loads u, for an adjoint lam (n_free,), dp/dx ``sensitivity`` (n_free, k) and load
    directions D (n_load_parameters, k): the elements' strain-energy third derivatives
    and the configuration-dependent loads' second derivatives, symmetrized."""
    lam_full = model.free_map.step(lam)
    v_full = model.free_map.step(sensitivity)
    dofs = model.element_dofs
    size = dofs.shape[1]
    blocks = np.asarray(model.evaluation.adjoint_hessian(
        e[dofs].T, model.element_reference, model.properties.T, lam_full[dofs].T))
    out = _contracted(blocks, v_full[dofs], size)
    for batch, hessian in zip(model.load_terms.batches, model.load_terms.hessians):
        z = np.concatenate([v_full[batch.dofs], directions[batch.slots]], axis=1)
        blocks = np.asarray(hessian(e[batch.dofs].T, batch.geometry.T, u[batch.slots].T,
                                    lam_full[batch.dofs].T))
        out += _contracted(blocks, z, z.shape[1])
    return 0.5 * (out + out.T)


def _contracted(blocks: np.ndarray, z: np.ndarray, size: int) -> np.ndarray:
    """sum_j z_j^T H_j z_j (k, k) of per-instance Hessians H_j, given side by side as
    (size, size n), and z (n, size, k)."""
    n, _, k = z.shape
    h = blocks.reshape(size, n, size).transpose(1, 0, 2)   # (n, size, size)
    return z.reshape(n * size, k).T @ np.matmul(h, z).reshape(n * size, k)


def equilibrium_derivatives(kernel: "BeamModel", p: np.ndarray, loads: np.ndarray,
                            directions: np.ndarray, factorization: BandedLU | None,
                            planar: bool) -> EquilibriumDerivatives:
    """The derivatives along ``directions`` (n_load_parameters, k) of the equilibrium p
    (n_free,) of the solver's ``kernel`` (the model it iterates on: the planar element's
    when ``planar``, whose sensitivities are then mapped to 3D coordinates) under
    ``loads`` (n_load_parameters,): K is the exact tangent there (true stresses),
    factorized once for S and for every adjoint, or the given ``factorization`` (a
    forward result's LU of the exact tangent at its last Newton iterate, within the step
    tolerance of the equilibrium).

    A load-stepping solve's last LU is never reused: a MIP iteration's tangent carries
    its predicted stresses, which a first-order start can leave inconsistent while the
    coordinates already meet the step tolerance, and the inverse's stationarity tests
    need the exact derivative (one design-study target went from unreachable to failed
    with that LU)."""
    e = kernel.nodal_coordinates(p)
    if factorization is None:
        _, band = kernel.residual_and_tangent(p, loads, kernel.stresses(e))
        factorization = BandedLU.factorize(band, kernel.half_bandwidth)
    directions = np.asarray(directions, dtype=float)
    dp = factorization.solve(kernel.load_matrix(e) @ directions)
    sensitivity = kernel.spatial_step(e, dp) if planar else dp
    return EquilibriumDerivatives(sensitivity, kernel, e, np.asarray(loads, float),
                                  factorization, dp, directions, planar)
