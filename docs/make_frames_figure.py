"""Draw docs/frames.png: the structure frame, the body frame of a robot hanging along -Z
(the tutorial's base.rotation), its straight reference and a bent equilibrium.

Run from the repository: python3 docs/make_frames_figure.py
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ancf_opt.scene import build_model, load_cases, parse_scene  # noqa: E402
from ancf_opt.statics.forward import ForwardSolver  # noqa: E402
from ancf_opt.output.plots import centre_line_points  # noqa: E402

ROTATION = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
SCENE = {"name": "frames", "material": {"youngs_modulus": 1.2e6, "poissons_ratio": 0.45},
         "geometry": {"length": 0.3, "outer_diameter": 0.016, "inner_diameter": 0.010},
         "mesh": {"elements": 12}, "base": {"rotation": ROTATION},
         "loads": [{"kind": "moment", "node": "tip", "direction": [0.0, 1.0, 0.0],
                    "magnitude": 0.25, "unit": "pi*EI/L"}]}


def main() -> Path:
    scene = parse_scene(SCENE)
    model = build_model(scene)
    bent = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    lengths = model.properties[:, 0]
    straight = centre_line_points(model.reference_coordinates, lengths)
    curve = centre_line_points(bent.nodal_coordinates, lengths)
    fig, ax = plt.subplots(figsize=(5.2, 5.2), layout="constrained")
    ax.plot(straight[:, 0], straight[:, 2], "k--", lw=1, label="reference (along body x)")
    ax.plot(curve[:, 0], curve[:, 2], "C0", lw=2.5,
            label="moment about body y, 0.25 pi EI/L")
    a = np.array(ROTATION)
    for column, name, colour in ((0, "body x", "C3"), (2, "body z", "C2")):
        d = 0.08 * a[:, column]
        ax.annotate("", xy=(d[0], d[2]), xytext=(0, 0),
                    arrowprops={"arrowstyle": "->", "color": colour, "lw": 2})
        ax.text(1.25 * d[0] + 0.005, 1.25 * d[2], name, color=colour)
    origin = np.array([0.08, -0.27])
    for d, name in (((0.05, 0.0), "X"), ((0.0, 0.05), "Z")):
        ax.annotate("", xy=tuple(origin + d), xytext=tuple(origin),
                    arrowprops={"arrowstyle": "->", "color": "0.3"})
        ax.text(*(origin + 1.25 * np.array(d) + 0.004), name, color="0.3")
    ax.text(origin[0] - 0.02, origin[1] - 0.04, "structure frame\n(Y, body y: into the page)",
            fontsize=7, color="0.3")
    ax.plot([-0.03, 0.03], [0.0, 0.0], color="k", lw=6)   # the clamp
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Z [m]")
    ax.set_xlim(-0.2, 0.2)
    ax.set_ylim(-0.33, 0.07)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("base.rotation = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]: columns are the "
                 "body axes", fontsize=8)
    path = Path(__file__).with_name("frames.png")
    fig.savefig(path, dpi=120)
    return path


if __name__ == "__main__":
    print(f"wrote {main()}")
