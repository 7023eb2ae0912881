"""Obstacles and contact forces in the figures (issue 25): an obstacle's section with the
plot plane, its surface in 3D, and every contact force as an arrow at its point."""
from __future__ import annotations

import numpy as np

from ..contact.obstacles import Obstacle
from ..contact.state import ContactState

OBSTACLE_COLOUR = "0.6"
FORCE_COLOUR = "crimson"
ARROW_LENGTH = 0.2
"""The largest contact force's arrow, as a fraction of the robot's length."""


def draw_obstacle_sections(ax, obstacles: tuple[Obstacle, ...], axes: tuple[int, int],
                           level: float, limits: tuple[tuple[float, float], ...]) -> None:
    """Each obstacle's section with the plot plane of structure ``axes`` (i, j) at
    coordinate ``level`` [m] of the third axis, filled grey, within ``limits`` ((min,
    max) of axis i, then of axis j) [m]: where its signed distance is negative."""
    i, j = axes
    k = 3 - i - j
    grid_i = np.linspace(*limits[0], 240)
    grid_j = np.linspace(*limits[1], 240)
    gi, gj = np.meshgrid(grid_i, grid_j)
    points = np.zeros((gi.size, 3))
    points[:, i], points[:, j], points[:, k] = gi.ravel(), gj.ravel(), level
    for n, obstacle in enumerate(obstacles):
        inside = obstacle.distance(points, False).value.reshape(gi.shape)
        if not (inside < 0).any():
            continue
        ax.contourf(gi, gj, inside, levels=[-np.inf, 0.0], colors=[OBSTACLE_COLOUR],
                    alpha=0.55, zorder=0)
        ax.contour(gi, gj, inside, levels=[0.0], colors=["0.35"], linewidths=0.8, zorder=0)
        ax.plot([], [], "s", color=OBSTACLE_COLOUR, label=obstacle.name if n < 6 else None)


def draw_obstacle_surfaces(ax, obstacles: tuple[Obstacle, ...], around: np.ndarray,
                           size: float) -> list[np.ndarray]:
    """Each obstacle's surface on a 3D axes (a plane as a square of side ``size`` [m]
    about the point nearest ``around``), translucent; returns their points (for the
    axes' limits)."""
    points = []
    for obstacle in obstacles:
        surface = obstacle.surface(around, size)
        ax.plot_trisurf(*surface.points.T, triangles=surface.triangles,
                        color=OBSTACLE_COLOUR, alpha=0.25, linewidth=0)
        ax.plot([], [], "s", color=OBSTACLE_COLOUR, label=obstacle.name)
        points.append(surface.points)
    return points


def force_arrows(contacts: list[ContactState | None],
                 length: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(points (n, 3) [m], arrows (n, 3) [m], the largest force [N]) of every contact
    force of every shape: at its candidate's centre-line point, along its normal, the
    largest ARROW_LENGTH L."""
    points, forces = [], []
    for contact in contacts:
        if contact is None:
            continue
        for k, o in zip(*np.nonzero(contact.active)):
            points.append(contact.positions[k])
            forces.append(contact.forces[k, o] * contact.normals[k, o])
    if not points:
        return np.zeros((0, 3)), np.zeros((0, 3)), 0.0
    forces = np.array(forces)
    largest = float(np.max(np.linalg.norm(forces, axis=1)))
    return np.array(points), ARROW_LENGTH * length / largest * forces, largest


def _force_label(largest: float) -> str:
    return f"contact forces (longest arrow {largest:.3g} N)"


def draw_contact_2d(ax, obstacles: tuple[Obstacle, ...], contacts: list[ContactState | None],
                    curves: list[np.ndarray], axes: tuple[int, int], length: float) -> None:
    """The obstacles' sections with the plane of the robot's ``curves`` (its mean out-of-
    plane coordinate) around them, and the contact forces, on a 2D plot."""
    if not obstacles:
        return
    cloud = np.vstack(curves)
    i, j = axes
    margin = 0.25 * length
    limits = tuple((float(cloud[:, a].min() - margin), float(cloud[:, a].max() + margin))
                   for a in (i, j))
    draw_obstacle_sections(ax, obstacles, axes, float(cloud[:, 3 - i - j].mean()), limits)
    draw_forces_2d(ax, contacts, axes, length)


def draw_forces_2d(ax, contacts: list[ContactState | None], axes: tuple[int, int],
                   length: float) -> None:
    """The contact forces as arrows in the plot plane (their in-plane parts)."""
    points, arrows, largest = force_arrows(contacts, length)
    if not len(points):
        return
    i, j = axes
    ax.quiver(points[:, i], points[:, j], arrows[:, i], arrows[:, j], angles="xy",
              scale_units="xy", scale=1.0, color=FORCE_COLOUR, width=0.007, headwidth=4,
              zorder=5, label=_force_label(largest))


def draw_forces_3d(ax, contacts: list[ContactState | None], length: float) -> None:
    """The contact forces as arrows on a 3D axes."""
    points, arrows, largest = force_arrows(contacts, length)
    if len(points):
        ax.quiver(*points.T, *arrows.T, color=FORCE_COLOUR, linewidth=2.0,
                  arrow_length_ratio=0.25, label=_force_label(largest))
