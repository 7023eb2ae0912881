"""Forward statics settings, checked once; the solver (:mod:`.forward`) is made from them.

(The inverse settings live with the inverse problem, :mod:`.inverse.problem`.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

Method = Literal["mip", "displacement", "rootfinder"]
Predictor = Literal["tangent", "extrapolation"]
Element = Literal["auto", "planar", "spatial"]


@dataclass(frozen=True)
class ForwardSettings:
    """Newton and load-stepping controls; tolerances are dimensionless.

    element: what the Newton iteration runs on: ``spatial``, the model's 3D element;
    ``planar``, its planar twin (:mod:`.planar`, 4 coordinates per node; an error where
    there is none); ``auto``, the planar twin where there is one;
    predictor: how a load step's Newton iteration starts: ``tangent`` (the last
    equilibrium moved along dp/ds = K^-1 dQ_ext/du du, the exact first-order prediction)
    or ``extrapolation`` through the last load steps;
    predictor_order: load steps extrapolated from (1: secant);
    step_tolerance: |dp| (Euclidean, positions / length_scale) that ends a Newton solve;
    residual_tolerance: |Q|_inf relative to the force scale (max of the generalized
    load and EI / L^2); path_tolerance: both tolerances for the intermediate load steps,
    which only start the next step; initial_load_step, min_load_step: load-factor increments;
    max_step_iterations: Newton iterations before a step counts as failed;
    grow_below: a step that converged in at most this many iterations doubles the next
    (in at most half as many: quadruples it);
    max_iterations and time_limit_s [s]: budget of one solve over all steps.
    """

    element: Element = "auto"
    method: Method = "mip"
    predictor: Predictor = "tangent"
    predictor_order: int = 1
    step_tolerance: float = 1e-9
    residual_tolerance: float = 1e-8
    path_tolerance: float = 1e-5
    initial_load_step: float = 0.5
    min_load_step: float = 1e-4
    max_step_iterations: int = 15
    grow_below: int = 8
    max_iterations: int = 2000
    time_limit_s: float = 120.0

    def __post_init__(self) -> None:
        if self.method not in ("mip", "displacement", "rootfinder"):
            raise ValueError(f"solver.method must be mip, displacement or rootfinder, "
                             f"got {self.method!r}")
        for name in ("step_tolerance", "residual_tolerance", "path_tolerance", "min_load_step",
                     "time_limit_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"solver.{name} must be > 0, got {value}")
        if self.element not in ("auto", "planar", "spatial"):
            raise ValueError(f"solver.element must be auto, planar or spatial, "
                             f"got {self.element!r}")
        if self.predictor not in ("tangent", "extrapolation"):
            raise ValueError(f"solver.predictor must be tangent or extrapolation, "
                             f"got {self.predictor!r}")
        if not 0 < self.initial_load_step <= 1:
            raise ValueError(f"solver.initial_load_step must lie in (0, 1], "
                             f"got {self.initial_load_step}")
        if self.predictor_order not in (0, 1, 2, 3):
            raise ValueError(f"solver.predictor_order must be 0 (none), 1 (secant), 2 or 3, "
                             f"got {self.predictor_order}")
        for name in ("max_step_iterations", "grow_below", "max_iterations"):
            if getattr(self, name) < 1:
                raise ValueError(f"solver.{name} must be >= 1, got {getattr(self, name)}")
