"""A path of equilibria as an animation (``trajectory.gif``): an inverse trajectory target
by target, or a forward scene's cases in order (a load or command path). One frame per
equilibrium (at most :data:`MAX_FRAMES`, evenly chosen) of the robot in the plane of its
largest extent, with its cables (dotted where slack), the spacer discs' edges, the
obstacles' sections and contact forces, every tip target (the current one marked) and
the path its tip has taken so far."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..contact import ContactState
from ..element.kinematics import AXES
from ..model.beam import BeamModel
from ..model.drawing import cable_paths
from .contact_drawing import draw_contact_2d
from .files import write_atomically
from .plots import SLACK_STYLE, cable_colours, draw_discs_2d, slack_cables

MAX_FRAMES = 120
"""Frames of the longest animation written; a longer path shows every k-th equilibrium
(a 1,000-target path would make a 40 MB file)."""

FRAME_SECONDS = 0.5
"""How long each frame is shown [s]."""


@dataclass(frozen=True)
class Frame:
    """One equilibrium of the path: its name, nodal coordinates (n_coordinates,), its
    contact state (or None), a caption (its verdict), its cable tensions (n_cables,) [N]
    (or None) and its tip target (3,) [m] (None on a forward path)."""

    name: str
    nodal_coordinates: np.ndarray
    contact: ContactState | None
    caption: str
    tensions: np.ndarray | None = None
    goal: np.ndarray | None = None


def animate_path(model: BeamModel, frames: list[Frame], path: Path, title: str,
                 obstacles: tuple = (),
                 discs: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """``trajectory.gif`` at ``path``: the ``frames`` in order. ``discs``: (arc positions
    [m], radii [m]) of the spacer discs, drawn as the section's diameter in the plane."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    shown = np.unique(np.linspace(0, len(frames) - 1,
                                  min(len(frames), MAX_FRAMES)).round().astype(int))
    length = model.length
    arc = np.linspace(0.0, length, 16 * model.n_elements + 1)
    lines = [model.centre_line(f.nodal_coordinates, arc) for f in frames]
    goals = np.array([f.goal for f in frames if f.goal is not None]).reshape(-1, 3)
    tips = np.array([line[-1] for line in lines])
    cloud = np.vstack(lines + [goals])
    extent = np.ptp(cloud, axis=0)
    order = [int(k) for k in np.argsort(extent)[::-1]]
    planes = [tuple(sorted(order[:2]))]
    if extent[order[2]] > 0.1 * extent[order[0]]:
        # A 3D path: the side view and the view along the robot's longest extent.
        planes.append(tuple(sorted(order[1:])))
    wires = cable_colours(len(model.cables))
    fig, axes = plt.subplots(1, len(planes), figsize=(5.2 * len(planes) + 2.4, 5.4),
                             layout="constrained", squeeze=False)

    def draw(k: int) -> None:
        frame = frames[k]
        e = frame.nodal_coordinates
        slack = slack_cables(frame.tensions, len(model.cables))
        for ax, (i, j) in zip(axes[0], planes):
            ax.clear()
            draw_contact_2d(ax, obstacles, [frame.contact], lines + [goals], (i, j), length)
            for path_points, wire, loose, cable in zip(cable_paths(model, e), wires, slack,
                                                       model.cables):
                ax.plot(path_points[:, i], path_points[:, j], lw=0.9, color=wire,
                        ls=SLACK_STYLE if loose else "-",
                        label=f"cable {cable.name}" + (" (slack)" if loose else ""))
            if discs is not None:
                draw_discs_2d(ax, model, e, discs, (i, j))
            ax.plot(lines[k][:, i], lines[k][:, j], "k-", lw=2.2, label="robot")
            if len(goals):
                ax.plot(goals[:, i], goals[:, j], ".", color="0.6", ms=5, label="targets")
            ax.plot(tips[:k + 1, i], tips[:k + 1, j], ".-", color="tab:blue", lw=0.8, ms=4,
                    label="tip so far (frame to frame)")
            if frame.goal is not None:
                ax.plot(frame.goal[i], frame.goal[j], "x", color="tab:red", ms=10, mew=2,
                        label=f"target {frame.name}")
            ax.plot(lines[k][0, i], lines[k][0, j], "ks", ms=7, label="clamp (base)")
            margin = 0.08 * max(extent[i], extent[j])
            ax.set_xlim(cloud[:, i].min() - margin, cloud[:, i].max() + margin)
            ax.set_ylim(cloud[:, j].min() - margin, cloud[:, j].max() + margin)
            ax.set_aspect("equal")
            ax.set_xlabel(f"{AXES[i]} [m]")
            ax.set_ylabel(f"{AXES[j]} [m]")
            ax.grid(alpha=0.3)
            ax.set_title(f"projection on {AXES[i]}-{AXES[j]}", fontsize=8)
        # Beside the last view, so that it never covers the robot.
        axes[0][-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                           borderaxespad=0)
        fig.suptitle(f"{title}\n{frame.name}: {frame.caption}, frame "
                     f"{list(shown).index(k) + 1}/{len(shown)}", fontsize=9)

    animation = FuncAnimation(fig, draw, frames=shown, repeat=False)
    write_atomically(Path(path), lambda tmp: animation.save(
        tmp, writer=PillowWriter(fps=1.0 / FRAME_SECONDS), dpi=80))
    plt.close(fig)
