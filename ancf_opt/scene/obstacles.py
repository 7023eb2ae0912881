"""Reading [[obstacles]] (issue 25): each entry becomes an obstacle of
:mod:`..contact.obstacles`, checked key by key, and none may cut into the straight
robot it is placed beside."""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from ..contact.obstacles import Box, Capsule, HalfSpace, Obstacle, Sphere
from ..element.cross_section import CircularSection
from .robot import read_rotation
from .spec import Discs, SceneError
from .table import Table, check_direction

KEYS_OF_KIND = {"half-space": ("point", "normal"), "sphere": ("centre", "radius"),
                "capsule": ("start", "end", "radius"), "box": ("centre", "size", "rotation")}
"""The geometry keys each kind takes (name and kind are common)."""

TOUCHING = 1e-12
"""[L] A reference gap above -TOUCHING L is touching, not intersecting."""


def read_obstacle(t: Table, index: int) -> Obstacle:
    """One [[obstacles]] entry; SceneError naming the key."""
    kind = t.get("kind")
    name = t.get("name", f"{kind} {index + 1}")
    wrong = sorted(set(t.data) - {"kind", "name"} - set(KEYS_OF_KIND[kind]))
    if wrong:
        raise SceneError(f"{t.path}.{wrong[0]}: not a key of a {kind} (its keys: "
                         f"{', '.join(KEYS_OF_KIND[kind])})")
    if kind == "half-space":
        obstacle = HalfSpace(t.get("point", ...), check_direction(
            t.get("normal", ...), f"{t.path}.normal"), name)
    elif kind == "sphere":
        obstacle = Sphere(t.get("centre", ...), t.get("radius", ...), name)
    elif kind == "capsule":
        obstacle = Capsule(t.get("start", ...), t.get("end", ...), t.get("radius", ...), name)
    else:
        size = t.get("size", ...)
        if not all(v > 0 for v in size):
            raise SceneError(f"{t.path}.size: every edge length must be > 0 m, got "
                             f"{list(size)}")
        obstacle = Box(t.get("centre", ...), size,
                       read_rotation(t.get("rotation"), f"{t.path}.rotation"), name)
    t.finish()
    return obstacle


def check_clear(obstacles: tuple[Obstacle, ...], base: tuple[float, ...],
                rotation: tuple[tuple[float, ...], ...], nodes: np.ndarray,
                sections: tuple[CircularSection, ...], discs: Discs | None) -> None:
    """SceneError naming the first obstacle that cuts into the straight reference robot
    (its surface: each element's outer radius about the body x axis, each disc's ball):
    the distance to a convex obstacle is convex along the straight centre line, so each
    element's smallest gap is found by a bounded scalar minimization."""
    start = np.asarray(base, dtype=float)
    axis = np.asarray(rotation, dtype=float)[:, 0]
    length = float(nodes[-1])
    for i, obstacle in enumerate(obstacles):
        def gap(s: float, radius: float) -> float:
            point = (start + s * axis)[None, :]
            return float(obstacle.distance(point).value[0]) - radius

        worst = (math.inf, 0.0)
        for k, section in enumerate(sections):
            found = minimize_scalar(gap, bounds=(nodes[k], nodes[k + 1]),
                                    args=(section.outer_radius,), method="bounded",
                                    options={"xatol": 1e-12 * length})
            ends = [(gap(s, section.outer_radius), s) for s in (nodes[k], nodes[k + 1])]
            worst = min([worst, (float(found.fun), float(found.x))] + ends)
        if discs is not None:
            worst = min([worst] + [(gap(s, r), s) for s, r in zip(discs.positions, discs.radii)])
        if worst[0] < -TOUCHING * length:
            raise SceneError(
                f"obstacles[{i}]: {obstacle.name!r} intersects the robot in its reference "
                f"configuration (its surface is {-worst[0]:.3g} m inside the robot at arc "
                f"{worst[1]:.4g} m); move it clear of the straight robot")
