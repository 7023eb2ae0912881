"""A study's figures: the reachable workspace per design (in the plane, or over a
spherical cap in 3D) and the summary of reach against the swept actuator bound."""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..output.contact_drawing import draw_obstacle_sections
from ..output.plots import save_figure
from .plan import REQUIRED_BOUNDS, REQUIRED_SCALE

SWEEP_UNITS = {"max_moment": "N m", "youngs_modulus": "Pa", "outer_diameter": "m",
               "max_tension": "N", "cable_offset": "m"}
SUMMARY_COLUMNS = {"design", "targets", "reached", "required_bound_Nm", "required_bound_N",
                   REQUIRED_SCALE, REQUIRED_BOUNDS, "peak_moment_per_node_Nm",
                   "peak_tension_per_cable_N"}
"""Columns of designs.csv that are results, not swept parameters."""


def design_label(design: dict, skip: tuple[str, ...] = ()) -> str:
    """A design's swept values with their units, one per line."""
    return "\n".join(f"{k} {v} {SWEEP_UNITS.get(k, '')}".rstrip() for k, v in design.items()
                     if k not in SUMMARY_COLUMNS and k not in skip)


def reached_region(points: np.ndarray, reached: np.ndarray):
    """The filled region {f >= 1/2} of the reached indicator f (1 reached, 0 not),
    interpolated linearly on a triangulation of the grid points (n, 2) [m]: it holds
    every reached point and no unreached one, whatever the region's shape (a convex
    hull would enclose the unreached points of a curved workspace). Returns the
    matplotlib Triangulation and the values, or None for fewer than 3 points."""
    import matplotlib.tri as mtri
    if len(points) < 3 or not reached.any():
        return None
    try:
        triangulation = mtri.Triangulation(points[:, 0], points[:, 1])
    except (ValueError, RuntimeError):   # collinear grid (one row of targets)
        return None
    # Delaunay fills the convex hull: across the concave side of a polar grid it makes
    # triangles far larger than a grid cell, which would shade ground with no grid point.
    corners = points[triangulation.triangles]
    longest = np.max(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2), axis=1)
    triangulation.set_mask(longest > 2.0 * np.median(longest))
    return triangulation, reached.astype(float)


def plot_workspaces(rows: list[dict], designs: list[dict], path: Path, title: str,
                    tolerance: float, base_xz: tuple[float, float] = (0.0, 0.0),
                    obstacles: list[tuple] | None = None) -> list:
    """Reachable workspace per design: reached grid targets coloured by the forward-checked
    tip error, unreachable ones as grey crosses, failed solves as red crosses, the
    reached region (:func:`reached_region`) shaded and outlined, and each design's
    obstacles (``obstacles``: a tuple per design) cut by the plane Y = 0.
    Returns the filled region's contour set per design (None where there is none)."""
    from matplotlib.colors import LogNorm
    count = len(designs)
    columns = min(count, 5)
    lines = -(-count // columns)
    fig, axes = plt.subplots(lines, columns, figsize=(3.2 * columns + 1.0, 3.6 * lines),
                             squeeze=False, layout="constrained", sharex=True, sharey=True)
    norm = LogNorm(1e-10, tolerance)
    scatter, regions = None, []
    for k, (ax, design) in enumerate(zip(axes.ravel(), designs)):
        mine = [r for r in rows if r["design"] == design["design"]]
        points = np.array([[r["x"], r["z"]] for r in mine]).reshape(-1, 2)
        reached = np.array([bool(r["reached"]) for r in mine])
        failed = np.array([r.get("outcome") == "failed" for r in mine])
        region = reached_region(points, reached)
        filled = None
        if region is not None:
            filled = ax.tricontourf(*region, levels=[0.5, 1.5], colors=["C0"], alpha=0.12)
            ax.tricontour(*region, levels=[0.5], colors="k", linewidths=0.8)
        regions.append(filled)
        unreached = ~reached & ~failed
        ax.plot(points[unreached, 0], points[unreached, 1], "x", color="0.7", ms=3)
        ax.plot(points[failed, 0], points[failed, 1], "x", color="C3", ms=4)
        if reached.any():
            errors = [max(r["tip_error_L"], 1e-10) for r in mine if r["reached"]]
            scatter = ax.scatter(points[reached, 0], points[reached, 1], c=errors, s=10,
                                 norm=norm, cmap="viridis")
        ax.plot([base_xz[0]], [base_xz[1]], "ks", ms=5)   # the clamp at the base
        if obstacles and obstacles[k]:
            span = np.vstack([points, [base_xz]])
            margin = 0.1 * float(np.ptp(span, axis=0).max())
            draw_obstacle_sections(ax, obstacles[k], (0, 2), 0.0,
                                   tuple((float(span[:, a].min() - margin),
                                          float(span[:, a].max() + margin)) for a in (0, 1)))
        ax.set_title(f"{design_label(design)}\n{design['reached']}/{design['targets']} reached",
                     fontsize=7)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[count:]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("X [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("Z [m]")
    if scatter is not None:
        fig.colorbar(scatter, ax=axes.ravel().tolist(), label="tip error / L (reached)")
    fig.suptitle(f"{title} (shaded: reached region; grey x: unreachable within the bounds; "
                 f"red x: solver failed; square: base)", fontsize=9)
    save_figure(fig, path, 110)
    plt.close(fig)
    return regions


def cap_coordinates(points: np.ndarray, base: np.ndarray,
                    rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distance from the base [m], polar angle from the robot axis [deg], azimuth from
    body y towards body z [rad]) of grid points (n, 3) [m] about a base at ``base`` (3,)
    [m] with body axes the columns of ``rotation`` (3, 3): the cap grid's own
    coordinates (:class:`.plan.Workspace`)."""
    local = (np.asarray(points, dtype=float) - base) @ rotation
    distance = np.linalg.norm(local, axis=1)
    polar = np.degrees(np.arccos(np.clip(local[:, 0] / np.maximum(distance, 1e-300), -1, 1)))
    return distance, polar, np.arctan2(local[:, 2], local[:, 1])


def _body_axis_names(rotation: np.ndarray) -> list[str]:
    """The structure axis each of body +y, +z, -y, -z lies along ("body y" where none)."""
    names = []
    for sign, column, body in ((1, 1, "y"), (1, 2, "z"), (-1, 1, "y"), (-1, 2, "z")):
        axis = sign * rotation[:, column]
        k = int(np.argmax(np.abs(axis)))
        aligned = abs(axis[k]) > 1 - 1e-9
        names.append(f"{'-' if axis[k] < 0 else '+'}{'XYZ'[k]}" if aligned
                     else f"body {'-' if sign < 0 else '+'}{body}")
    return names


def plot_workspaces_3d(rows: list[dict], designs: list[dict], path: Path, title: str,
                       tolerance: float, base: tuple[float, float, float],
                       rotation: tuple[tuple[float, float, float], ...],
                       obstacles: list[tuple] | None = None) -> None:
    """The cap workspace per design as a map of directions seen along the robot axis:
    angle = azimuth, radius = polar angle from the robot axis [deg]; each direction a
    bullseye whose rings are the grid's distances from the base (the innermost the
    nearest). Reached rings coloured by the forward-checked tip error, unreachable ones
    white, failed solves red. Obstacles are named in the title, not drawn."""
    from matplotlib.colors import LogNorm
    base, rotation = np.asarray(base, dtype=float), np.asarray(rotation, dtype=float)
    count = len(designs)
    columns = min(count, 4)
    lines = -(-count // columns)
    fig = plt.figure(figsize=(3.4 * columns + 1.2, 4.0 * lines + 0.8), layout="constrained")
    norm = LogNorm(1e-10, tolerance)
    cmap = plt.get_cmap("viridis")
    every = np.array([[r["x"], r["y"], r["z"]] for r in rows]).reshape(-1, 3)
    every_distance, every_polar, _ = cap_coordinates(every, base, rotation)
    distances = np.unique(np.round(every_distance, 9))
    sizes = {d: 14.0 * (k + 1) ** 2 for k, d in enumerate(distances)}
    widest = float(every_polar.max(initial=0.0))
    axis_names = _body_axis_names(rotation)
    for k, design in enumerate(designs):
        ax = fig.add_subplot(lines, columns, k + 1, projection="polar")
        mine = [r for r in rows if r["design"] == design["design"]]
        points = np.array([[r["x"], r["y"], r["z"]] for r in mine]).reshape(-1, 3)
        distance, polar, azimuth = cap_coordinates(points, base, rotation)
        colours = [cmap(norm(max(r["tip_error_L"], 1e-10))) if r["reached"]
                   else "C3" if r.get("outcome") == "failed" else "white" for r in mine]
        for d in distances[::-1]:   # the farthest, largest rings first
            on = np.isclose(np.round(distance, 9), d)
            ax.scatter(azimuth[on], polar[on], s=sizes[d], c=[c for c, o in zip(colours, on)
                                                              if o],
                       edgecolors="0.2", linewidths=0.6, zorder=3)
        ax.set_rlim(0.0, 1.15 * widest or 1.0)
        ax.set_thetagrids([0, 90, 180, 270], axis_names, fontsize=7)
        ax.tick_params(axis="y", labelsize=6)
        ax.set_rlabel_position(22.5)
        ax.set_title(f"{design_label(design)}\n{design['reached']}/{design['targets']} "
                     f"reached", fontsize=7)
    scatter = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(scatter, ax=fig.axes, label="tip error / L (reached)", shrink=0.6)
    legend = [plt.Line2D([], [], ls="", marker="o", mfc="white", mec="0.2",
                         ms=np.sqrt(sizes[d]), label=f"{d:.3f} m from the base")
              for d in distances]
    legend += [plt.Line2D([], [], ls="", marker="o", mfc="white", mec="0.2", ms=6,
                          label="unreachable within the bounds"),
               plt.Line2D([], [], ls="", marker="o", mfc="C3", mec="0.2", ms=6,
                          label="solver failed")]
    fig.legend(handles=legend, loc="outside lower center", ncol=len(legend), fontsize=7)
    named = sorted({o.name for design in (obstacles or []) for o in design})
    fig.suptitle(f"{title}\nseen along the robot axis: angle = azimuth, radius = polar "
                 f"angle from the axis [deg]; rings = distances from the base"
                 + (f" (obstacles {', '.join(named)} not drawn)" if named else ""),
                 fontsize=9)
    save_figure(fig, path, 110)
    plt.close(fig)


def plot_study_summary(designs: list[dict], path: Path, title: str,
                       bound: str = "max_moment", required_column: str = "required_bound_Nm",
                       unit: str = "N m", workspace: bool = True,
                       required: bool = True, scaled: bool = False) -> None:
    """Reached fraction against the swept actuator bound (``bound``: max_moment [N m] or
    max_tension [N]) per design structure (with a ``workspace`` map), and the required
    bound per structure (where ``required`` was computed): the uniform one, or with
    ``scaled`` the strongest actuator's of the scaled scene bounds."""
    count = int(workspace) + int(required)
    fig, axes = plt.subplots(1, count, figsize=(5 * count, 4), layout="constrained",
                             squeeze=False)
    panels = iter(axes[0])
    left = next(panels) if workspace else None
    right = next(panels) if required else None
    groups: dict[str, list[dict]] = {}
    for d in designs:
        key = design_label(d, skip=(bound,)).replace("\n", "; ")
        groups.setdefault(key, []).append(d)
    if left is not None:
        for key, members in groups.items():
            members = sorted(members, key=lambda d: d.get(bound, 0.0))
            if bound in members[0]:
                left.plot([d[bound] for d in members],
                          [d["reached"] / max(d["targets"], 1) for d in members], "o-",
                          label=key or "every design")
        left.set_xlabel(f"actuator bound ({bound}) [{unit}]")
        left.set_ylabel("fraction of workspace grid reached")
        left.grid(alpha=0.3)
        if left.get_legend_handles_labels()[0]:   # a study not sweeping the bound has none
            left.legend(fontsize=7)
    if right is not None:
        names = list(groups)
        needed = [groups[k][0].get(required_column) for k in names]
        right.bar(range(len(names)), [r if r is not None else np.nan for r in needed])
        right.set_xticks(range(len(names)), [n.replace("; ", "\n") or "every design"
                                             for n in names], fontsize=7)
        right.set_ylabel(f"required bound of the strongest actuator [{unit}]\n(the "
                         f"scene's ratios kept)" if scaled else
                         f"required uniform bound [{unit}]")
        right.set_title("smallest bound reaching all [[targets]]", fontsize=9)
        right.grid(alpha=0.3, axis="y")
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path, 120)
    plt.close(fig)
