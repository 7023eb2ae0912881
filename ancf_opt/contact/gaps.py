"""The contact gaps g = d(x) - rho of every candidate to every obstacle, linearized in the
free coordinates: the candidates' positions are x = x_0 + P p (:mod:`.candidates`), so
dg/dp = n^T P and d2g/dp2 = P^T H P with the obstacle's normal n and curvature H."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .candidates import ContactPoints
from .obstacles import Obstacle


@dataclass(frozen=True)
class LinearizedGaps:
    """At free coordinates p, for c = m n_o constraints (candidate-major): ``gaps``
    (c,) [m], ``normals`` (c, 3), ``jacobian`` dg/dp (c, n_free), ``hessians`` (c, 3, 3)
    [1/m] (in the candidates' positions), and the candidates' ``positions`` (m, 3) [m]."""

    gaps: np.ndarray
    normals: np.ndarray
    jacobian: np.ndarray
    hessians: np.ndarray
    positions: np.ndarray


def linearized_gaps(obstacles: tuple[Obstacle, ...], points: ContactPoints,
                    p: np.ndarray) -> LinearizedGaps:
    """Every candidate's gap to every obstacle at free coordinates p (n_free,)."""
    x = points.positions(p)
    distances = [obstacle.distance(x) for obstacle in obstacles]
    gaps = np.stack([d.value for d in distances], axis=1) - points.radius[:, None]
    normals = np.stack([d.gradient for d in distances], axis=1)
    hessians = np.stack([d.hessian for d in distances], axis=1)
    jacobian = np.einsum("koi,kin->kon", normals, points.matrix)
    return LinearizedGaps(gaps.ravel(), normals.reshape(-1, 3),
                          jacobian.reshape(-1, points.matrix.shape[2]),
                          hessians.reshape(-1, 3, 3), x)


def add_contact_curvature(band: np.ndarray, half_bandwidth: int, points: ContactPoints,
                          gaps: LinearizedGaps, forces: np.ndarray) -> None:
    """band -= sum_k lambda_k P_k^T H_k P_k in place (the layout of
    :meth:`..model.BeamModel.residual_and_tangent`): the contact forces' share of the
    tangent, their normals turning with the configuration on a curved obstacle.
    ``forces`` (c,) [N]."""
    n_obstacles = gaps.gaps.size // points.size
    for c in np.flatnonzero(forces):
        hessian = gaps.hessians[c]
        if not hessian.any():
            continue
        k = c // n_obstacles
        cols = points.columns[k]
        local = points.matrix[k][:, cols]
        subtract_block(band, half_bandwidth, cols, forces[c] * (local.T @ hessian @ local))


def subtract_block(band: np.ndarray, half_bandwidth: int, columns: np.ndarray,
                   block: np.ndarray) -> None:
    """band[columns, columns] -= block (k, k) in place, in the banded layout of
    :meth:`..model.BeamModel.residual_and_tangent`."""
    rows, cols = np.meshgrid(columns, columns, indexing="ij")
    np.subtract.at(band, (2 * half_bandwidth + rows - cols, cols), block)
