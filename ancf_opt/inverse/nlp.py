"""The full-space NLP (``method = "nlp"``) and the paper's ISM (``method = "ism"``).

NLP: IPOPT (``casadi.nlpsol``, exact Hessian) over the free nodal coordinates and the
moments, inside the actuator bounds, with the B-spline target shape p* in the
objective. Formulation ``equality`` imposes equilibrium Q(p, M) = 0 (Eq. 38) as
constraints and minimizes

    w_tip |r_tip - r_target|^2 / L^2 + w_shape mean|r_node - r*_node|^2 / L^2
    + w_effort mean((m / m_scale)^2),

``penalty`` moves the equilibrium residual into the objective (+ w_residual mean(Q^2))
and keeps only the bounds. Variables are scaled to O(1): positions by L, moments by the
moment scale, residual rows energy-consistently (position rows times L, all divided by
E I / L). Every solve starts from a primal point that is in equilibrium (a forward
solve, see :class:`.solver.InverseSolver`) and from the last multipliers.

ISM (paper Eqs. 66-67): at the target shape p* the residual is linear in the moments,
Q(p*, M) = Q_k(p*) - A M, so M = A^+ Q_k(p*) (least squares on the scaled rows, exact A
by AD). It ignores the bounds (a result outside them is flagged, not clipped).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.interrupts import solver_call
from .problem import InverseProblem, Weights
from .result import NlpState


@dataclass(frozen=True)
class NlpOutcome:
    """One IPOPT solve: moments (n_act,) [N m], the solution to warm-start from, IPOPT's
    status, success and iteration count."""

    moments: np.ndarray
    state: NlpState
    status: str
    success: bool
    iterations: int


def _scaled_residual(problem: InverseProblem, x: ca.MX) -> ca.MX:
    n = problem.model.n_free
    p = ca.DM(problem.coordinate_scale) * x[:n]
    moments = problem.moment_scale * x[n:]
    u = ca.vertcat(ca.DM(problem.fixed_loads), ca.DM(problem.actuation.load_matrix()) @ moments)
    residual_scale = problem.coordinate_scale / problem.bending_moment_scale
    return ca.DM(residual_scale) * problem.model.residual_function(p, u)


class FullSpaceNlp:
    """The IPOPT instance, built once from a problem; bounds are given per solve.

    ``tip_constraint``: the problem Newton solves (:mod:`.newton`) instead: the tip on the
    target as equality constraints (r_tip - r*) / L = 0 and the tip term left out of the
    objective, an independent check of Newton's optimum."""

    def __init__(self, problem: InverseProblem, tip_constraint: bool = False):
        self.problem = problem
        settings, n = problem.settings, problem.model.n_free
        n_act = problem.actuation.count
        x = ca.MX.sym("x", n + n_act)
        # Parameters: tip [m], the scaled target shape, then the three weights
        # (parameters, so a refinement re-solves with smaller ones without a rebuild).
        target = ca.MX.sym("target", 3 + n + 3)
        tip_weight, shape_weight, effort_weight = (target[3 + n + k] for k in range(3))
        p_s, m_s = x[:n], x[n:]
        reference_tip = problem.tip(problem.model.reference_coordinates)
        tip = ca.vertcat(*[problem.length * p_s[int(k)] if k >= 0 else float(reference_tip[i])
                           for i, k in enumerate(problem.tip_index)])
        # The shape distance counts nodal positions only: a cable-driven stepped robot
        # kinks at its thin segments, so its gradients cannot follow a smooth B-spline.
        rows = problem.position_rows
        shape_rows = ca.DM.triplet(list(range(rows.size)), rows.tolist(),
                                   ca.DM.ones(rows.size), rows.size, n)
        residual = _scaled_residual(problem, x)
        tip_rows = [i for i, k in enumerate(problem.tip_index) if k >= 0]
        tip_gap = (tip - target[:3])[tip_rows] / problem.length
        objective = ((0 if tip_constraint else tip_weight * ca.sumsqr(tip_gap))
                     + shape_weight * ca.sumsqr(shape_rows @ (p_s - target[3:3 + n]))
                     / rows.size
                     + effort_weight * ca.sumsqr(m_s) / n_act)
        if settings.formulation == "penalty":
            objective = objective + settings.residual_weight * ca.sumsqr(residual) / n
        # Expanded to SX once: the scalar graph's derivatives are several times cheaper
        # to evaluate than those of the mapped MX graph.
        constraints = ca.vertcat(*([residual] if settings.formulation == "equality" else []),
                                 *([tip_gap] if tip_constraint else []))
        nlp_function = ca.Function("inverse_nlp", [x, target],
                                   [objective, constraints]).expand()
        xs, ps = ca.SX.sym("x", x.numel()), ca.SX.sym("target", target.numel())
        fs, gs = nlp_function(xs, ps)
        nlp = {"x": xs, "p": ps, "f": fs}
        if gs.numel():
            nlp["g"] = gs
        # Every solve starts from an equilibrium with the last multipliers, so one
        # warm-start instance serves all: primal and dual start, small barrier parameter.
        push = 1e-9
        self._solver = ca.nlpsol("inverse_statics", "ipopt", nlp, {
            "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": settings.max_iterations, "ipopt.tol": settings.tolerance,
            "ipopt.hessian_approximation": settings.hessian,
            # IPOPT relaxes bounds by 1e-8 by default; actuator limits are hard.
            "ipopt.bound_relax_factor": 0.0,
            "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": settings.warm_mu_init,
            "ipopt.warm_start_bound_push": push, "ipopt.warm_start_mult_bound_push": push,
            "ipopt.warm_start_slack_bound_push": push})
        self.n_constraints = gs.numel()

    def primal(self, p: np.ndarray, moments: np.ndarray) -> np.ndarray:
        """Scaled primal x of free coordinates p [m, -] and moments [N m]."""
        problem = self.problem
        return np.concatenate([p / problem.coordinate_scale, moments / problem.moment_scale])

    def solve(self, target_coordinates: np.ndarray, weights: Weights, lower: np.ndarray,
              upper: np.ndarray, x0: np.ndarray,
              multipliers: tuple[np.ndarray, np.ndarray] | None) -> NlpOutcome:
        """One IPOPT solve from the scaled primal x0 (and multipliers, else zeros)."""
        problem, n = self.problem, self.problem.model.n_free
        shape = problem.model.free_coordinates(target_coordinates) / problem.coordinate_scale
        scale = problem.moment_scale
        lbx = np.concatenate([np.full(n, -np.inf), lower / scale])
        ubx = np.concatenate([np.full(n, np.inf), upper / scale])
        if multipliers is None:
            multipliers = (np.zeros(x0.size), np.zeros(self.n_constraints))
        args = {"p": np.concatenate([problem.tip(target_coordinates), shape,
                                     [weights.tip, weights.shape, weights.effort]]),
                "lbx": lbx, "ubx": ubx, "x0": np.clip(x0, lbx, ubx),
                "lam_x0": multipliers[0], "lam_g0": multipliers[1]}
        if self.n_constraints:
            args.update(lbg=0.0, ubg=0.0)
        with solver_call():
            solution = self._solver(**args)
        stats = self._solver.stats()
        x = np.array(solution["x"]).ravel()
        state = NlpState(x, np.array(solution["lam_x"]).ravel(),
                         np.array(solution["lam_g"]).ravel())
        return NlpOutcome(x[n:] * scale, state, str(stats["return_status"]),
                          bool(stats["success"]), int(stats["iter_count"]))

    def tip_error_L(self, outcome: NlpOutcome, target_tip: np.ndarray) -> float:
        """The NLP's own tip error / L (before any forward check)."""
        problem, n = self.problem, self.problem.model.n_free
        e = problem.model.nodal_coordinates(outcome.state.primal[:n] * problem.coordinate_scale)
        return float(np.linalg.norm(problem.tip(e) - target_tip) / problem.length)


class InverseStaticsModel:
    """The paper's ISM (Eqs. 66-67), built once from a problem."""

    def __init__(self, problem: InverseProblem):
        self.problem = problem
        p_s = ca.MX.sym("p", problem.model.n_free)
        m_s = ca.MX.sym("m", problem.actuation.count)
        residual = _scaled_residual(problem, ca.vertcat(p_s, m_s))
        # Q is linear in the moments: Q = Q(p*, 0) + A m.
        self._function = ca.Function("ism", [p_s, m_s], [residual, ca.jacobian(residual, m_s)])

    def moments(self, target_coordinates: np.ndarray) -> np.ndarray:
        """Least-squares moments (n_act,) [N m] that make the target shape an equilibrium."""
        problem = self.problem
        shape = problem.model.free_coordinates(target_coordinates) / problem.coordinate_scale
        q0, a = (np.array(v) for v in self._function(shape, np.zeros(problem.actuation.count)))
        m_s, *_ = np.linalg.lstsq(a, -q0.ravel(), rcond=None)
        return m_s * problem.moment_scale
