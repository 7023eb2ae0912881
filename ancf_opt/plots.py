"""Figures: deformed shapes with tip frames (paper Fig. 10)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .element import COORDINATES_PER_ELEMENT, COORDINATES_PER_NODE, centre_line  # noqa: E402

AXES = "XYZ"


def centre_line_points(e: np.ndarray, lengths: np.ndarray, per_element: int = 8) -> np.ndarray:
    """(n, 3) points [m] along the deformed centre line, sampled per element."""
    points = []
    for j, length in enumerate(lengths):
        ej = e[COORDINATES_PER_NODE * j:COORDINATES_PER_NODE * j + COORDINATES_PER_ELEMENT]
        for xi in np.linspace(0.0, 1.0, per_element, endpoint=j == len(lengths) - 1):
            points.append(np.asarray(centre_line(ej, xi, length), dtype=float).ravel())
    return np.array(points)


def plot_shapes(shapes: list[tuple[str, np.ndarray]], lengths: np.ndarray, path: Path,
                title: str) -> None:
    """Deformed centre lines of all cases in their plane of largest extent, tip frames
    drawn as the unit tangent (r_x) and the in-plane cross-section gradient."""
    curves = [(name, centre_line_points(e, lengths), e) for name, e in shapes]
    extent = np.ptp(np.vstack([c for _, c, _ in curves]), axis=0)
    i, j = sorted(np.argsort(extent)[-2:])
    arrow = 0.08 * float(np.sum(lengths))
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    for name, curve, e in curves:
        (line,) = ax.plot(curve[:, i], curve[:, j], lw=2, label=name)
        nodes = e.reshape(-1, COORDINATES_PER_NODE)
        ax.plot(nodes[:, i], nodes[:, j], ".", color=line.get_color(), ms=4)
        tip = nodes[-1]
        gradients = [tip[3:6], tip[6:9], tip[9:12]]
        in_plane = max(gradients[1:], key=lambda g: np.hypot(g[i], g[j]))
        for g, style in ((gradients[0], "-"), (in_plane, "--")):
            d = g / np.linalg.norm(g)
            ax.annotate("", xy=(tip[i] + arrow * d[i], tip[j] + arrow * d[j]),
                        xytext=(tip[i], tip[j]),
                        arrowprops={"arrowstyle": "->", "color": line.get_color(),
                                    "linestyle": style})
    ax.set_xlabel(f"{AXES[i]} [m]")
    ax.set_ylabel(f"{AXES[j]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
