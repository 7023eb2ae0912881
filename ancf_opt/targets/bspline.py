"""B-spline bases, curves and tensor-product surfaces (paper Section 4, Eqs. 46-51).

A basis of degree p on a non-periodic knot vector U = {u_0, ..., u_{n+p+1}} has n + 1
functions N_{i,p}(u) (Cox-de Boor recursion, Eqs. 47-48) that sum to one on the domain
[u_p, u_{n+1}]. Derivatives use the control-point difference form of Eq. 50: the
derivative of a B-spline with control points P_i is the B-spline of degree p - 1 on
U^(1) = {u_1, ..., u_{n+p}} with control points

    Q_i = p (P_{i+1} - P_i) / (u_{i+p+1} - u_{i+1}),     i = 0, ..., n - 1,

so no basis derivatives are ever computed. Surfaces Omega(u, v) = N_u^T P N_v (Eq. 49)
take the difference along the u or the v index of their control net (Eqs. 50, 51).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class KnotVectorError(ValueError):
    """A knot vector that does not fit its degree and control-point count."""


@dataclass(frozen=True)
class BSplineBasis:
    """The n + 1 = ``n_functions`` basis functions of ``degree`` p on ``knots`` (n + p + 2,)."""

    knots: tuple[float, ...]
    degree: int
    n_functions: int

    def __post_init__(self) -> None:
        u = np.asarray(self.knots, dtype=float)
        p, count = self.degree, self.n_functions
        if isinstance(p, bool) or not isinstance(p, (int, np.integer)) or p < 0:
            raise KnotVectorError(f"degree must be an integer >= 0, got {p!r}")
        if count < p + 1:
            raise KnotVectorError(f"a degree-{p} B-spline needs at least {p + 1} control "
                                  f"points, got {count}")
        if u.ndim != 1 or len(u) != count + p + 1:
            raise KnotVectorError(f"knot vector has {u.size} knots, but {count} control "
                                  f"points of degree {p} need {count + p + 1} "
                                  f"(control points + degree + 1)")
        if not np.all(np.isfinite(u)):
            raise KnotVectorError("knot vector must be finite")
        if np.any(np.diff(u) < 0):
            raise KnotVectorError(f"knot vector must be non-decreasing, got {list(u)}")
        _, multiplicity = np.unique(u, return_counts=True)
        if multiplicity.max() > p + 1:
            raise KnotVectorError(f"a knot repeats {multiplicity.max()} times; degree {p} "
                                  f"allows at most {p + 1}")
        if not u[p] < u[count]:
            raise KnotVectorError(f"empty domain: u_p = u_{p} = {u[p]} must be < "
                                  f"u_{count} = {u[count]}")

    @property
    def domain(self) -> tuple[float, float]:
        """[u_p, u_{n+1}], where the functions sum to one."""
        return self.knots[self.degree], self.knots[self.n_functions]

    def __call__(self, u: float) -> np.ndarray:
        """N_{i,p}(u) for i = 0..n (n + 1,), Cox-de Boor (Eqs. 47-48), 0/0 taken as 0."""
        knots = np.asarray(self.knots, dtype=float)
        low, high = self.domain
        if not low - 1e-12 * (high - low) <= u <= high + 1e-12 * (high - low):
            raise ValueError(f"u = {u} lies outside the B-spline domain [{low}, {high}]")
        u = min(max(u, low), high)
        # Degree 0: the half-open span containing u; at the domain's right end, the last
        # non-empty span, so the basis stays a partition of unity there.
        if u >= high:
            count = self.n_functions
            span = int(np.nonzero(knots[:count] < knots[1:count + 1])[0][-1])
        else:
            span = int(np.searchsorted(knots, u, side="right") - 1)
        n = np.zeros(len(knots) - 1)
        n[span] = 1.0
        for k in range(1, self.degree + 1):
            left = knots[:len(n) - 1]
            right = knots[k + 1:k + len(n)]
            width_left = knots[k:k + len(n) - 1] - left
            width_right = right - knots[1:len(n)]
            a = np.divide(u - left, width_left, out=np.zeros_like(left), where=width_left > 0)
            b = np.divide(right - u, width_right, out=np.zeros_like(right),
                          where=width_right > 0)
            n = a * n[:-1] + b * n[1:]
        return n

    def derivative(self) -> "BSplineBasis":
        """The basis of degree p - 1 on U^(1) (the knots without the first and last)."""
        if self.degree == 0:
            raise ValueError("a degree-0 B-spline is piecewise constant; it has no "
                             "derivative of the form of Eq. 50")
        inner = np.asarray(self.knots[1:-1])
        if np.unique(inner, return_counts=True)[1].max() > self.degree:
            raise ValueError(f"a knot of multiplicity {self.degree + 1} inside the domain makes "
                             f"the curve discontinuous there; it has no derivative")
        return BSplineBasis(self.knots[1:-1], self.degree - 1, self.n_functions - 1)

    def difference_coefficients(self, points: np.ndarray, axis: int = 0) -> np.ndarray:
        """Q_i = p (P_{i+1} - P_i) / (u_{i+p+1} - u_{i+1}) along ``axis`` of the control
        points (Eq. 50); a zero knot span (full multiplicity) gives Q_i = 0."""
        points = np.moveaxis(np.asarray(points, dtype=float), axis, 0)
        knots = np.asarray(self.knots, dtype=float)
        p = self.degree
        span = knots[p + 1:p + self.n_functions] - knots[1:self.n_functions]
        factor = np.divide(p, span, out=np.zeros_like(span), where=span > 0)
        q = factor.reshape((-1,) + (1,) * (points.ndim - 1)) * np.diff(points, axis=0)
        return np.moveaxis(q, 0, axis)


@dataclass(frozen=True)
class BSplineCurve:
    """C(u) = sum_i N_{i,p}(u) P_i with control points (n + 1, d)."""

    basis: BSplineBasis
    control_points: np.ndarray

    @classmethod
    def from_knots(cls, control_points, knots, degree: int) -> "BSplineCurve":
        points = np.asarray(control_points, dtype=float)
        return cls(BSplineBasis(tuple(map(float, knots)), degree, len(points)), points)

    def __call__(self, u: float) -> np.ndarray:
        return self.basis(u) @ self.control_points

    def derivative(self) -> "BSplineCurve":
        """dC/du as a B-spline of degree p - 1 (Eq. 50 for one parameter)."""
        return BSplineCurve(self.basis.derivative(),
                            self.basis.difference_coefficients(self.control_points))


@dataclass(frozen=True)
class BSplineSurface:
    """Omega(u, v) = N_u(u)^T P N_v(v) (Eq. 49), control net P (n + 1, m + 1, 3) [m]."""

    basis_u: BSplineBasis
    basis_v: BSplineBasis
    control_points: np.ndarray

    @classmethod
    def from_knots(cls, control_points, knots_u, degree_u: int, knots_v,
                   degree_v: int) -> "BSplineSurface":
        net = np.asarray(control_points, dtype=float)
        if net.ndim != 3:
            raise ValueError(f"control net must have shape (n + 1, m + 1, dim), got {net.shape}")
        return cls(BSplineBasis(tuple(map(float, knots_u)), degree_u, net.shape[0]),
                   BSplineBasis(tuple(map(float, knots_v)), degree_v, net.shape[1]), net)

    def __call__(self, u: float, v: float) -> np.ndarray:
        return np.einsum("i,ijk,j->k", self.basis_u(u), self.control_points, self.basis_v(v))

    def derivative_u(self) -> "BSplineSurface":
        """Omega_u with Q^(1,0) on U^(1) (Eq. 50)."""
        return BSplineSurface(self.basis_u.derivative(), self.basis_v,
                              self.basis_u.difference_coefficients(self.control_points, 0))

    def derivative_v(self) -> "BSplineSurface":
        """Omega_v with Q^(0,1) on V^(1) (Eq. 51)."""
        return BSplineSurface(self.basis_u, self.basis_v.derivative(),
                              self.basis_v.difference_coefficients(self.control_points, 1))
