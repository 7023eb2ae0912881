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


@dataclass(frozen=True)
class Distance:
    """Signed distances at n points: ``value`` (n,) [m], ``gradient`` (n, 3) [-] (unit
    outward normals), ``hessian`` (n, 3, 3) [1/m]."""

    value: np.ndarray
    gradient: np.ndarray
    hessian: np.ndarray


@runtime_checkable
class Obstacle(Protocol):
    """A rigid obstacle in the structure frame."""

    name: str

    @property
    def kind(self) -> str:
        """The scene's name of its kind (``obstacles[].kind``)."""

    def distance(self, points: np.ndarray) -> Distance:
        """Signed distance, normal and curvature at ``points`` (n, 3) [m]."""


def _ball(offset: np.ndarray, radius: float) -> Distance:
    """The distance |v| - radius of the offsets v (n, 3) from a centre (or an axis)
    in the space they span, with its gradient v/|v| and Hessian (I - u u^T)/|v|."""
    size = np.linalg.norm(offset, axis=1)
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

    def distance(self, points: np.ndarray) -> Distance:
        n = np.asarray(self.normal)
        value = (points - np.asarray(self.point)) @ n
        return Distance(value, np.broadcast_to(n, points.shape).copy(),
                        np.zeros((len(points), 3, 3)))


@dataclass(frozen=True)
class Sphere:
    """A ball: ``centre`` (3,) [m], ``radius`` [m] > 0."""

    centre: tuple[float, float, float]
    radius: float
    name: str = "sphere"
    kind = "sphere"

    def distance(self, points: np.ndarray) -> Distance:
        return _ball(points - np.asarray(self.centre), self.radius)


@dataclass(frozen=True)
class Capsule:
    """A cylinder of ``radius`` [m] about the segment ``start`` - ``end`` (3,) [m],
    with hemispherical ends (a post or a pipe; a segment of zero length is a sphere)."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float
    name: str = "capsule"
    kind = "capsule"

    def distance(self, points: np.ndarray) -> Distance:
        a, b = np.asarray(self.start), np.asarray(self.end)
        axis = b - a
        length2 = float(axis @ axis)
        t = np.zeros(len(points)) if length2 == 0 else (points - a) @ axis / length2
        # Beside the segment the closest point slides along the axis, so the curvature
        # has no axial part; beyond its ends it is a ball's.
        inside = (t > 0) & (t < 1)
        closest = a + np.clip(t, 0.0, 1.0)[:, None] * axis
        out = _ball(points - closest, self.radius)
        if length2 and inside.any():
            unit_axis = axis / np.sqrt(length2)
            size = np.linalg.norm(points - closest, axis=1)[inside]
            out.hessian[inside] -= (np.outer(unit_axis, unit_axis)[None]
                                    / np.where(size > 0, size, 1.0)[:, None, None])
        return out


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

    def distance(self, points: np.ndarray) -> Distance:
        axes = np.asarray(self.rotation)
        local = (points - np.asarray(self.centre)) @ axes   # box-frame coordinates
        half = 0.5 * np.asarray(self.size)
        excess = np.abs(local) - half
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


OBSTACLE_KINDS = {"half-space": HalfSpace, "sphere": Sphere, "capsule": Capsule, "box": Box}
"""The obstacle classes by the scene's name of their kind (``obstacles[].kind``)."""
