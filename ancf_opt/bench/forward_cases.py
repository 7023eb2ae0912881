"""What the forward benchmark runs: its models, continuum candidates, sections, paths
and timing rounds (shared by the run and its report)."""
from __future__ import annotations

from ..model.codegen import DEFAULT_FLAGS, NATIVE_FLAGS

MODELS = {"structural": {"model": "structural"},
          "continuum": {"model": "continuum"}}
CONTINUUM_CANDIDATES = (("none", "section", None), ("split_axial", "gradients", 5),
                        ("split_axial", "section", 5), ("split_axial", "section", 2),
                        ("centreline_poisson", "section", None),
                        ("fibre_stretch", "gradients", 5), ("fibre_stretch", "section", 5),
                        ("fibre_stretch", "section", 2))
"""(locking remedy, moment frame, Gauss points of the section's in-plane strains; None
where the remedy integrates them with the rest) measured under refinement; split_axial
with the paper's G was the default before issue 14, fibre_stretch with the section frame
and the full rule in 0.6.0, on the 2-point in-plane rule now."""
SLENDER_DIAMETERS = (0.02, 0.01, 0.005, 0.0025)
"""Solid sections [m] of the slenderness table (L = 0.4 m: L / D = 20 .. 160)."""
IN_PLANE_RULES = (2, 5)
"""Gauss points of the in-plane strains compared in the slenderness table."""
CONTINUUM_SECTIONS = (("solid D = 20 mm", 0.3, 0.01, 0.0), ("solid D = 20 mm", 0.4, 0.01, 0.0),
                      ("solid D = 20 mm", 0.45, 0.01, 0.0), ("solid D = 20 mm", 0.49, 0.01, 0.0),
                      ("tube D = 16, d = 10 mm", 0.4, 0.008, 0.005))
"""(label, Poisson's ratio, outer and inner radius [m]) of the default continuum element's
materials-and-sections table."""
DIRECTOR_ROD_AXIAL = {"split_axial": "green_lagrange", "fibre_stretch": "stretch"}
"""The axial strain of each remedy's director-rod limit (the others have none)."""
PATHS = (("structural", "planar"), ("structural", "spatial"), ("continuum", "spatial"))
"""(elastic model, solver.element) of the timed rows: the structural model on the planar
element (the default for these planar scenes) and on the 3D element, the continuum model."""
ELEMENT_LABELS = {"planar": "planar", "spatial": "3D"}
TIMED_LAMBDAS = (1.0, 2.0)
"""The rolling-up cases whose cold solves are timed (issue 13's must-show)."""
TIMING_ROUNDS = 5
"""Rounds of the timed solves and of the per-iteration breakdown (medians over them are
reported)."""
ELEMENT_TANGENT_ROWS = (
    ("structural", "structural", None, NATIVE_FLAGS),
    ("continuum (closed-form section)", "continuum", None, NATIVE_FLAGS),
    # a point per volume point: minutes to compile at -O1, so -O0 shows the point
    ("continuum (section quadrature)", "continuum", "quadrature", DEFAULT_FLAGS))
"""(label, model, section_integral or None for the default, gcc flags) of the element
tangent table."""
