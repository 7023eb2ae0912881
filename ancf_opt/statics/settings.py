"""Forward statics settings, checked once; the solver (:mod:`.forward`) is made from them.

(The inverse settings live with the inverse problem, :mod:`.inverse.problem`.)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..core.options import AT_LEAST_ONE, POSITIVE, Range, check_options, option

Method = Literal["mip", "displacement", "rootfinder"]
Predictor = Literal["tangent", "extrapolation"]
Element = Literal["auto", "planar", "spatial"]


@dataclass(frozen=True)
class ForwardSettings:
    """Newton and load-stepping controls of one forward solve (tolerances dimensionless),
    each field documented and range-checked where it is declared (:func:`.options.option`)."""

    element: Element = option(
        "auto", "what Newton runs on: planar (the 4-coordinate planar element of a planar "
        "structural scene without cables; an error where there is none), spatial (the 3D "
        "element), auto (planar where there is one)")
    method: Method = option("mip", "inner Newton iteration: mip, displacement, rootfinder")
    predictor: Predictor = option(
        "tangent", "Newton start of a load step: tangent (the last equilibrium moved along "
        "dp/ds = K^-1 dQ_ext/du du, the exact first-order prediction) or extrapolation "
        "through the last load steps")
    predictor_order: int = option(1, "load steps extrapolation uses (0 none, 1 secant)",
                                  Range(0, 3))
    step_tolerance: float = option(
        1e-9, "|dp| (Euclidean, positions / length scale) that ends a Newton solve (Eq. 41)",
        POSITIVE)
    residual_tolerance: float = option(
        1e-8, "|Q|_inf relative to the force scale (max of the generalized load and "
        "EI / L^2) that ends it", POSITIVE)
    path_tolerance: float = option(
        1e-5, "both tolerances for the intermediate load steps, which only start the next "
        "step", POSITIVE)
    initial_load_step: float = option(0.5, "first load-factor increment",
                                      Range(0.0, 1.0, low_closed=False))
    min_load_step: float = option(1e-4, "smallest increment before giving up", POSITIVE)
    max_step_iterations: int = option(15, "Newton iterations before a step counts as failed",
                                      AT_LEAST_ONE)
    grow_below: int = option(
        8, "a step converged in at most this many iterations doubles the next (in at most "
        "half as many: quadruples it)", AT_LEAST_ONE)
    max_iterations: int = option(2000, "Newton iterations over the whole solve", AT_LEAST_ONE)
    time_limit_s: float = option(120.0, "wall time of one solve", POSITIVE, unit="s")
    length_tolerance: float = option(
        1e-12, "cables commanded by length: |l - l_commanded| / L at which a taut cable is "
        "at its length (the tensions' Newton iteration, :mod:`.length_control`)", POSITIVE)
    max_length_iterations: int = option(
        50, "cables commanded by length: Newton iterations on the tensions (each a warm "
        "forward solve)", AT_LEAST_ONE)

    contact_points: int = option(
        4, "obstacles: contact candidate points inside every element, evenly spaced (the "
        "free nodes and every disc are candidates too; more are added where the surface "
        "penetrates between them, :mod:`.contact.candidates`)", Range(0, 64))
    gap_tolerance: float = option(
        1e-10, "obstacles: penetration / L between candidates that adds a candidate there "
        "(the centre line is projected onto every obstacle after each load step)", POSITIVE)

    def __post_init__(self) -> None:
        check_options(self, "solver")
