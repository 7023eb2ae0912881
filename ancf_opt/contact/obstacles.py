"""Rigid obstacles as signed distances (issue 25): what a point of the robot's centre
line sees of them.

An obstacle is an object with one method, :meth:`Obstacle.distance`: at points x (n, 3)
[m] in the structure frame, the signed distance d(x) [m] to its surface (positive
outside), its gradient (the outward unit normal of the closest surface point) and its
Hessian. The robot's surface at a centre-line point of radius rho clears the obstacle
when d(x) - rho >= 0 (:mod:`.candidates`). Every obstacle here is convex, so d is
differentiable wherever it is positive; inside a box it is the largest face distance
(the penetration depth along the nearest face), piecewise linear.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..core.arguments import positive_length, real_array


@dataclass(frozen=True)
class Distance:
    """Signed distances at n points: ``value`` (n,) [m], ``gradient`` (n, 3) [-] (unit
    outward normals), ``hessian`` (n, 3, 3) [1/m]; both None where they were not asked
    for (``derivatives=False``)."""

    value: np.ndarray
    gradient: np.ndarray | None = None
    hessian: np.ndarray | None = None


def _vector(value, name: str) -> tuple[float, float, float]:
    return tuple(real_array(value, name, (3,)))


def _set(obstacle, name: str, value) -> None:
    object.__setattr__(obstacle, name, value)   # a frozen dataclass's checked field


@runtime_checkable
class Obstacle(Protocol):
    """A rigid obstacle in the structure frame."""

    name: str

    @property
    def kind(self) -> str:
        """The scene's name of its kind (``obstacles[].kind``)."""

    def distance(self, points: np.ndarray, derivatives: bool = True) -> Distance:
        """Signed distance, normal and curvature at ``points`` (n, 3) [m] (the distance
        alone without ``derivatives``: what a clearance test needs)."""

    def surface(self, around: np.ndarray, size: float) -> "Surface":
        """Triangles of its surface for figures and VTK (a plane: the square of side
        ``size`` [m] about the point nearest ``around`` (3,) [m])."""


@dataclass(frozen=True)
class Surface:
    """A triangulated surface: ``points`` (n, 3) [m], ``triangles`` (k, 3) int."""

    points: np.ndarray
    triangles: np.ndarray


def _grid_triangles(rows: int, columns: int) -> np.ndarray:
    """Two triangles per cell of a rows x columns grid of points numbered row-major."""
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(columns - 1), indexing="ij")
    a = (r * columns + c).ravel()
    return np.concatenate([np.stack([a, a + 1, a + columns], axis=1),
                           np.stack([a + 1, a + columns + 1, a + columns], axis=1)])


def _revolved(profile_radius: np.ndarray, profile_axial: np.ndarray, start: np.ndarray,
              axis: np.ndarray, segments: int = 32) -> Surface:
    """The surface swept by the profile (radius, axial position) [m] about ``axis``
    (unit, 3) through ``start`` (3,)."""
    helper = np.eye(3)[np.argmin(np.abs(axis))]
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    angle = np.linspace(0.0, 2 * np.pi, segments + 1)
    ring = np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * v
    points = (start + profile_axial[:, None, None] * axis
              + profile_radius[:, None, None] * ring[None]).reshape(-1, 3)
    return Surface(points, _grid_triangles(len(profile_radius), segments + 1))


def _ball(offset: np.ndarray, radius: float, derivatives: bool = True) -> Distance:
    """The distance |v| - radius of the offsets v (n, 3) from a centre (or an axis)
    in the space they span, with its gradient v/|v| and Hessian (I - u u^T)/|v|."""
    size = np.linalg.norm(offset, axis=1)
    if not derivatives:
        return Distance(size - radius)
    safe = np.where(size > 0, size, 1.0)
    unit = offset / safe[:, None]
    hessian = (np.eye(3)[None] - unit[:, :, None] * unit[:, None, :]) / safe[:, None, None]
    return Distance(size - radius, unit, hessian)


@dataclass(frozen=True)
class HalfSpace:
    """The solid side of a plane: ``point`` (3,) [m] on it, ``normal`` (3,) the unit
    normal pointing out of the solid (to the side the robot may be on)."""

    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    name: str = "half-space"
    kind = "half-space"

    def __post_init__(self) -> None:
        _set(self, "point", _vector(self.point, "point"))
        normal = np.array(_vector(self.normal, "normal"))
        size = float(np.linalg.norm(normal))
        if not size > 0:
            raise ValueError("normal: must not be zero")
        # Any length names the direction; a non-unit normal would scale the gap.
        _set(self, "normal", tuple(normal / size))

    def distance(self, points: np.ndarray, derivatives: bool = True) -> Distance:
        n = np.asarray(self.normal)
        value = (points - np.asarray(self.point)) @ n
        if not derivatives:
            return Distance(value)
        return Distance(value, np.broadcast_to(n, points.shape).copy(),
                        np.zeros((len(points), 3, 3)))

    def surface(self, around: np.ndarray, size: float) -> Surface:
        n = np.asarray(self.normal)
        foot = around - ((around - np.asarray(self.point)) @ n) * n
        u = np.cross(n, np.eye(3)[np.argmin(np.abs(n))])
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        s = np.linspace(-0.5 * size, 0.5 * size, 2)
        grid = foot + s[:, None, None] * u + s[None, :, None] * v
        return Surface(grid.reshape(-1, 3), _grid_triangles(2, 2))


@dataclass(frozen=True)
class Sphere:
    """A ball: ``centre`` (3,) [m], ``radius`` [m] > 0."""

    centre: tuple[float, float, float]
    radius: float
    name: str = "sphere"
    kind = "sphere"

    def __post_init__(self) -> None:
        _set(self, "centre", _vector(self.centre, "centre"))
        _set(self, "radius", positive_length(self.radius, "radius"))

    def distance(self, points: np.ndarray, derivatives: bool = True) -> Distance:
        return _ball(points - np.asarray(self.centre), self.radius, derivatives)

    def surface(self, around: np.ndarray, size: float) -> Surface:
        polar = np.linspace(0.0, np.pi, 17)
        return _revolved(self.radius * np.sin(polar), -self.radius * np.cos(polar),
                         np.asarray(self.centre, dtype=float), np.array([0.0, 0.0, 1.0]))


@dataclass(frozen=True)
class Capsule:
    """A cylinder of ``radius`` [m] about the segment ``start`` - ``end`` (3,) [m],
    with hemispherical ends (a post or a pipe; a segment of zero length is a sphere)."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float
    name: str = "capsule"
    kind = "capsule"

    def __post_init__(self) -> None:
        _set(self, "start", _vector(self.start, "start"))
        _set(self, "end", _vector(self.end, "end"))
        _set(self, "radius", positive_length(self.radius, "radius"))

    def distance(self, points: np.ndarray, derivatives: bool = True) -> Distance:
        a, b = np.asarray(self.start), np.asarray(self.end)
        axis = b - a
        length2 = float(axis @ axis)
        t = np.zeros(len(points)) if length2 == 0 else (points - a) @ axis / length2
        # Beside the segment the closest point slides along the axis, so the curvature
        # has no axial part; beyond its ends it is a ball's.
        inside = (t > 0) & (t < 1)
        closest = a + np.clip(t, 0.0, 1.0)[:, None] * axis
        out = _ball(points - closest, self.radius, derivatives)
        if derivatives and length2 and inside.any():
            unit_axis = axis / np.sqrt(length2)
            size = np.linalg.norm(points - closest, axis=1)[inside]
            out.hessian[inside] -= (np.outer(unit_axis, unit_axis)[None]
                                    / np.where(size > 0, size, 1.0)[:, None, None])
        return out

    def surface(self, around: np.ndarray, size: float) -> Surface:
        a, b = np.asarray(self.start, dtype=float), np.asarray(self.end, dtype=float)
        length = float(np.linalg.norm(b - a))
        axis = (b - a) / length if length > 0 else np.array([0.0, 0.0, 1.0])
        cap = np.linspace(0.0, 0.5 * np.pi, 9)
        radius = np.concatenate([self.radius * np.sin(cap), self.radius * np.cos(cap)])
        axial = np.concatenate([-self.radius * np.cos(cap), length + self.radius * np.sin(cap)])
        return _revolved(radius, axial, a, axis)


@dataclass(frozen=True)
class Box:
    """A box: ``centre`` (3,) [m], ``size`` (3,) [m] its edge lengths along the columns
    of ``rotation`` (3 x 3, its axes in the structure frame)."""

    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                                        (0.0, 0.0, 1.0))
    name: str = "box"
    kind = "box"

    def __post_init__(self) -> None:
        _set(self, "centre", _vector(self.centre, "centre"))
        _set(self, "size", tuple(positive_length(v, f"size[{k}]") for k, v in
                                 enumerate(_vector(self.size, "size"))))
        rotation = real_array(self.rotation, "rotation", (3, 3))
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-9):
            raise ValueError("rotation: the box's axes must be orthonormal columns")
        _set(self, "rotation", tuple(map(tuple, rotation)))

    def distance(self, points: np.ndarray, derivatives: bool = True) -> Distance:
        axes = np.asarray(self.rotation)
        local = (points - np.asarray(self.centre)) @ axes   # box-frame coordinates
        half = 0.5 * np.asarray(self.size)
        excess = np.abs(local) - half
        if not derivatives:
            # Outside the distance to the box, inside the nearest face's (negative).
            return Distance(np.where(np.any(excess > 0, axis=1),
                                     np.linalg.norm(np.maximum(excess, 0.0), axis=1),
                                     np.max(excess, axis=1)))
        sign = np.where(local < 0, -1.0, 1.0)
        outside = np.maximum(excess, 0.0)
        n = len(points)
        value = np.empty(n)
        gradient = np.zeros((n, 3))
        hessian = np.zeros((n, 3, 3))
        out = np.any(excess > 0, axis=1)
        if out.any():
            # Outside: the distance to the closest point of the box, the offset from it
            # spanning only the axes the point is beyond (a face, an edge or a corner).
            ball = _ball(sign[out] * outside[out], 0.0)
            beyond = (excess[out] > 0).astype(float)
            value[out] = ball.value
            gradient[out] = ball.gradient
            hessian[out] = ball.hessian * beyond[:, :, None] * beyond[:, None, :]
        if (~out).any():
            # Inside: the nearest face's distance, negative (the depth).
            face = np.argmax(excess[~out], axis=1)
            value[~out] = excess[~out][np.arange(face.size), face]
            gradient[np.flatnonzero(~out), face] = sign[~out][np.arange(face.size), face]
        return Distance(value, gradient @ axes.T,
                        np.einsum("ia,nab,jb->nij", axes, hessian, axes))

    def surface(self, around: np.ndarray, size: float) -> Surface:
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        points = np.asarray(self.centre) + (0.5 * corners * np.asarray(self.size)) \
            @ np.asarray(self.rotation).T
        faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
                 (1, 5, 7, 3)]
        triangles = [t for a, b, c, d in faces for t in ((a, b, c), (a, c, d))]
        return Surface(points.astype(float), np.array(triangles))


OBSTACLE_KINDS = {"half-space": HalfSpace, "sphere": Sphere, "capsule": Capsule, "box": Box}
"""The obstacle classes by the scene's name of their kind (``obstacles[].kind``)."""
