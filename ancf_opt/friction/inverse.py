"""The inverse with friction: the motor commands that put the tip at a wanted point, given
the state the robot is in (which way each tendon last moved, :class:`.results.ChainState`).

With friction the same tip needs a different command on the way out than on the way
back, so the inverse is posed from the previous state: every evaluation is one friction
step (:class:`.step.FrictionSteps`) from that state. The commands (tensions T_0, or motor
displacements) within their bounds minimize |r_tip(w) - r_target|^2 / L^2 by scipy's
bounded trust region (``least_squares``, ``trf``) with the exact Jacobian of the step:
R(z, w) = 0 at the solution gives dz/dw = -J^{-1} dR/dw (J the semismooth Newton's
Jacobian on the holes' states found, exact where they do not change), then
dp/dw = (dp/dT) dz_T. The verdict is from the mechanics: reached within the tolerance;
else unreachable only when the trust region converged with a projected gradient below
:data:`CERTIFICATE` (the closest point within the bounds, for these states), else failed
with the reason.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..element.kinematics import COORDINATES_PER_NODE
from ..statics.forward import ForwardResult
from ..statics.length_control import LengthCommand
from .results import ChainState, FrictionStep
from .step import FrictionSteps

CERTIFICATE = 1e-8
"""Projected gradient of the scaled squared distance [-] below which a closest point is
certified (first-order optimal within the bounds)."""


@dataclass(frozen=True)
class FrictionReach:
    """The outcome: ``commands`` (n_actuated,) [N or m], the friction ``step`` they give,
    the tip's distance from the target / L, the verdict ("reached", "unreachable",
    "failed") with its reason, the projected gradient of the closest-point problem and the
    friction steps evaluated."""

    commands: np.ndarray
    step: FrictionStep | None
    tip_error_L: float
    verdict: str
    reason: str
    projected_gradient: float
    evaluations: int


def reach_tip(steps: FrictionSteps, loads: np.ndarray, target: np.ndarray,
              actuated: tuple[int, ...], lower: np.ndarray, upper: np.ndarray,
              previous: tuple[ChainState, ...] | None, start: np.ndarray,
              initial: ForwardResult | None = None, tolerance_L: float = 1e-6
              ) -> FrictionReach:
    """The commands of the cables ``actuated`` (indices among the model's cables, each a
    chain of ``steps``: by tension its T_0 [N], by length its displacement [m]) within
    [``lower``, ``upper``] that put the tip at ``target`` (3,) [m] from the ``previous``
    states, starting at ``start``; ``loads`` u gives every other load and command."""
    model = steps.solver.model
    index = {c.cable: i for i, c in enumerate(steps.chains)}
    missing = [k for k in actuated if k not in index]
    if missing:
        raise ValueError(f"actuated: cables {missing} are no chains of these steps (a cable "
                         f"needs friction or a length command)")
    if not (len(lower) == len(upper) == len(start) == len(actuated)):
        raise ValueError(f"lower, upper, start: one entry per actuated cable "
                         f"({len(actuated)})")
    chains = [index[k] for k in actuated]
    by_length = [steps.chains[i].cable in steps.by_length for i in chains]
    target = np.asarray(target, dtype=float)
    tip_rows = COORDINATES_PER_NODE * (model.reference_coordinates.size
                                       // COORDINATES_PER_NODE - 1) + np.arange(3)
    cache: dict[bytes, FrictionStep] = {}
    last: list[ForwardResult | None] = [initial]

    def solved(w: np.ndarray) -> FrictionStep:
        key = w.tobytes()
        if key not in cache:
            u = np.array(loads, dtype=float)
            commands = []
            for i, value, length in zip(chains, w, by_length):
                chain = steps.chains[i]
                if length:
                    old = steps.by_length[chain.cable]
                    commands.append(LengthCommand(chain.cable, old.rest_length, float(value),
                                                  old.stiffness))
                else:
                    u[chain.slots[0]] = value
            others = tuple(c for k, c in steps.by_length.items()
                           if k not in {command.cable for command in commands})
            step = steps.solve(u, previous, last[0], tuple(commands) + others,
                               derivatives=True)
            if not step.converged:
                raise _StepFailed(step)
            cache[key] = step
            last[0] = step.forward
        return cache[key]

    def residual(w):
        step = solved(w)
        return (step.forward.nodal_coordinates[tip_rows] - target) / model.length

    def jacobian(w):
        step = solved(w)
        n_t = steps.n_tensions
        rhs = np.zeros((2 * n_t, len(chains)))
        for column, (i, length) in enumerate(zip(chains, by_length)):
            chain, begin = steps.chains[i], steps.offsets[i]
            slack = step.chains[i].slack    # a slack cable's displacement moves nothing
            rhs[n_t + begin + chain.n_pieces - 1, column] = \
                (0.0 if slack else 1.0) if length else -1.0
        dz = -np.linalg.solve(step.jacobian, rhs)
        de = model.free_map.step(step.tension_derivatives.sensitivity @ dz[:n_t])
        return de[tip_rows] / model.length

    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    try:
        fit = least_squares(residual, np.clip(start, lower, upper), jac=jacobian,
                            bounds=(lower, upper), method="trf", x_scale="jac",
                            xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=100)
    except _StepFailed as failure:
        return FrictionReach(np.full(len(chains), np.nan), failure.step, np.nan, "failed",
                             f"a friction step failed: {failure.step.status}", np.nan,
                             len(cache))
    step = solved(fit.x)
    error = float(np.linalg.norm(fit.fun))
    gradient = jacobian(fit.x).T @ fit.fun
    free = ~(((fit.x <= lower) & (gradient > 0)) | ((fit.x >= upper) & (gradient < 0)))
    projected = float(np.max(np.abs(gradient[free]), initial=0.0))
    if error <= tolerance_L:
        verdict, reason = "reached", f"tip within {error:.1e} L"
    elif projected <= CERTIFICATE:
        verdict, reason = "unreachable", (f"closest point {error:.3e} L away, projected "
                                          f"gradient {projected:.1e} (certified)")
    else:
        verdict, reason = "failed", (f"the trust region stopped ({fit.message}) "
                                     f"{error:.3e} L away with projected gradient "
                                     f"{projected:.1e}")
    return FrictionReach(fit.x.copy(), step, error, verdict, reason, projected, len(cache))


class _StepFailed(RuntimeError):
    def __init__(self, step: FrictionStep):
        super().__init__(step.status)
        self.step = step
