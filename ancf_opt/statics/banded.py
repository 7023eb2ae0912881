"""Banded matrices in LAPACK's gbtrf layout: the factorization the Newton iteration and
the sensitivities use, the round-off floor of a residual, and the dense matrix of a band
for checks."""
from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.linalg.lapack import dgbtrf, dgbtrs, dpbtrf
from threadpoolctl import ThreadpoolController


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


def symmetric_upper(band: np.ndarray, half_bandwidth: int, d: np.ndarray) -> np.ndarray:
    """The symmetric part of D A D, D = diag(d) (n,), in LAPACK's upper symmetric band
    layout (b + 1, n), from a band A in the layout of BeamModel.residual_and_tangent."""
    b = half_bandwidth
    # Row b - o of the upper layout holds A[j - o, j]: the band's row 2 b - o as it is,
    # and the transpose's A[j, j - o] from the band's row 2 b + o, shifted by o.
    upper = 0.5 * band[b:2 * b + 1].copy()
    for offset in range(1, b + 1):
        upper[b - offset, offset:] += 0.5 * band[2 * b + offset, :-offset]
    upper[b] *= 2.0
    upper *= d[None, :]
    for offset in range(b + 1):
        upper[b - offset, offset:] *= d[:d.size - offset]
    return upper


@cache
def _blas() -> ThreadpoolController:
    return ThreadpoolController()


def single_threaded() -> AbstractContextManager:
    """One BLAS thread inside: LAPACK's symmetric band routines call BLAS level-2 kernels
    that OpenBLAS runs on every core, and on a loaded 2-core machine those threads wait
    on each other (a 193-column banded Cholesky: 5.7 ms threaded, 0.05 ms in one)."""
    return _blas().limit(limits=1, user_api="blas")


def positive_definite(band: np.ndarray, half_bandwidth: int, d: np.ndarray) -> bool:
    """Whether the symmetric part of the band A (the layout of
    BeamModel.residual_and_tangent) is positive definite, from one banded Cholesky
    factorization of D A D (``d`` (n,): a scaling that keeps it well conditioned)."""
    with single_threaded():
        _, info = dpbtrf(symmetric_upper(band, half_bandwidth, d), lower=0)
    return info == 0


ROUND_OFF = 64 * np.finfo(float).eps
"""An eigenvalue, or a singular value of a Jacobian, within this fraction of the largest
is round-off."""

HELD_PENALTY = 1e6
"""rho of :func:`positive_definite_on`, relative to |D A D| / |C D|^2."""


def positive_definite_on(band: np.ndarray, half_bandwidth: int, d: np.ndarray,
                         rows: np.ndarray) -> bool:
    """Whether D A D + rho (C D)^T (C D) is positive definite, by one banded Cholesky
    (``band`` as :func:`positive_definite`, ``rows`` C (m, n) each within the band): then
    the symmetric part of A is positive definite on the null space of C (Finsler's lemma;
    sufficient, not necessary for a finite rho). A row that spans more than the band is
    left out (the test stays sufficient: it then holds on a larger space); with no rows
    this is :func:`positive_definite`."""
    upper = symmetric_upper(band, half_bandwidth, d)
    rows = np.asarray(rows) * d
    if rows.size:
        rho = HELD_PENALTY * float(np.max(np.abs(upper))) / float(np.max(rows**2))
        for row in rows:
            index = np.flatnonzero(row)
            if index.size and index[-1] - index[0] > half_bandwidth:
                continue
            i, j = np.meshgrid(index, index, indexing="ij")
            upper_part = i <= j
            np.add.at(upper, (half_bandwidth + i[upper_part] - j[upper_part], j[upper_part]),
                      rho * np.outer(row[index], row[index])[upper_part])
    with single_threaded():
        _, info = dpbtrf(upper, lower=0)
    return info == 0


def floor_status(residual: float, floor: float, tolerance: float) -> str:
    """The status of a solve converged at the round-off floor (scaled residuals)."""
    return (f"converged at the round-off floor: scaled residual {residual:.2g} is above "
            f"solver.residual_tolerance = {tolerance:g} but within {FLOOR_MARGIN:g}x the "
            f"residual's round-off floor {floor:.2g} on this mesh (eps |K| |p|, what "
            f"rounding the coordinates alone changes): a tolerance below that floor "
            f"cannot be told from round-off")
