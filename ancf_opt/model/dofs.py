"""The map between the full nodal coordinates e and the free coordinates p (the paper's
boundary-condition matrix B2): e = held + W p.

A held coordinate keeps its reference value. A free one is an entry of p (W's entry 1).
A clamp's slope is held in direction but free in length: r_x = s a with a the unit
reference slope (the base axis) and s an entry of p, so W's column for s is a on the three
r_x rows. That column is what makes a clamp the same for every base rotation: freeing
the one structure component of r_x along the base axis, as a 0/1 selection can, exists
only when the base axis is a structure axis. Every column of W has unit length and no
two share a row, so W^T W = I and p = W^T e.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True, eq=False)
class FreeMap:
    """e = held + W p for n_coords full and n_free free coordinates.

    index (n_coords,) int: the entry of p that coordinate k follows, -1 where held;
    weight (n_coords,): W[k, index[k]] (1 for a plain free coordinate, a component of
    the base axis for a clamp's slope), 0 where held;
    held (n_coords,) [m, -]: the held values, 0 where free;
    representative (n_free,) int: the coordinate of each entry of p with the largest
    |weight| (what it stands for: a position or a gradient component);
    free (n_moving,) int: the coordinates with index >= 0; plain: W is a 0/1 selection
    (no stretched slope off a structure axis), so e[free] = p exactly.
    """

    index: np.ndarray
    weight: np.ndarray
    held: np.ndarray
    representative: np.ndarray
    free: np.ndarray
    plain: bool

    @staticmethod
    def build(reference: np.ndarray, fixed: np.ndarray, slopes: np.ndarray) -> "FreeMap":
        """The map of reference coordinates (n_coords,), ``fixed`` (n_coords,) bool (held
        at the reference) and ``slopes`` (n_stretched, 3) int: the global numbers of the
        r_x components of every clamp whose slope is free in length along its reference
        direction (those must be fixed)."""
        reference = np.asarray(reference, dtype=float)
        fixed = np.asarray(fixed, dtype=bool)
        slopes = np.asarray(slopes, dtype=int).reshape(-1, 3)
        if not fixed[slopes].all():
            raise ValueError("a clamp's slope is stretched only where it is held")
        weight = np.where(fixed, 0.0, 1.0)
        stands_for = list(np.flatnonzero(~fixed))
        largest = []   # per stretch: its slope's largest component, where its entry is numbered
        for rows in slopes:
            slope = reference[rows]
            size = np.linalg.norm(slope)
            if not size > 0:
                raise ValueError("a stretched clamp's slope must not be zero")
            weight[rows] = slope / size
            largest.append(rows[np.argmax(np.abs(slope))])
        representative = np.sort(np.array(stands_for + largest, dtype=int))
        index = np.full(reference.size, -1)
        index[representative] = np.arange(representative.size)
        for rows, row in zip(slopes, largest):
            index[rows[weight[rows] != 0]] = index[row]
        held = np.where(index < 0, reference, 0.0)
        free = np.flatnonzero(index >= 0)
        plain = bool(np.array_equal(free, representative) and np.all(weight[free] == 1.0))
        return FreeMap(index, weight, held, representative, free, plain)

    @property
    def n_free(self) -> int:
        return int(self.representative.size)

    @property
    def is_free(self) -> np.ndarray:
        """(n_coords,) bool: the coordinates that follow an entry of p."""
        return self.index >= 0

    def coordinates(self, p: np.ndarray) -> np.ndarray:
        """e = held + W p (n_coords,) of free coordinates p (n_free,)."""
        out = self.held.copy()
        self.place(out, p)
        return out

    def place(self, e: np.ndarray, p: np.ndarray) -> None:
        """Write the free entries of e (n_coords,) from p (n_free,) in place; the held
        entries of e are left as they are."""
        e[self.free] = p if self.plain else self.weight[self.free] * p[self.index[self.free]]

    def step(self, dp: np.ndarray) -> np.ndarray:
        """W dp: the full-coordinate change (n_coords,) or (n_coords, k) of a change dp
        (n_free,) or (n_free, k) of the free coordinates."""
        dp = np.asarray(dp, dtype=float)
        out = np.zeros((self.index.size,) + dp.shape[1:])
        out[self.free] = dp if self.plain else (self.weight[self.free]
                                                * dp[self.index[self.free]].T).T
        return out

    def reduce(self, v: np.ndarray) -> np.ndarray:
        """W^T v (n_free,) or (n_free, k) of v (n_coords,) or (n_coords, k): the free part
        of a residual or of a load matrix's rows, and p = W^T e of full coordinates."""
        v = np.asarray(v, dtype=float)
        if self.plain:
            return v[self.free]
        out = np.zeros((self.n_free,) + v.shape[1:])
        np.add.at(out, self.index[self.free], (self.weight[self.free] * v[self.free].T).T)
        return out

    def matrix(self) -> ca.DM:
        """W as a sparse CasADi matrix (n_coords, n_free), for symbolic residuals."""
        return ca.DM.triplet(self.free.tolist(), self.index[self.free].tolist(),
                             ca.DM(self.weight[self.free]), self.index.size, self.n_free)


@dataclass(frozen=True, eq=False)
class BandPattern:
    """Where the entries of element-sized blocks land in the tangent K_p = W^T K W, in
    LAPACK's gbtrf band layout (Fortran order, K[i, j] at [2 b + i - j, j]).

    The blocks are (n, k) arrays of global coordinates, one row per block, whose k x k
    matrices arrive column-major and concatenated in block order. rows, columns: the
    entries of p each entry couples (-1 where a coordinate is held); keep: which couple
    two free coordinates; weights: W[row] W[col] of the kept ones (None for a plain
    map: all 1); half_bandwidth: b; flat: the kept entries' positions in the band."""

    rows: np.ndarray
    columns: np.ndarray
    keep: np.ndarray
    entry_weights: np.ndarray
    half_bandwidth: int
    flat: np.ndarray
    weights: np.ndarray | None

    @staticmethod
    def build(blocks: list[np.ndarray], free_map: FreeMap) -> "BandPattern":
        rows = np.concatenate([np.tile(b, (1, b.shape[1])).ravel() for b in blocks])
        cols = np.concatenate([np.repeat(b, b.shape[1], axis=1).ravel() for b in blocks])
        index, weight = free_map.index, free_map.weight
        fr, fc = index[rows], index[cols]
        keep = (fr >= 0) & (fc >= 0)
        entry_weights = weight[rows] * weight[cols]
        b = int(np.max(np.abs(fr[keep] - fc[keep]), initial=0))
        flat = fc[keep] * (3 * b + 1) + 2 * b + fr[keep] - fc[keep]
        return BandPattern(fr, fc, keep, entry_weights, b, flat,
                           None if free_map.plain else entry_weights[keep])

    def band(self, values: np.ndarray, n_free: int) -> np.ndarray:
        """The band (3 b + 1, n_free) of the entries ``values`` in pattern order."""
        rows = 3 * self.half_bandwidth + 1
        kept = values[self.keep] if self.weights is None else values[self.keep] * self.weights
        return np.bincount(self.flat, weights=kept, minlength=rows * n_free).reshape(
            n_free, rows).T


@dataclass(frozen=True, eq=False)
class Discretization:
    """The numbers of a meshed robot that its back ends read (:mod:`.assembly`,
    :mod:`.symbolic`): they take this record, not the model.

    reference (n_coords,) [m, -]: the reference coordinates e0;
    element_dofs (n_elements, 24) int: the global coordinates of each element (B1);
    element_reference (24, n_elements) [m, -]: e0 of every element;
    properties (n_elements, 5): the element properties (PROPERTY_NAMES) [m, Pa, -, m, m];
    free_map: e = held + W p (B2); band: where the tangent's entries land (the element
    blocks, then each load batch's).
    """

    reference: np.ndarray
    element_dofs: np.ndarray
    element_reference: np.ndarray
    properties: np.ndarray
    free_map: FreeMap
    band: BandPattern

    @property
    def n_elements(self) -> int:
        return int(self.element_dofs.shape[0])

    @property
    def coordinates_per_element(self) -> int:
        return int(self.element_dofs.shape[1])

    @property
    def n_coords(self) -> int:
        return int(self.reference.size)

    @property
    def n_free(self) -> int:
        return self.free_map.n_free

    @property
    def band_rows(self) -> int:
        """3 b + 1: the rows of the tangent's band in gbtrf's layout."""
        return 3 * self.band.half_bandwidth + 1
