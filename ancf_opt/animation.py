"""The trajectory as an animation (``trajectory.gif``): one frame per target (at most
:data:`MAX_FRAMES`, evenly chosen) of the forward-verified robot in the plane of its
largest extent, with its cables, the spacer discs' edges, the obstacles' sections, every
target (the current one marked) and the path its tip has taken so far."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .cables import cable_paths
from .contact import contact_of
from .contact.drawing import draw_contact_2d
from .element import AXES
from .model import BeamModel
from .output import write_atomically
from .plots import draw_discs_2d
from .target import TargetShape

MAX_FRAMES = 120
"""Frames of the longest animation written; a longer trajectory shows every k-th target
(a 1,000-target path would make a 40 MB file)."""

FRAME_SECONDS = 0.5
"""How long each frame is shown [s]."""


def animate_trajectory(model: BeamModel, targets: list[TargetShape], results: list,
                       path: Path, title: str, obstacles: tuple = (),
                       discs: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """``trajectory.gif`` at ``path``: the inverse ``results`` (one per target, with
    their forward solves) frame by frame. ``discs``: (arc positions [m], radii [m]) of
    the spacer discs, drawn as the section's diameter in the plane."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    frames = np.unique(np.linspace(0, len(results) - 1,
                                   min(len(results), MAX_FRAMES)).round().astype(int))
    length = model.length
    arc = np.linspace(0.0, length, 16 * model.n_elements + 1)
    lines = [model.centre_line(r.forward.nodal_coordinates, arc) for r in results]
    goals = np.array([t.control_points[-1] for t in targets])
    tips = np.array([r.tip for r in results])
    cloud = np.vstack(lines + [goals])
    extent = np.ptp(cloud, axis=0)
    order = [int(k) for k in np.argsort(extent)[::-1]]
    planes = [tuple(sorted(order[:2]))]
    if extent[order[2]] > 0.1 * extent[order[0]]:
        # A 3D trajectory: the side view and the view along the robot's longest extent.
        planes.append(tuple(sorted(order[1:])))
    fig, axes = plt.subplots(1, len(planes), figsize=(5.2 * len(planes), 5.4),
                             layout="constrained", squeeze=False)

    def draw(k: int) -> None:
        result = results[k]
        e = result.forward.nodal_coordinates
        for ax, (i, j) in zip(axes[0], planes):
            ax.clear()
            draw_contact_2d(ax, obstacles, [contact_of(result.forward)], lines + [goals],
                            (i, j), length)
            for path_points in cable_paths(model, e):
                ax.plot(path_points[:, i], path_points[:, j], lw=0.8, alpha=0.8)
            if discs is not None:
                draw_discs_2d(ax, model, e, discs, (i, j))
            ax.plot(lines[k][:, i], lines[k][:, j], "k-", lw=2.2, label="robot")
            ax.plot(goals[:, i], goals[:, j], ".", color="0.6", ms=5, label="targets")
            ax.plot(tips[:k + 1, i], tips[:k + 1, j], "-", color="tab:blue", lw=0.8,
                    label="tip so far")
            ax.plot(goals[k, i], goals[k, j], "x", color="tab:red", ms=10, mew=2,
                    label=f"target {result.name}")
            ax.plot(lines[k][0, i], lines[k][0, j], "ks", ms=7, label="clamp (base)")
            margin = 0.08 * max(extent[i], extent[j])
            ax.set_xlim(cloud[:, i].min() - margin, cloud[:, i].max() + margin)
            ax.set_ylim(cloud[:, j].min() - margin, cloud[:, j].max() + margin)
            ax.set_aspect("equal")
            ax.set_xlabel(f"{AXES[i]} [m]")
            ax.set_ylabel(f"{AXES[j]} [m]")
            ax.grid(alpha=0.3)
            ax.set_title(f"projection on {AXES[i]}-{AXES[j]}", fontsize=8)
        axes[0][0].legend(fontsize=7, loc="lower left")
        fig.suptitle(f"{title}\n{result.name}: {result.outcome} (tip error "
                     f"{result.tip_error_L:.1e} L), frame {list(frames).index(k) + 1}/"
                     f"{len(frames)}", fontsize=9)

    animation = FuncAnimation(fig, draw, frames=frames, repeat=False)
    write_atomically(Path(path), lambda tmp: animation.save(
        tmp, writer=PillowWriter(fps=1.0 / FRAME_SECONDS), dpi=80))
    plt.close(fig)
