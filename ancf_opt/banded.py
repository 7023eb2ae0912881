"""Banded matrices in LAPACK's gbtrf layout: the factorization the Newton iteration and
the sensitivities use, the round-off floor of a residual, and the dense matrix of a band
for checks."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgbtrf, dgbtrs


def dense_tangent(band: np.ndarray, half_bandwidth: int) -> np.ndarray:
    """The (n, n) matrix of a band in the layout of BeamModel.residual_and_tangent (for
    checks and small problems: the solvers never form it)."""
    n = band.shape[1]
    rows, cols = np.indices((n, n))
    inside = np.abs(rows - cols) <= half_bandwidth
    dense = np.zeros((n, n))
    dense[inside] = band[2 * half_bandwidth + rows[inside] - cols[inside], cols[inside]]
    return dense


@dataclass(frozen=True)
class BandedLU:
    """LAPACK's gbtrf factors (3 b + 1, n) and pivots of a banded matrix, b its
    half-bandwidth."""

    factors: np.ndarray
    pivots: np.ndarray
    half_bandwidth: int

    @staticmethod
    def factorize(band: np.ndarray, half_bandwidth: int) -> "BandedLU":
        """Factorize, in place, a band in the layout of BeamModel.residual_and_tangent;
        LinAlgError if the matrix is singular."""
        factors, pivots, info = dgbtrf(band, half_bandwidth, half_bandwidth, overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded LU: singular at pivot {info}" if info > 0
                                        else f"banded LU: bad argument {-info}")
        return BandedLU(factors, pivots, half_bandwidth)

    def solve(self, rhs: np.ndarray, transposed: bool = False) -> np.ndarray:
        """x with A x = rhs (A^T x = rhs when ``transposed``), rhs (n,) or (n, k)."""
        x, info = dgbtrs(self.factors, self.half_bandwidth, self.half_bandwidth, rhs,
                         self.pivots, trans=int(transposed))
        if info != 0:
            raise np.linalg.LinAlgError(f"banded solve: bad argument {-info}")
        return x


FLOOR_MARGIN = 10.0
"""A residual within this factor of :func:`round_off_floor` counts as at the floor. The
floor bounds what rounding p alone does to the residual; the measured stalls of the
rolling-up lie at 0.4 to 1.6 times it (16 to 1000 elements)."""


def round_off_floor(band: np.ndarray, half_bandwidth: int, p: np.ndarray,
                    row_weights: np.ndarray) -> float:
    """eps max_i w_i sum_j |K_ij| |p_j|: the change of the weighted residual when every
    free coordinate p_j (n_free,) moves by its rounding error, from the tangent K in the
    band layout of :meth:`BeamModel.residual_and_tangent` (not yet factorized). No
    iteration can bring the residual much below it; it grows with the mesh (the penalty
    and the element stiffness scale with 1/l), 4e-12 of the force scale at 16 elements
    of the rolling-up and 5e-7 at 1000."""
    b, n = half_bandwidth, p.size
    # Band row 2 b + k holds K[j + k, j] at column j (k = -b .. b).
    offsets = np.arange(-b, b + 1)[:, None]
    rows = offsets + np.arange(n)[None, :]
    inside = (rows >= 0) & (rows < n)
    terms = np.abs(band[b:3 * b + 1]) * np.abs(p)[None, :]
    total = np.bincount(rows[inside], weights=terms[inside], minlength=n)
    return float(np.finfo(float).eps * np.max(total * row_weights, initial=0.0))
