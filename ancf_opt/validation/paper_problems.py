"""The paper's benchmark robots as scene dicts, for tests and benchmarks (Section 6).

Polyurethane (E = 40 MPa, nu = 0.4, 1200 kg/m^3), L = 0.4 m. The shipped TOML files in
``problems/`` describe the same robots for the command line.
"""
from __future__ import annotations

import math

import numpy as np

from .references import chain_of_arcs_tip, director_rod_chain_tip

LENGTH, YOUNG, POISSON, DENSITY = 0.4, 40.0e6, 0.4, 1200.0
WIDE, THIN = 0.02, 0.01
"""Outer diameters [m] of the stepped robot's odd and even segments."""
SEGMENTS = 16


def stepped_robot_scene(elements_per_segment: int = 1, average: str = "mean_diameter",
                        lambdas: tuple[float, ...] = (0.5, 1.0),
                        elastic: dict | None = None) -> dict:
    """The stepped robot of Section 6.2 (tip moment lambda pi E I_ave / L about body y)
    with each of its 16 segments meshed by ``elements_per_segment`` elements."""
    k = elements_per_segment
    return {
        "name": "stepped_robot",
        "material": {"youngs_modulus": YOUNG, "poissons_ratio": POISSON, "density": DENSITY},
        "geometry": {"length": LENGTH, "outer_diameter": [WIDE] * k + [THIN] * k,
                     "average_second_moment": average},
        "mesh": {"elements": SEGMENTS * k},
        "elastic": elastic or {"model": "structural"},
        "loads": [{"kind": "moment", "node": "tip", "direction": [0.0, 1.0, 0.0],
                   "magnitude": 1.0, "unit": "pi*EI_ave/L"}],
        "cases": {"parameter": "lambda", "values": list(lambdas)},
    }


def _segment_curvatures(moment: float) -> np.ndarray:
    inertia = np.array([math.pi * WIDE**4 / 64, math.pi * THIN**4 / 64] * (SEGMENTS // 2))
    return moment / (YOUNG * inertia)


def stepped_robot_exact_tip(moment: float) -> np.ndarray:
    """Tip (3,) [m] of the inextensible stepped robot under a tip moment [N m] about y:
    a chain of arcs with curvature M / (E I_e) per segment."""
    return chain_of_arcs_tip(_segment_curvatures(moment), np.full(SEGMENTS, LENGTH / SEGMENTS))


def stepped_robot_director_rod_tip(moment: float) -> np.ndarray:
    """Tip (3,) [m] of the stepped robot as a director rod (the continuum element's
    limit with the fibre stretch): a chain of director-rod arcs, one per segment."""
    radii = np.array([WIDE / 2, THIN / 2] * (SEGMENTS // 2))
    return director_rod_chain_tip(moment, YOUNG, POISSON, radii, np.zeros(SEGMENTS),
                                  np.full(SEGMENTS, LENGTH / SEGMENTS))


def stepped_robot_exact_strain_range(moment: float) -> tuple[float, float]:
    """Outer-fibre Green-Lagrange strain range of that chain of arcs: the fibre at R
    stretches to 1 +- k R, so E_xx = +-k R + (k R)^2 / 2, largest in the thin segments."""
    kr = _segment_curvatures(moment) * np.array([WIDE / 2, THIN / 2] * (SEGMENTS // 2))
    return float(np.min(-kr + kr**2 / 2)), float(np.max(kr + kr**2 / 2))
