"""Figures: deformed shapes with tip frames (paper Fig. 10), strain fields (Fig. 11b, d),
target shapes with their control points (Figs. 9, 12), inverse results (Figs. 12-14),
3D views with cables, cable tensions and length changes, and workspace maps."""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..contact import contact_of
from ..element.kinematics import AXES, COORDINATES_PER_ELEMENT, COORDINATES_PER_NODE, centre_line, \
    position
from ..model.beam import BeamModel
from ..model.drawing import cable_paths, disc_rings
from ..model.strain import cross_section_deformation, green_lagrange_strains
from ..targets.shape import TargetShape
from .contact_drawing import draw_contact_2d, draw_forces_3d, draw_obstacle_surfaces
from .files import write_atomically

def save_figure(fig, path: Path, dpi: int) -> None:
    """The figure at ``path`` through a new temporary file and a rename: a symbolic link
    planted at ``path`` is replaced, not followed, and no half-written image remains."""
    write_atomically(Path(path), lambda tmp: fig.savefig(tmp, dpi=dpi))

def centre_line_points(e: np.ndarray, lengths: np.ndarray, per_element: int = 8) -> np.ndarray:
    """(n, 3) points [m] along the deformed centre line, sampled per element."""
    points = []
    for j, length in enumerate(lengths):
        ej = e[COORDINATES_PER_NODE * j:COORDINATES_PER_NODE * j + COORDINATES_PER_ELEMENT]
        for xi in np.linspace(0.0, 1.0, per_element, endpoint=j == len(lengths) - 1):
            points.append(np.asarray(centre_line(ej, xi, length), dtype=float).ravel())
    return np.array(points)


def plot_shapes(model: BeamModel, shapes: list[tuple[str, np.ndarray]], path: Path,
                title: str, obstacles: tuple = (), contacts: list | None = None,
                discs=None) -> None:
    """Deformed centre lines of all cases in their plane of largest extent, tip frames
    drawn as the unit tangent (r_x) and the in-plane cross-section gradient; the
    obstacles' sections with that plane and the contact forces (``contacts``, one
    :class:`.contact.ContactState` or None per shape) as arrows; the spacer discs
    (``discs``: arc positions and radii [m]) as their diameters."""
    lengths = model.properties[:, 0]
    curves = [(name, centre_line_points(e, lengths), e) for name, e in shapes]
    i, j = _plane_axes([c for _, c, _ in curves])
    arrow = 0.08 * float(np.sum(lengths))
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    draw_contact_2d(ax, obstacles, contacts or [], [c for _, c, _ in curves], (i, j),
                    float(np.sum(lengths)))
    for (name, curve, e), colour in zip(curves, distinct_colours(len(curves))):
        (line,) = ax.plot(curve[:, i], curve[:, j], lw=2, color=colour, label=short_label(name))
        draw_discs_2d(ax, model, e, discs, (i, j), colour)
        nodes = e.reshape(-1, COORDINATES_PER_NODE)
        ax.plot(nodes[:, i], nodes[:, j], ".", color=colour, ms=4)
        tip = nodes[-1]
        gradients = [tip[3:6], tip[6:9], tip[9:12]]
        in_plane = max(gradients[1:], key=lambda g: np.hypot(g[i], g[j]))
        for g, style in ((gradients[0], "-"), (in_plane, "--")):
            d = g / np.linalg.norm(g)
            ax.annotate("", xy=(tip[i] + arrow * d[i], tip[j] + arrow * d[j]),
                        xytext=(tip[i], tip[j]),
                        arrowprops={"arrowstyle": "->", "color": line.get_color(),
                                    "linestyle": style})
    # The tip arrows' meaning, once for all cases.
    ax.plot([], [], "k-", lw=0.8, label="tip: tangent r_x (arrow)")
    ax.plot([], [], "k--", lw=0.8, label="tip: section gradient in the plane (dashed)")
    _draw_base(ax, shapes[0][1], i, j)
    _finish(fig, ax, (i, j), path, title)


LABEL_LENGTH = 32
"""Longest legend or panel label; a longer case name (a forward case lists every load
and tension) is cut to its case, the part before its first colon."""


def short_label(name: str) -> str:
    """A case or target name short enough for a legend."""
    if len(name) <= LABEL_LENGTH:
        return name
    head = name.split(":", 1)[0]
    return head if len(head) <= LABEL_LENGTH else head[:LABEL_LENGTH - 3] + "..."


def distinct_colours(count: int) -> np.ndarray:
    """(count, 4) RGBA colours that differ from each other for any count (tab10, tab20,
    then evenly spaced hues): the k-th case or target has the k-th colour in every
    figure, 2D and 3D alike."""
    if count <= 10:
        return plt.cm.tab10(np.arange(count))
    if count <= 20:
        return plt.cm.tab20(np.arange(count))
    return plt.cm.hsv(np.linspace(0.0, 1.0, count, endpoint=False))


def cable_colours(count: int) -> np.ndarray:
    """(count, 4) RGBA colours of the cables, the k-th cable's in every figure (the 3D
    views, the animation, the tension plot); a palette apart from the cases' (Dark2,
    then evenly spaced hues)."""
    if count <= 8:
        return plt.cm.Dark2(np.arange(count))
    return plt.cm.hsv(np.linspace(0.05, 1.05, count, endpoint=False) % 1.0)


SLACK_STYLE = ":"
"""A slack cable's line (zero tension: it follows the robot but pulls nothing)."""


def slack_cables(tensions: np.ndarray | None, count: int) -> np.ndarray:
    """(count,) whether each cable is slack: at zero tension (to round-off of the largest
    tension); none without ``tensions`` [N]."""
    if tensions is None or len(tensions) != count:
        return np.zeros(count, dtype=bool)
    tensions = np.asarray(tensions, dtype=float)
    return tensions <= 1e-12 * max(1.0, float(np.max(np.abs(tensions), initial=0.0)))


def _projection(axes: tuple[int, int]) -> str:
    return f"projection on the {AXES[axes[0]]}-{AXES[axes[1]]} plane"


def _draw_base(ax, e: np.ndarray, i: int, j: int) -> None:
    """The clamp: a black square at the first node."""
    ax.plot([e[i]], [e[j]], "ks", ms=7, label="clamp (base)")


def _plane_axes(curves: list[np.ndarray]) -> tuple[int, int]:
    """The two structure axes of largest extent: the plot plane."""
    extent = np.ptp(np.vstack(curves), axis=0)
    i, j = sorted(np.argsort(extent)[-2:])
    return int(i), int(j)


def _finish(fig, ax, axes: tuple[int, int], path: Path, title: str, legend: bool = True):
    ax.set_xlabel(f"{AXES[axes[0]]} [m]")
    ax.set_ylabel(f"{AXES[axes[1]]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    if legend:
        # Beside the axes, so that it never covers the robot's tip.
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    ax.set_title(f"{title}\n({_projection(axes)})", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, 120)
    plt.close(fig)


def plot_axial_strain(model: BeamModel, shapes: list[tuple[str, np.ndarray]], path: Path,
                      title: str, per_element: int = 9, through: int = 9) -> None:
    """Axial Green-Lagrange strain E_xx [-] on the longitudinal section in the plane of
    motion, one panel per case; the section's edges are the outer surface, where the
    strain range is reached. The section follows the cross-section gradient (r_y or r_z)
    that lies in the plot plane."""
    lengths = model.properties[:, 0]
    curves = [centre_line_points(e, lengths) for _, e in shapes]
    i, j = _plane_axes(curves)
    fig, axes = plt.subplots(1, len(shapes), figsize=(4.2 * len(shapes) + 1.2, 4.6), layout="constrained",
                             squeeze=False)
    xi, t = np.meshgrid(np.linspace(0, 1, per_element), np.linspace(-1, 1, through),
                        indexing="ij")
    panels = []
    for name, e in shapes:
        tip = np.asarray(e)[-COORDINATES_PER_NODE:]
        # theta = 0 is the r_y side, theta = pi/2 the r_z side (y = r cos, z = r sin).
        theta = 0.0 if np.hypot(tip[6 + i], tip[6 + j]) > np.hypot(tip[9 + i], tip[9 + j]) \
            else np.pi / 2
        elements = np.repeat(np.arange(model.n_elements), xi.size)
        radius = model.properties[elements, 3] * np.tile(t.ravel(), model.n_elements)
        strain = green_lagrange_strains(model, e, elements, np.tile(xi.ravel(),
                                        model.n_elements), radius, theta)[:, 0]
        points = []
        for k, (el, x, r) in enumerate(zip(elements, np.tile(xi.ravel(), model.n_elements),
                                           radius)):
            ej = np.asarray(e)[model.element_dofs[el]]
            y, z = r * np.cos(theta), r * np.sin(theta)
            points.append(np.asarray(position(ej, x, y, z, lengths[el]), dtype=float).ravel())
        panels.append((name, np.array(points), strain))
    limit = max(np.abs(s).max() for _, _, s in panels) or 1.0
    for ax, (name, points, strain) in zip(axes[0], panels):
        shape = (model.n_elements,) + xi.shape
        px, py, values = (a.reshape(shape) for a in (points[:, i], points[:, j], strain))
        for k in range(model.n_elements):
            mesh = ax.pcolormesh(px[k], py[k], values[k], shading="gouraud", cmap="coolwarm",
                                 vmin=-limit, vmax=limit)
        ax.set_title(f"{short_label(name)}\nE_xx {strain.min():+.4f} .. {strain.max():+.4f}",
                     fontsize=8)
        ax.set_xlabel(f"{AXES[i]} [m]")
        ax.set_ylabel(f"{AXES[j]} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    fig.colorbar(mesh, ax=axes[0].tolist(), label="axial strain E_xx [-]")
    fig.suptitle(f"{title} ({_projection((i, j))})", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, 120)
    plt.close(fig)


def plot_cross_section(model: BeamModel, shapes: list[tuple[str, np.ndarray]], path: Path,
                       title: str) -> None:
    """The cross-section's area change and ovalization [-] per element along the
    reference arc [m], one line per case (:func:`.strain.cross_section_deformation`)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for (name, e), colour in zip(shapes, distinct_colours(len(shapes))):
        section = cross_section_deformation(model, e)
        for ax, values in zip(axes, (section.area_change, section.ovalization)):
            ax.plot(section.arc, 1e3 * values, marker=".", color=colour, label=short_label(name))
    for ax, label in zip(axes, ("area change |d2 x d3| / |d2_0 x d3_0| - 1 [1e-3]",
                                "ovalization |d2| - |d3| (stretches) [1e-3]")):
        ax.set_xlabel("reference arc position [m]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, 120)
    plt.close(fig)


def plot_targets(targets: list[TargetShape], lengths: np.ndarray, path: Path,
                 title: str) -> None:
    """Target shapes: the ANCF centre line from the mapped nodal coordinates, the nodes,
    and the B-spline control polygon (paper Figs. 9, 12a-b); a target without a shape as
    its tip alone."""
    curves = [centre_line_points(t.nodal_coordinates, lengths) for t in targets]
    i, j = _plane_axes(curves + [t.control_points for t in targets])
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    for target, curve in zip(targets, curves):
        if not target.shaped:
            tip = target.control_points[-1]
            ax.plot(tip[i], tip[j], "X", ms=9, label=f"{target.name} (tip alone: no shape)")
            continue
        (line,) = ax.plot(curve[:, i], curve[:, j], lw=2, label=target.name)
        nodes = target.nodal_coordinates.reshape(-1, COORDINATES_PER_NODE)
        ax.plot(nodes[:, i], nodes[:, j], ".", color=line.get_color(), ms=4)
        cp = target.control_points
        ax.plot(cp[:, i], cp[:, j], "s--", color=line.get_color(), lw=0.8, ms=5, mfc="none")
    ax.plot([], [], "s--", color="grey", lw=0.8, mfc="none", label="control points")
    _draw_base(ax, targets[0].nodal_coordinates, i, j)
    _finish(fig, ax, (i, j), path, title)


def plot_inverse_shapes(model: BeamModel, targets: list[TargetShape],
                        results: dict[str, list], path: Path, title: str,
                        obstacles: tuple = (), discs=None) -> None:
    """Forward-verified shapes per method with the tip targets (paper Fig. 12c), the
    obstacles' sections, the contact forces and the spacer discs (``discs``: arc
    positions and radii [m]) as their diameters."""
    lengths = model.properties[:, 0]
    fig, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 5.0),
                             squeeze=False, layout="constrained")
    tips = np.array([t.control_points[-1] for t in targets])
    curves = {m: [centre_line_points(r.forward.nodal_coordinates, lengths) for r in rs]
              for m, rs in results.items()}
    i, j = _plane_axes([c for cs in curves.values() for c in cs] + [tips])
    for ax, (method, rs) in zip(axes[0], results.items()):
        draw_contact_2d(ax, obstacles, [contact_of(r.forward) for r in rs],
                        curves[method] + [tips], (i, j), float(np.sum(lengths)))
        colours = distinct_colours(len(rs))
        for result, curve, colour, tip in zip(rs, curves[method], colours, tips):
            ax.plot(curve[:, i], curve[:, j], color=colour, lw=1.5,
                    ls="-" if result.reached else ":", label=result.name)
            draw_discs_2d(ax, model, result.forward.nodal_coordinates, discs, (i, j), colour)
            ax.plot(tip[i], tip[j], "x", color=colour, ms=7, mew=2)
        _draw_base(ax, rs[0].forward.nodal_coordinates, i, j)
        reached = sum(r.reached for r in rs)
        ax.set_title(f"{method}: {reached}/{len(rs)} reached (x: its target; dotted: not "
                     f"reached)\n{_projection((i, j))}", fontsize=9)
        ax.set_xlabel(f"{AXES[i]} [m]")
        ax.set_ylabel(f"{AXES[j]} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2, title="target", title_fontsize=7)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path, 120)
    plt.close(fig)


def plot_inverse_moments(nodes: tuple[int, ...], bounds: tuple[list, list],
                         results: dict[str, list], path: Path, title: str) -> None:
    """Moment per actuated node for every target, one panel per method (paper Fig. 13)."""
    fig, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 4.2),
                             squeeze=False, layout="constrained")
    for ax, (method, rs) in zip(axes[0], results.items()):
        colours = distinct_colours(len(rs))
        for result, colour in zip(rs, colours):
            ax.plot(nodes, result.actuation, "o-", color=colour, ms=3, lw=1, label=result.name)
        for bound in bounds:   # None (no bound) is not drawn
            values = np.array([np.nan if b is None else b for b in bound], dtype=float)
            if np.any(np.isfinite(values)):
                ax.plot(nodes, values, "k--", lw=0.8)
        ax.set_xlabel("actuated node")
        ax.set_ylabel("moment about the axis [N m]")
        ax.set_title(f"{method} (dashed: actuator bounds)", fontsize=9)
        ax.set_xticks(nodes)
        ax.grid(alpha=0.3)
    axes[0][-1].legend(fontsize=7, ncol=2)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path, 120)
    plt.close(fig)


def plot_inverse_tip_error(results: dict[str, list], tolerance: float, path: Path,
                           title: str) -> None:
    """Forward-verified tip error / L per target for every method (paper Fig. 14)."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2), layout="constrained")
    for method, rs in results.items():
        ax.semilogy(range(1, len(rs) + 1), [max(r.tip_error_L, 1e-12) for r in rs], "o-",
                    label=method)
    ax.axhline(tolerance, color="k", ls="--", lw=0.8, label="tip tolerance")
    # The targets by their names, as the cable and moment plots and result.json name them.
    names = [r.name for r in next(iter(results.values()))]
    ax.set_xticks(range(1, len(names) + 1), names, rotation=45 if len(names) > 8 else 0,
                  fontsize=7)
    ax.set_xlabel("target")
    ax.set_ylabel("forward-verified tip error / L")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    save_figure(fig, path, 120)
    plt.close(fig)


def plot_robot_3d(model: BeamModel, shapes: list[tuple[str, np.ndarray]], path: Path,
                  title: str, targets: np.ndarray | None = None, discs=None,
                  obstacles: tuple = (), contacts: list | None = None,
                  tensions: list | None = None) -> None:
    """3D view of deformed robots with their cables: centre line per shape (its case's
    colour, :func:`distinct_colours`), every cable in its own colour
    (:func:`cable_colours`) and dotted where slack (``tensions``: one (n_cables,) array
    [N] or None per shape), the rims of its spacer discs (``discs``: a
    :class:`.scene.spec.Discs`) in grey, the clamp, target tips (n, 3) [m] as x, the
    obstacles' surfaces and the contact forces (``contacts``: one
    :class:`.contact.ContactState` or None per shape) as arrows."""
    lengths = model.properties[:, 0]
    fig = plt.figure(figsize=(7.0, 6.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    colours = distinct_colours(len(shapes))
    wires = cable_colours(len(model.cables))
    tensions = tensions or [None] * len(shapes)
    points, any_slack = [], False
    for (name, e), colour, pulls in zip(shapes, colours, tensions):
        curve = centre_line_points(e, lengths)
        ax.plot(*curve.T, color=colour, lw=2.2, label=short_label(name))
        slack = slack_cables(pulls, len(model.cables))
        any_slack |= bool(slack.any())
        for path_points, wire, loose in zip(cable_paths(model, e), wires, slack):
            ax.plot(*path_points.T, color=wire, lw=1.0, ls=SLACK_STYLE if loose else "-")
        if discs is not None:
            for ring in disc_rings(model, e, discs.positions, discs.radii):
                ax.plot(*ring.T, color="0.55", lw=0.6)
                points.append(ring)
        points.append(curve)
    for cable, wire in zip(model.cables, wires):
        ax.plot([], [], color=wire, lw=1.0, label=f"cable {short_label(cable.name)}")
    if any_slack:
        ax.plot([], [], color="0.3", lw=1.0, ls=SLACK_STYLE, label="slack cable (T = 0)")
    if discs is not None:
        ax.plot([], [], color="0.55", lw=0.6, label="spacer discs")
    if targets is not None and len(targets):
        ax.scatter(*np.asarray(targets).T, marker="x", color="k", s=25, label="target tips")
        points.append(np.asarray(targets))
    base = shapes[0][1][:3]
    ax.scatter(*base, marker="s", color="k", s=40, label="clamp (base)")
    if obstacles:
        length = float(np.sum(lengths))
        draw_obstacle_surfaces(ax, obstacles, np.vstack(points).mean(axis=0), 1.2 * length)
        draw_forces_3d(ax, contacts or [], length)
    cloud = np.vstack(points + [base[None, :]])
    centre, half = cloud.mean(axis=0), 0.55 * np.ptp(cloud, axis=0).max()
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z [m]")
    handles = ax.get_legend_handles_labels()[0]
    fig.legend(fontsize=7, loc="outside lower center", ncol=min(4, len(handles)))
    ax.set_title(title, fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, 120)
    plt.close(fig)


def plot_cable_actuation(names: list[str], max_tensions: list[float], tensions: np.ndarray,
                         length_changes_mm: np.ndarray, target_names: list[str], path: Path,
                         title: str) -> None:
    """Tension [N] and length change [mm] of every cable along a trajectory of targets:
    tensions (n_targets, n_cables) with their limits dashed, length changes
    (n_targets, n_cables) (negative: reeled in)."""
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2), layout="constrained")
    steps = np.arange(1, len(target_names) + 1)
    colours = cable_colours(len(names))
    for k, (name, colour) in enumerate(zip(names, colours)):
        axes[0].plot(steps, tensions[:, k], "o-", color=colour, ms=3, lw=1.2, label=name)
        if np.isfinite(max_tensions[k]):
            axes[0].axhline(max_tensions[k], color=colour, ls="--", lw=0.7)
        axes[1].plot(steps, length_changes_mm[:, k], "o-", color=colour, ms=3, lw=1.2,
                     label=name)
    axes[0].set_ylabel("tension T [N] (dashed: max_tension)")
    axes[1].set_ylabel("cable length change [mm] (< 0: reeled in)")
    for ax in axes:
        ax.set_xlabel("target")
        ax.set_xticks(steps, target_names, rotation=45 if len(steps) > 8 else 0, fontsize=7)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(title, fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, 120)
    plt.close(fig)


def draw_discs_2d(ax, model: BeamModel, e: np.ndarray,
                  discs: tuple[np.ndarray, np.ndarray] | None, axes: tuple[int, int],
                  colour="0.35") -> None:
    """Each disc as its diameter in the plot plane: a segment through the centre line,
    normal to the tangent's projection (``discs``: arc positions [m] and radii [m], or
    None for none)."""
    if discs is None:
        return
    positions, radii = (np.asarray(v, dtype=float) for v in discs)
    centres = model.centre_line(e, positions)
    ahead = model.centre_line(e, np.minimum(positions + 1e-4 * model.length, model.length))
    behind = model.centre_line(e, np.maximum(positions - 1e-4 * model.length, 0.0))
    i, j = axes
    for centre, tangent, radius in zip(centres, ahead - behind, radii):
        t = np.array([tangent[i], tangent[j]])
        t /= max(np.linalg.norm(t), 1e-300)
        normal = np.array([-t[1], t[0]]) * radius
        ax.plot([centre[i] - normal[0], centre[i] + normal[0]],
                [centre[j] - normal[1], centre[j] + normal[1]], "-", color=colour, lw=1.2)
