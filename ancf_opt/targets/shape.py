"""Target shapes: from a tip target to B-spline control points to ANCF nodal coordinates
(paper Section 4, Eqs. 49-54, and Section 6.3).

Mapping (Eqs. 52-54). A surface Omega(u, v) whose v = 0 edge is the robot's centre line
and whose v direction spans the cross-section axis y over ``width`` metres gives, at the
node with reference arc position X,

    r = Omega,  r_x = dOmega/dX,  r_y = Omega_v / width,  r_z = r_x x r_y,

so the gradients are the derivatives the ANCF coordinates mean (per metre of the
undeformed robot), not per unit of the B-spline parameter as Eq. 52 writes them.
Nodes sit at equal steps of *arc length* along the curve (``parameterization =
"arc_length"``, the default): the B-spline parameter u is not arc length, so nodes
equally spaced in u (``"uniform"``) describe a robot stretched in places and squeezed in
others, a shape an inextensible robot cannot take. With arc-length nodes, r_x is the unit
tangent times L_curve / L.

Tip-target rule. Four control points P0..P3 of a cubic Bezier (the paper's U = {0, 0, 0,
0, 1, 1, 1, 1}): P0 = base, P1 = base + alpha a, P2 = tip - alpha t, P3 = tip, with a the
robot's axis at the clamp (so the curve leaves the clamp along it), t the tip direction
(given, or by default that of the circular arc tangent to a at the base and passing
through the tip: a reflected about the chord), and the handle length alpha > 0 solved so
that the curve's arc length equals L to ``ARC_LENGTH_TOLERANCE`` L. Extra intermediate
points are inserted as control points between P1 and P2 (the curve is pulled towards
them, it does not pass through them), with a clamped uniform cubic knot vector. Targets
may lie anywhere in 3D: the default tip direction is in the plane of the base axis and
the chord, and the cross-section gradients follow a rotation-minimizing frame from the
base's body y, so a target in the body x-z plane gets r_y = body y everywhere (the
paper's targets).

A bare tip (no direction, no intermediate points) for which the rule has no curve of arc
length L (a tip on the robot's axis short of L, at the base, at the edge of the workspace
or beyond L) is still a target: its tip alone, with no shape (``TargetShape.no_shape``
says why), so the inverse decides it from the mechanics: the tip constraint with the
effort term alone, reached or unreachable with its closest tip. A tip given with a
direction or intermediate points the rule cannot honour is an error naming them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from scipy.optimize import brentq

from ..core.arguments import real_array
from .bspline import BSplineCurve, BSplineSurface

ARC_LENGTH_TOLERANCE = 1e-9
"""Relative tolerance of the target curve's arc length against the robot length."""

Parameterization = Literal["arc_length", "uniform"]
PARAMETERIZATIONS = get_args(Parameterization)

PAPER_KNOTS_U = (0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0)
PAPER_KNOTS_V = (0.0, 0.0, 0.5, 1.0, 1.0)

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(8)
_PANELS = 64


class TargetError(ValueError):
    """A target the robot cannot take (out of reach, out of plane, degenerate)."""


@dataclass(frozen=True)
class TipTarget:
    """A wanted tip point (3,) [m] in the structure frame, optionally the tip direction
    (3,) [-] and intermediate control points (k, 3) [m], and how nodes are placed on the
    curve (see :func:`surface_nodal_coordinates`)."""

    tip: tuple[float, float, float]
    tip_direction: tuple[float, float, float] | None = None
    intermediate_points: tuple[tuple[float, float, float], ...] = ()
    name: str = "target"
    parameterization: Parameterization = "arc_length"

    def __post_init__(self) -> None:
        real_array(self.tip, "tip", (3,))
        if self.tip_direction is not None and \
                not np.any(real_array(self.tip_direction, "tip_direction", (3,))):
            raise ValueError("tip_direction: must not be zero")
        if len(self.intermediate_points):
            real_array(self.intermediate_points, "intermediate_points",
                       (len(self.intermediate_points), 3))


@dataclass(frozen=True)
class TargetShape:
    """A target shape on a mesh: control points (n_cp, 3) [m], the B-spline surface,
    the ANCF nodal coordinates (12 n_nodes,) [m, -] and the curve's arc length [m]."""

    name: str
    control_points: np.ndarray
    surface: BSplineSurface | None
    nodal_coordinates: np.ndarray
    arc_length: float
    no_shape: str | None = None
    """Why the tip-target rule has no curve for this bare tip; None for a shape. A target
    without a shape is its tip alone: the inverse's shape term is off, the control points
    are the base and the tip (2, 3) [m], ``surface`` is None, the nodal coordinates are
    the straight chord's from the base to the tip (their tip node is the target, the
    rest unused) and ``arc_length`` the chord's length [m]."""

    @property
    def shaped(self) -> bool:
        """Whether the target has a shape (else its tip alone is the target)."""
        return self.no_shape is None


class _ArcLength:
    """s(u) [m] along a curve and its inverse, by composite Gauss-Legendre quadrature.

    The derivative basis is tabulated once at the quadrature points, so the length of any
    curve on the same knots (``length_of``) is one matrix product.
    """

    def __init__(self, curve: BSplineCurve):
        self.curve, self.tangent = curve, curve.derivative()
        self.low, self.high = curve.basis.domain
        self.edges = np.linspace(self.low, self.high, _PANELS + 1)
        half = 0.5 * np.diff(self.edges)
        points = (half[:, None] * _GAUSS_X + 0.5 * (self.edges[:-1] + self.edges[1:])[:, None])
        self.weights = (half[:, None] * _GAUSS_W).ravel()
        self.basis = np.array([self.tangent.basis(u) for u in points.ravel()])
        speeds = np.linalg.norm(self.basis @ self.tangent.control_points, axis=1)
        self.cumulative = np.concatenate([[0.0], np.cumsum((self.weights * speeds)
                                                           .reshape(_PANELS, -1).sum(axis=1))])
        self.total = self.cumulative[-1]

    def length_of(self, control_points: np.ndarray) -> float:
        """Arc length [m] of the curve on the same knots with other control points."""
        q = self.curve.basis.difference_coefficients(control_points)
        return float(self.weights @ np.linalg.norm(self.basis @ q, axis=1))

    def __call__(self, u: float) -> float:
        k = min(int(np.searchsorted(self.edges, u, side="right") - 1), _PANELS - 1)
        a = self.edges[k]
        x = 0.5 * (u - a) * _GAUSS_X + 0.5 * (u + a)
        return self.cumulative[k] + 0.5 * (u - a) * sum(
            w * np.linalg.norm(self.tangent(p)) for p, w in zip(x, _GAUSS_W))

    def parameter_at(self, s: float) -> float:
        """u with s(u) = s: Newton from the tabulated lengths, bisection as a fallback."""
        k = min(int(np.searchsorted(self.cumulative, s, side="right") - 1), _PANELS - 1)
        a, b = self.edges[k], self.edges[k + 1]
        u = a + (b - a) * (s - self.cumulative[k]) / (self.cumulative[k + 1] - self.cumulative[k])
        for _ in range(20):
            step = (self(u) - s) / np.linalg.norm(self.tangent(u))
            u = min(max(u - step, a), b)
            if abs(step) < 1e-15 * (self.high - self.low):
                return u
        return brentq(lambda w: self(w) - s, a, b, xtol=1e-15)


def curve_length(curve: BSplineCurve) -> float:
    """Arc length [m] of a B-spline curve over its domain."""
    return _ArcLength(curve).total


def surface_nodal_coordinates(surface: BSplineSurface, arc_positions: np.ndarray,
                              width: float,
                              parameterization: Parameterization = "arc_length",
                              ) -> tuple[np.ndarray, float]:
    """ANCF nodal coordinates (12 n_nodes,) of the v = 0 edge of ``surface`` (Eqs. 52-54)
    and the edge's arc length [m].

    arc_positions (n_nodes,) [m]: the nodes' reference arc positions X, from 0 to L; width
    [m]: the distance in the cross-section y direction that v = 0..1 spans.
    """
    if parameterization not in PARAMETERIZATIONS:
        raise ValueError(f"parameterization: choose one of {', '.join(PARAMETERIZATIONS)}, "
                         f"got {parameterization!r}")
    arc_positions = np.asarray(arc_positions, dtype=float)
    length = arc_positions[-1] - arc_positions[0]
    omega_u, omega_v = surface.derivative_u(), surface.derivative_v()
    v0 = surface.basis_v.domain[0]
    centre = BSplineCurve(surface.basis_u, np.einsum("ijk,j->ik", surface.control_points,
                                                     surface.basis_v(v0)))
    low, high = surface.basis_u.domain
    arc_length = _ArcLength(centre)
    total = arc_length.total
    nodes = []
    for x in arc_positions:
        fraction = (x - arc_positions[0]) / length
        if parameterization == "uniform":
            u = low + fraction * (high - low)
        elif fraction <= 0 or fraction >= 1:
            u = low if fraction <= 0 else high
        else:
            u = arc_length.parameter_at(fraction * total)
        r_u = omega_u(u, v0)
        # d/dX of Omega: du/dX from the chosen parameterization.
        du_dx = ((high - low) / length if parameterization == "uniform"
                 else total / length / np.linalg.norm(r_u))
        r_x = r_u * du_dx
        nodes.append((u, surface(u, v0), r_x))
    # The cross-section direction r_y: Omega_v / width at the base (Eq. 52), carried
    # along the centre line by a rotation-minimizing frame, so a target curve out of the
    # plane of motion gets sections that do not twist (for a curve in that plane it stays
    # Omega_v / width).
    r_y0 = omega_v(nodes[0][0], v0) / width
    directions = _rotation_minimizing(centre, [u for u, _, _ in nodes], r_y0)
    coordinates = [np.concatenate([r, r_x, r_y, np.cross(r_x, r_y)])
                   for (_, r, r_x), r_y in zip(nodes, directions)]
    return np.concatenate(coordinates), total


RMF_SUBSTEPS = 8
"""Double-reflection steps of the rotation-minimizing frame between two nodes."""


def _rotation_minimizing(curve: BSplineCurve, parameters: list[float],
                         start: np.ndarray) -> list[np.ndarray]:
    """``start`` (3,) carried along ``curve`` to the increasing ``parameters`` by the
    double-reflection method of Wang, Juettler, Zheng and Liu (2008): a frame with no
    rotation about the tangent, exact for a curve in a plane normal to ``start``."""
    start = np.asarray(start, dtype=float)
    if np.allclose((curve.control_points - curve.control_points[0]) @ start, 0.0,
                   atol=1e-15 * np.max(np.abs(curve.control_points), initial=1.0)):
        return [start] * len(parameters)   # a plane curve normal to start: it stays
    tangent = curve.derivative()
    frames = [start]
    r = frames[0]
    for a, b in zip(parameters[:-1], parameters[1:]):
        steps = np.linspace(a, b, RMF_SUBSTEPS + 1)
        for u0, u1 in zip(steps[:-1], steps[1:]):
            v1 = curve(u1) - curve(u0)
            c1 = np.dot(v1, v1)
            if c1 == 0:
                continue
            r_l = r - 2 * np.dot(v1, r) / c1 * v1
            t_l = _unit(tangent(u0))
            t_l = t_l - 2 * np.dot(v1, t_l) / c1 * v1
            v2 = _unit(tangent(u1)) - t_l
            c2 = np.dot(v2, v2)
            r = r_l - 2 * np.dot(v2, r_l) / c2 * v2 if c2 > 0 else r_l
        frames.append(r)
    return frames


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _curve_knots(n_points: int) -> tuple[float, ...]:
    """The paper's U for four control points; clamped uniform cubic knots for more."""
    interior = np.linspace(0.0, 1.0, n_points - 2)[1:-1]
    return (0.0,) * 4 + tuple(interior) + (1.0,) * 4


def control_points(target: TipTarget, base: np.ndarray, rotation: np.ndarray,
                   length: float) -> np.ndarray:
    """Control points (4 + k, 3) [m] of the target curve by the module's tip-target rule.

    base (3,) [m] and rotation A_o (3, 3) are the clamp frame, length L [m].
    Raises TargetError when no such curve of arc length L exists.
    """
    base = np.asarray(base, dtype=float)
    axis = rotation[:, 0]
    tip = np.asarray(target.tip, dtype=float)
    via = np.array(target.intermediate_points, dtype=float).reshape(-1, 3)
    chord = tip - base
    distance = np.linalg.norm(chord)
    if distance > length * (1 + ARC_LENGTH_TOLERANCE):
        raise TargetError(f"tip {tip.tolist()} is {distance:.6g} m from the base, farther "
                          f"than the robot length L = {length:g} m; an inextensible robot "
                          f"cannot reach it")
    if target.tip_direction is not None:
        direction = _unit(np.asarray(target.tip_direction, dtype=float))
    elif distance > 0 and np.linalg.norm(np.cross(chord / distance, axis)) < 1e-9:
        if np.dot(chord, axis) < 0 or distance < length * (1 - ARC_LENGTH_TOLERANCE):
            raise TargetError(f"tip {tip.tolist()} lies on the robot's axis at "
                              f"{np.dot(chord, axis):.6g} m; only the straight robot "
                              f"(tip at L = {length:g} m) ends there")
        direction = axis
    elif distance == 0:
        raise TargetError("tip coincides with the base; give a tip_direction")
    else:
        c = chord / distance
        direction = 2 * np.dot(axis, c) * c - axis

    knots = _curve_knots(4 + len(via))

    def points(alpha: float) -> np.ndarray:
        return np.vstack([base, base + alpha * axis, via, tip - alpha * direction, tip])

    if len(via) == 0 and np.linalg.norm(np.cross(direction, axis)) < 1e-12 \
            and abs(distance - length) <= ARC_LENGTH_TOLERANCE * length:
        return points(length / 3)  # straight: uniform speed along the axis
    arc = _ArcLength(BSplineCurve.from_knots(points(length / 3), knots, 3))

    def excess(alpha: float) -> float:
        return arc.length_of(points(alpha)) / length - 1.0

    # Scan alpha up from a tiny handle for the first length crossing, then refine.
    low = 1e-6 * length
    if excess(low) > 0:
        raise TargetError(f"{target.name}: the curve through the given points is longer "
                          f"than L = {length:g} m even with the shortest handles; move the "
                          f"intermediate points or the tip direction")
    high = low
    while excess(high) < 0:
        low, high = high, 2 * high
        if high > 10 * length:
            raise TargetError(f"{target.name}: no curve of this family reaches arc length "
                              f"L = {length:g} m; check the tip direction")
    alpha = brentq(excess, low, high, xtol=ARC_LENGTH_TOLERANCE * length * 1e-3,
                   rtol=1e-15)
    return points(alpha)


def target_shape(target: TipTarget, base: np.ndarray, rotation: np.ndarray, length: float,
                 arc_positions: np.ndarray) -> TargetShape:
    """The target shape of ``target`` on a mesh with nodes at ``arc_positions`` (n_nodes,)
    [m]: control points by the tip-target rule, the paper's surface (a parallel plane
    offset along the body y axis, V = {0, 0, 1/2, 1, 1}) and its nodal coordinates; for a
    bare tip the rule has no curve for, the tip alone (:attr:`TargetShape.no_shape`)."""
    if not isinstance(target, TipTarget):
        raise TypeError(f"target: expected a TipTarget, got {type(target).__name__}")
    rotation = real_array(rotation, "rotation", (3, 3))
    arc_positions = real_array(arc_positions, "arc_positions")
    if arc_positions.ndim != 1 or arc_positions.size < 2 or np.any(np.diff(arc_positions) <= 0) \
            or arc_positions[0] < 0 or arc_positions[-1] > length * (1 + 1e-12):
        raise ValueError(f"arc_positions: the nodes' arc positions must increase within "
                         f"[0, length = {length:g}] m")
    base = real_array(base, "base", (3,))
    try:
        points = control_points(target, base, rotation, length)
    except TargetError as err:
        if target.tip_direction is not None or target.intermediate_points:
            raise
        return _tip_alone(target, base, rotation, length, arc_positions, str(err))
    offset = length * rotation[:, 1]
    net = np.stack([points, points + 0.5 * offset, points + offset], axis=1)
    surface = BSplineSurface.from_knots(net, _curve_knots(len(points)), 3, PAPER_KNOTS_V, 1)
    e, arc_length = surface_nodal_coordinates(surface, arc_positions, length,
                                              target.parameterization)
    return TargetShape(target.name, points, surface, e, arc_length)


def _tip_alone(target: TipTarget, base: np.ndarray, rotation: np.ndarray, length: float,
               arc_positions: np.ndarray, reason: str) -> TargetShape:
    """A bare tip the rule has no curve for: the target without a shape
    (:attr:`TargetShape.no_shape`)."""
    tip = np.asarray(target.tip, dtype=float)
    fraction = arc_positions / length
    nodes = np.zeros((arc_positions.size, 4, 3))
    nodes[:, 0] = base + fraction[:, None] * (tip - base)
    nodes[:, 1:] = rotation.T   # r_x, r_y, r_z: the clamp's axes, as at the reference
    return TargetShape(target.name, np.vstack([base, tip]), None, nodes.reshape(-1),
                       float(np.linalg.norm(tip - base)), reason)
