"""Where a cable that ends mid-robot loses accuracy (issue 34): the backbone's axial force
jumps by the tension at the termination disc, so its axial strain jumps there by T / EA;
the C1 node of the ANCF element shares one r_x between its two elements and takes one
stretch, the mean of the two, and the node's own position is then off by O(T h / EA)
while every other node converges at fourth order. A cable's length reads the node's
position through its last hole: first order for a cable that ends mid-robot, fourth for
one that ends at the tip (where no element follows).

Run ``python3 -m ancf_opt.validation.termination`` for both measurements:

* an axial point force P at the mid node of a straight cantilever with an axial tip
  force F (closed form: u = (F + P) s / EA to the mid node, then F s / EA);
* the benchmark robot of Rao et al. (:mod:`.subsegment`: 20 discs, tendons ending at
  disc 10 and at the tip): each cable's length against the subsegment Cosserat rod's,
  and the position errors of the disc stations around the termination.
"""
from __future__ import annotations

import numpy as np

from ..statics.forward import ForwardSolver
from ..scene import build_model, load_cases, parse_scene
from .subsegment import (RAO_ROBOT, rao_holes, rao_scene, rao_stiffness,
                         subsegment_tendon_solution)

AXIAL = {"youngs_modulus": 54e9, "diameter": 0.0014, "length": 0.4, "mid_force": 4.0,
         "tip_force": 2.0}
"""The straight cantilever of the axial case [Pa, m, m, N, N] (the benchmark robot's
backbone, the tendons' tensions)."""


def axial_errors(elements: int) -> tuple[float, float, float]:
    """(mid-node axial displacement error [m], tip's [m], the mid node's stretch x EA
    [N]) of the axial case on ``elements`` (even) elements."""
    young, diameter, length = (AXIAL[k] for k in ("youngs_modulus", "diameter", "length"))
    ea = young * np.pi * diameter**2 / 4
    data = {"material": {"youngs_modulus": young, "poissons_ratio": 0.3},
            "geometry": {"length": length, "outer_diameter": diameter},
            "mesh": {"elements": elements},
            "solver": {"step_tolerance": 1e-13, "residual_tolerance": 1e-12},
            "loads": [{"kind": "force", "node": elements // 2 + 1, "direction": [-1, 0, 0],
                       "magnitude": AXIAL["mid_force"]},
                      {"kind": "force", "node": "tip", "direction": [-1, 0, 0],
                       "magnitude": AXIAL["tip_force"]}],
            "cases": {"parameter": "lambda", "values": [1.0]}}
    scene = parse_scene(data)
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    nodes = result.nodal_coordinates.reshape(-1, 12)
    total = AXIAL["mid_force"] + AXIAL["tip_force"]
    mid_exact = -total * (length / 2) / ea
    tip_exact = mid_exact - AXIAL["tip_force"] * (length / 2) / ea
    return (float(nodes[elements // 2, 0] - length / 2 - mid_exact),
            float(nodes[-1, 0] - length - tip_exact),
            float((np.linalg.norm(nodes[elements // 2, 3:6]) - 1.0) * ea))


def rao_errors(elements: int) -> dict:
    """Each cable's length error [m] against the subsegment rod, and the position
    errors [m] of disc stations 9, 10 (the termination) and 11 and of the tip, on
    ``elements`` elements (a multiple of 20)."""
    discs = [round(RAO_ROBOT["length"] * k / RAO_ROBOT["discs"], 12)
             for k in range(1, RAO_ROBOT["discs"] + 1)]
    poses, holes = subsegment_tendon_solution(rao_holes(), discs, *rao_stiffness())
    lengths = [sum(np.linalg.norm(holes[i][k + 1] - holes[i][k])
                   for k in range(int(round(end / discs[0]))))
               for i, (_, end, _) in enumerate(rao_holes())]
    scene = parse_scene(rao_scene(elements, RAO_ROBOT["discs"]))
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    e = result.nodal_coordinates
    stations = model.node_positions(e)[::elements // RAO_ROBOT["discs"]]
    error = np.linalg.norm(stations - np.array([r for r, _ in poses]), axis=1)
    return {"length_errors_m": (model.cable_lengths(e) - np.array(lengths)).tolist(),
            "station_errors_m": {k: float(error[k]) for k in (9, 10, 11, 20)}}


def main() -> None:
    print("Axial point force at the mid node (closed form), errors [m]:")
    print("| elements | mid node | tip | mid node stretch x EA [N] (exact: -6 left, -2 right) |")
    print("|---|---|---|---|")
    for n in (10, 20, 40, 80, 160):
        mid, tip, stretch = axial_errors(n)
        print(f"| {n} | {mid:.3e} | {tip:.1e} | {stretch:.3f} |")
    print()
    print("Rao et al.'s robot against the subsegment Cosserat rod, errors [m]:")
    print("| elements | length, cable ending at disc 10 | length, cable ending at the tip "
          "| disc 9 | disc 10 | disc 11 | tip |")
    print("|---|---|---|---|---|---|---|")
    for n in (20, 40, 80, 160):
        r = rao_errors(n)
        s = r["station_errors_m"]
        print(f"| {n} | {r['length_errors_m'][0]:.2e} | {r['length_errors_m'][1]:.2e} | "
              f"{s[9]:.1e} | {s[10]:.1e} | {s[11]:.1e} | {s[20]:.1e} |")


if __name__ == "__main__":
    main()
