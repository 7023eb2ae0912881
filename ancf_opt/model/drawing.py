"""What a figure draws of a solved robot beyond its centre line: the cables' polylines
and the spacer discs' rims, at a model's full coordinates."""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..loads.routing import cable_point, locate
from .beam import BeamModel


def cable_paths(model: BeamModel, e: np.ndarray, per_element: int = 8) -> list[np.ndarray]:
    """(n_points, 3) [m] polyline of every cable at full coordinates e: its guide
    points, or for a channel ``per_element`` points per element."""
    lengths = model.properties[:, 0]
    ends = np.concatenate([[0.0], np.cumsum(lengths)])
    paths = []
    for cable in model.cables:
        if cable.guides == "channel":
            s = np.linspace(0.0, cable.termination,
                            1 + per_element * int(np.searchsorted(ends, cable.termination
                                                                  - 1e-12 * ends[-1])))
        else:
            s = np.concatenate([[0.0], cable.guides])
        y, z = cable.section_point(s)
        points = []
        for s_k, y_k, z_k in zip(s, y, z):
            j, xi = locate(s_k, lengths)
            points.append(np.array(cable_point(
                ca.DM(e[model.element_dofs[j]]), xi, y_k, z_k, lengths[j],
                model.elastic.rigid_section)).ravel())
        paths.append(np.array(points))
    return paths


def disc_rings(model: BeamModel, e: np.ndarray, positions, radii,
               points: int = 24) -> list[np.ndarray]:
    """(points + 1, 3) [m] closed polyline of every spacer disc's rim at full coordinates
    e: the circle of radius r_k in the deformed section at arc position s_k [m] (the
    section frame the cables' holes sit in)."""
    lengths = model.properties[:, 0]
    theta = np.linspace(0.0, 2 * np.pi, points + 1)
    rings = []
    for s_k, radius in zip(positions, radii):
        j, xi = locate(s_k, lengths)
        element = ca.DM(e[model.element_dofs[j]])
        rings.append(np.array([np.array(cable_point(
            element, xi, radius * np.cos(t), radius * np.sin(t), lengths[j],
            model.elastic.rigid_section)).ravel() for t in theta]))
    return rings
