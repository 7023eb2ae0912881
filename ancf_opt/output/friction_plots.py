"""The figure of a path with tendon friction: the tip against the command, out and back
(the hysteresis), and the tension along every cable with its holes' stick/slip states."""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .plots import save_figure

MARKERS = {"stick": "s", "in": ">", "out": "<"}
"""How a hole's state is drawn: a square where it sticks, a triangle the way it slides."""


def plot_friction_path(records: list[dict], reference_tip: np.ndarray, path: Path,
                       title: str) -> None:
    """``records``: the converged case records in path order (result schema 14, with
    ``friction``); ``reference_tip`` (3,) [m] the unloaded robot's tip. Left: the tip's
    distance from there [mm] against the case parameter, arrows along the path. Right:
    each cable's piece tensions [N], one line per case, markers at the holes by state."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    parameter = next(iter(records[0]["parameter"]))
    x = np.array([r["parameter"][parameter] for r in records])
    tips = np.array([r["tip_position"] for r in records])
    y = 1e3 * np.linalg.norm(tips - reference_tip, axis=1)
    left.plot(x, y, "-o", color="C0", ms=4)
    for k in range(len(x) - 1):
        left.annotate("", (x[k + 1], y[k + 1]), (x[k], y[k]),
                      arrowprops={"arrowstyle": "->", "color": "C0", "lw": 1.2})
    left.set_xlabel(f"case parameter {parameter}")
    left.set_ylabel("tip displacement from the unloaded robot [mm]")
    left.set_title("tip along the path (out and back)")
    left.grid(True, alpha=0.3)
    colours = plt.cm.viridis(np.linspace(0, 1, len(records)))
    styles = ("-", "--", ":", "-.")
    for k, (record, colour) in enumerate(zip(records, colours)):
        for j, cable in enumerate(record["friction"]["cables"]):
            tensions = np.array(cable["tensions_N"])
            pieces = np.arange(1, tensions.size + 1)
            right.plot(pieces, tensions, styles[j % len(styles)], color=colour, lw=1,
                       label=cable["name"] if k == 0 else None)
            for state, marker in MARKERS.items():
                holes = [i for i, s in enumerate(cable["holes"]) if s == state]
                right.plot(np.array(holes) + 1.5, 0.5 * (tensions[holes] + tensions[
                    np.array(holes, dtype=int) + 1]), marker, color=colour, ms=3.5,
                    ls="none", label=f"hole: {state}" if k == 0 and j == 0 else None)
    right.set_xlabel("piece (1 at the base, to the termination)")
    right.set_ylabel("tension [N]")
    right.set_title("tension along each cable, per case (dark: first)")
    right.grid(True, alpha=0.3)
    right.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, 120)
    plt.close(fig)
