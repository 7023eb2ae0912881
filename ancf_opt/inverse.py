"""Inverse statics: cable moments that put the robot's tip on a target (Sections 5, 6.3).

The problem (:class:`InverseProblem`) holds the model, which nodes carry a moment about
which axis, the actuator bounds, the weights and the settings; the solver
(:class:`InverseSolver`) is made from a problem once and then solves any number of
targets. Two methods:

``nlp`` (default)
    IPOPT (``casadi.nlpsol``, exact Hessian) over the free nodal coordinates and the
    moments, inside the actuator bounds, with the B-spline target shape p* in the
    objective. Formulation ``equality`` imposes equilibrium Q(p, M) = 0 (Eq. 38) as
    constraints and minimizes

        w_tip |r_tip - r_target|^2 / L^2 + w_shape mean|r_node - r*_node|^2 / L^2
        + w_effort mean(m^2),

    ``penalty`` moves the equilibrium residual into the objective
    (+ w_residual mean(Q^2)) and keeps only the bounds. Variables are scaled to O(1):
    positions by L, moments by the moment scale, residual rows energy-consistently
    (position rows times L, all divided by E I / L). A solve starts from the previous
    target's solution (primal-dual warm start), or by continuation from the straight
    robot; when the shape and effort terms pull the tip off the target, it is refined
    with those weights scaled down.
``ism``
    The paper's inverse statics model (Eqs. 66-67): at the target shape p* the residual is
    linear in the moments, Q(p*, M) = Q_k(p*) - A M, so M = A^+ Q_k(p*) (least squares on
    the scaled rows, exact A by AD). It ignores the bounds (a result outside them is
    flagged, not clipped).

Every result is verified by a forward solve (:mod:`.forward`) with the found moments,
continued from the previous verified shape along the load path; the tip error reported
is that of the forward solve, never the NLP's own variables.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Literal

import casadi as ca
import numpy as np

from .element import COORDINATES_PER_NODE, POSITION
from .forward import ForwardResult, ForwardSettings, ForwardSolver
from .model import BeamModel
from .target import TargetShape, TipTarget, target_shape

Method = Literal["nlp", "ism"]
Formulation = Literal["equality", "penalty"]


@dataclass(frozen=True)
class Actuation:
    """Moments about fixed axes at chosen nodes: node numbers (1-based, as in the paper),
    axes (n_act, 3) [-] in the structure frame, and bounds (n_act,) [N m] on the signed
    moment about each axis (``-inf``/``inf`` for none)."""

    nodes: tuple[int, ...]
    axes: tuple[tuple[float, float, float], ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.nodes)
        if not n:
            raise ValueError("inverse.actuated_nodes: at least one node is needed")
        if len(set(self.nodes)) != n:
            raise ValueError("inverse.actuated_nodes: a node is listed twice")
        if not (len(self.axes) == len(self.lower) == len(self.upper) == n):
            raise ValueError("actuation: axes and bounds need one entry per node")
        for node, lo, hi in zip(self.nodes, self.lower, self.upper):
            if math.isnan(lo) or math.isnan(hi) or not lo <= hi:
                raise ValueError(f"inverse bounds of node {node}: need lower <= upper, got "
                                 f"[{lo}, {hi}] N m")

    @property
    def count(self) -> int:
        return len(self.nodes)

    def load_matrix(self) -> np.ndarray:
        """B (3 n_act, n_act): the moment vectors u = B m of signed moments m [N m]."""
        b = np.zeros((3 * self.count, self.count))
        for k, axis in enumerate(self.axes):
            b[3 * k:3 * k + 3, k] = np.asarray(axis) / np.linalg.norm(axis)
        return b


@dataclass(frozen=True)
class InverseSettings:
    """Method, weights and IPOPT controls (weights are dimensionless: every term is
    scaled to O(1) before weighting).

    tip_tolerance: forward-verified tip error / L at or below which a target is reached;
    continuation_step: tip step / L of the continuation that starts a cold solve;
    retry_cold: retry a failed warm start as a cold continuation (slow for unreachable
    targets, so a workspace study may turn it off);
    refine_tip_above, refine_factor: when the NLP's own tip error / L exceeds the first,
    the solve is repeated warm with the shape and effort weights times the second;
    max_iterations: IPOPT iterations per solve; tolerance: IPOPT's ``tol``;
    warm_mu_init: IPOPT's barrier parameter for warm starts from a previous solution.
    """

    method: Method = "nlp"
    formulation: Formulation = "equality"
    tip_weight: float = 1.0
    shape_weight: float = 1e-4
    effort_weight: float = 1e-5
    residual_weight: float = 1e6
    tip_tolerance: float = 1e-4
    continuation_step: float = 0.05
    refine_tip_above: float = 1e-7
    refine_factor: float = 1e-3
    max_iterations: int = 500
    tolerance: float = 1e-10
    warm_start: bool = True
    retry_cold: bool = True
    warm_mu_init: float = 1e-6
    hessian: Literal["exact", "limited-memory"] = "exact"

    def __post_init__(self) -> None:
        if self.method not in ("nlp", "ism"):
            raise ValueError(f"inverse.method: choose nlp or ism, got {self.method!r}")
        if self.formulation not in ("equality", "penalty"):
            raise ValueError(f"inverse.formulation: choose equality or penalty, got "
                             f"{self.formulation!r}")
        if self.hessian not in ("exact", "limited-memory"):
            raise ValueError(f"inverse.hessian: choose exact or limited-memory, got "
                             f"{self.hessian!r}")
        for name in ("tip_weight", "shape_weight", "effort_weight", "residual_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"inverse.{name} must be >= 0, got {value}")
        if not self.tip_weight > 0:
            raise ValueError("inverse.tip_weight must be > 0")
        for name in ("tip_tolerance", "tolerance", "warm_mu_init", "refine_tip_above",
                     "continuation_step",
                     "refine_factor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"inverse.{name} must be > 0, got {value}")
        if self.max_iterations < 1:
            raise ValueError(f"inverse.max_iterations must be >= 1, got {self.max_iterations}")


@dataclass
class InverseProblem:
    """What to solve: a model whose last ``actuation.count`` loads are the actuated
    moments (any loads before them are constant, ``fixed_loads`` (3 n_fixed,) [N, N m,
    m/s^2]), the actuation, the settings and the forward settings used to verify."""

    model: BeamModel
    actuation: Actuation
    settings: InverseSettings = field(default_factory=InverseSettings)
    forward: ForwardSettings = field(default_factory=ForwardSettings)
    fixed_loads: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n_moment = 3 * self.actuation.count
        self.fixed_loads = np.asarray(self.fixed_loads, dtype=float)
        if self.fixed_loads.size + n_moment != self.model.n_load_parameters:
            raise ValueError("the model's loads must be the fixed loads followed by one "
                             "moment per actuated node")

    def loads(self, moments: np.ndarray) -> np.ndarray:
        """The model's load vector u for signed moments (n_act,) [N m]."""
        return np.concatenate([self.fixed_loads, self.actuation.load_matrix() @ moments])

    @property
    def length(self) -> float:
        return float(np.sum(self.model.properties[:, 0]))

    @property
    def moment_scale(self) -> float:
        """[N m]: the largest finite bound, else E I / L of the stiffest element."""
        bounds = np.abs(np.concatenate([self.actuation.lower, self.actuation.upper]))
        finite = bounds[np.isfinite(bounds) & (bounds > 0)]
        return float(finite.max()) if finite.size else self.bending_moment_scale

    @property
    def bending_moment_scale(self) -> float:
        young, r_out, r_in = (self.model.properties[:, k] for k in (1, 3, 4))
        return float(np.max(young * np.pi * (r_out**4 - r_in**4) / 4)) / self.length


@dataclass
class InverseResult:
    """One target: moments (n_act,) [N m] and their forward check.

    reached: the forward check converged and its tip is within tip_tolerance L;
    tip_error_L: forward-verified |tip - target| / L; status: IPOPT's return status (or
    ``least squares``) and, when not reached, why; active_bounds: node numbers whose
    moment sits on a bound; bounds_respected: every moment within its bounds.
    """

    name: str
    method: str
    target_tip: np.ndarray
    moments: np.ndarray
    reached: bool
    status: str
    solver_success: bool
    iterations: int
    solve_time_s: float
    forward_time_s: float
    tip_error_L: float
    tip: np.ndarray
    active_bounds: list[int]
    bounds_respected: bool
    forward: ForwardResult = field(repr=False)
    primal: np.ndarray | None = field(default=None, repr=False)
    multipliers: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)


@dataclass
class _Start:
    """A warm start: the target tip it solved, the primal x and the (lam_x, lam_g)."""

    target_tip: np.ndarray
    primal: np.ndarray
    multipliers: tuple[np.ndarray, np.ndarray]


class InverseSolver:
    """Made once from an :class:`InverseProblem`; ``solve`` a target, ``trajectory`` many."""

    def __init__(self, problem: InverseProblem):
        self.problem = problem
        model = problem.model
        self.forward = ForwardSolver(model, problem.forward)
        free = ~model.fixed
        is_position = np.tile(np.arange(COORDINATES_PER_NODE) < POSITION + 3,
                              model.n_elements + 1)[free]
        length = problem.length
        self._coordinate_scale = np.where(is_position, length, 1.0)
        self._residual_scale = self._coordinate_scale / problem.bending_moment_scale
        self._tip_index = model.free_index[-COORDINATES_PER_NODE:][:3]
        if np.all(self._tip_index < 0):
            raise ValueError("inverse statics needs a free tip position")
        self._n_free = model.n_free
        self._build_nlp()
        self._build_ism()

    # -- symbolic problem ---------------------------------------------------------------
    def _scaled_residual(self, x: ca.MX) -> ca.MX:
        problem, n = self.problem, self._n_free
        p = ca.DM(self._coordinate_scale) * x[:n]
        moments = problem.moment_scale * x[n:]
        u = ca.vertcat(ca.DM(problem.fixed_loads),
                       ca.DM(problem.actuation.load_matrix()) @ moments)
        return ca.DM(self._residual_scale) * problem.model.residual_function(p, u)

    def _build_nlp(self) -> None:
        problem, settings, n = self.problem, self.problem.settings, self._n_free
        n_act = problem.actuation.count
        x = ca.MX.sym("x", n + n_act)
        # Parameters: tip [m], the scaled target shape, then the shape and effort weights
        # (parameters, so a refinement re-solves with smaller ones without a rebuild).
        target = ca.MX.sym("target", 3 + n + 2)
        shape_weight, effort_weight = target[3 + n], target[4 + n]
        p_s, m_s = x[:n], x[n:]
        reference_tip = problem.model.reference_coordinates[-COORDINATES_PER_NODE:][:3]
        tip = ca.vertcat(*[length_scale * p_s[int(k)] if k >= 0 else float(reference_tip[i])
                           for i, (k, length_scale) in enumerate(
                               zip(self._tip_index, [problem.length] * 3))])
        # The shape distance counts nodal positions only: a cable-driven stepped robot
        # kinks at its thin segments, so its gradients cannot follow a smooth B-spline.
        positions = np.flatnonzero(self._coordinate_scale != 1.0)
        shape_rows = ca.DM.triplet(list(range(positions.size)), positions.tolist(),
                                   ca.DM.ones(positions.size), positions.size, n)
        residual = self._scaled_residual(x)
        objective = (settings.tip_weight * ca.sumsqr(tip - target[:3]) / problem.length**2
                     + shape_weight * ca.sumsqr(shape_rows @ (p_s - target[3:3 + n]))
                     / shape_rows.size1()
                     + effort_weight * ca.sumsqr(m_s) / n_act)
        if settings.formulation == "penalty":
            objective = objective + settings.residual_weight * ca.sumsqr(residual) / n
        # Expanded to SX once: the scalar graph's derivatives are several times cheaper
        # to evaluate than those of the mapped MX graph; both solvers share it.
        nlp_function = ca.Function("inverse_nlp", [x, target], [objective, residual]).expand()
        xs, ps = ca.SX.sym("x", x.numel()), ca.SX.sym("target", target.numel())
        fs, gs = nlp_function(xs, ps)
        nlp = {"x": xs, "p": ps, "f": fs}
        if settings.formulation == "equality":
            nlp["g"] = gs
        # Every solve starts from a solution (the previous target's, or the straight robot's
        # at the start of a continuation), so one warm-start instance serves all: primal
        # and dual start, hence a small barrier parameter.
        push = 1e-9
        self._ipopt_solver = ca.nlpsol("inverse_statics", "ipopt", nlp, {
            "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": settings.max_iterations, "ipopt.tol": settings.tolerance,
            "ipopt.hessian_approximation": settings.hessian,
            # IPOPT relaxes bounds by 1e-8 by default; actuator limits are hard.
            "ipopt.bound_relax_factor": 0.0,
            "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": settings.warm_mu_init,
            "ipopt.warm_start_bound_push": push, "ipopt.warm_start_mult_bound_push": push,
            "ipopt.warm_start_slack_bound_push": push})
        scale = problem.moment_scale
        self._lbx = np.concatenate([np.full(n, -np.inf), np.array(problem.actuation.lower) / scale])
        self._ubx = np.concatenate([np.full(n, np.inf), np.array(problem.actuation.upper) / scale])
        self._n_g = n if settings.formulation == "equality" else 0

    def _build_ism(self) -> None:
        p_s = ca.MX.sym("p", self._n_free)
        m_s = ca.MX.sym("m", self.problem.actuation.count)
        residual = self._scaled_residual(ca.vertcat(p_s, m_s))
        # Q is linear in the moments: Q = Q(p*, 0) + A m.
        self._ism = ca.Function("ism", [p_s, m_s], [residual, ca.jacobian(residual, m_s)])

    # -- solving ------------------------------------------------------------------------
    def _scaled_shape(self, target: TargetShape) -> np.ndarray:
        return self.problem.model.free_coordinates(target.nodal_coordinates) \
            / self._coordinate_scale

    def _least_squares_moments(self, target: TargetShape) -> np.ndarray:
        q0, a = (np.array(v) for v in self._ism(self._scaled_shape(target),
                                                 np.zeros(self.problem.actuation.count)))
        m_s, *_ = np.linalg.lstsq(a, -q0.ravel(), rcond=None)
        return m_s * self.problem.moment_scale

    def solve(self, target: TargetShape, previous: InverseResult | None = None,
              before: InverseResult | None = None,
              method: Method | None = None) -> InverseResult:
        """Moments for one target shape; ``previous`` (and ``before`` it) warm-start the
        NLP (primal-dual, with a secant predictor) and the forward check. Without a
        previous solution the NLP is continued from the straight robot (its exact
        solution for the straight tip) through intermediate tips on the chord to the
        target, ``continuation_step`` L apart, each warm-started from the last."""
        method = method or self.problem.settings.method
        tip_target = np.asarray(target.nodal_coordinates[-COORDINATES_PER_NODE:][:3])
        if not np.all(np.isfinite(target.nodal_coordinates)):
            raise ValueError(f"{target.name}: target shape has non-finite coordinates")
        start = time.perf_counter()
        primal = multipliers = None
        if method == "ism":
            moments = self._least_squares_moments(target)
            status, success, iterations = "least squares (Eq. 67)", True, 1
        else:
            moments, primal, multipliers, status, success, iterations = self._ipopt(
                target, tip_target, previous, before)
        solve_time = time.perf_counter() - start
        return self._verify(target.name, method, tip_target, moments, status, success,
                            iterations, solve_time, previous, primal, multipliers)

    def _ipopt(self, target, tip_target, previous, before, refine: bool = True,
               fallback: bool = True):
        n, problem, settings = self._n_free, self.problem, self.problem.settings
        shape = self._scaled_shape(target)
        weights = np.array([settings.shape_weight, settings.effort_weight])
        args = {"p": np.concatenate([tip_target, shape, weights]), "lbx": self._lbx,
                "ubx": self._ubx}
        if self._n_g:
            args.update(lbg=0.0, ubg=0.0)
        if not (settings.warm_start and previous is not None and previous.primal is not None):
            return self._continued(target, tip_target)
        x0 = previous.primal.copy()
        if before is not None and before.primal is not None:
            # Secant predictor in the target tip: scale the last change of the solution by
            # how far this target is from the last one, relative to the step before.
            last = np.linalg.norm(previous.target_tip - before.target_tip)
            ratio = np.linalg.norm(tip_target - previous.target_tip) / last if last else 0
            x0 = x0 + min(ratio, 2.0) * (previous.primal - before.primal)
        lam_x0, lam_g0 = previous.multipliers
        args.update(x0=np.clip(x0, self._lbx, self._ubx), lam_x0=lam_x0, lam_g0=lam_g0)
        solution = self._ipopt_solver(**args)
        stats = self._ipopt_solver.stats()
        status, success = str(stats["return_status"]), bool(stats["success"])
        iterations = int(stats["iter_count"])
        if not success and fallback and settings.retry_cold:
            # A warm start that fails (a target far from the last one, or a different local
            # solution) is retried as a cold solve: continuation from the straight robot.
            moments, x, multipliers, cold_status, cold_success, cold_iterations = \
                self._continued(target, tip_target)
            return (moments, x, multipliers,
                    f"{cold_status} (warm start failed: {status}; cold retry)", cold_success,
                    iterations + cold_iterations)
        x = np.array(solution["x"]).ravel()
        if refine and success and self._nlp_tip_error(x, tip_target) > settings.refine_tip_above:
            # The shape and effort terms make the problem well posed (8 moments for a
            # 2-coordinate tip) but pull the tip off the target in proportion to their
            # weights; re-solve from here with them scaled down.
            args.update(p=np.concatenate([tip_target, shape, settings.refine_factor * weights]),
                        x0=x, lam_x0=solution["lam_x"], lam_g0=solution["lam_g"])
            refined = self._ipopt_solver(**args)
            refine_stats = self._ipopt_solver.stats()
            iterations += int(refine_stats["iter_count"])
            if refine_stats["success"]:
                solution, x = refined, np.array(refined["x"]).ravel()
                status += ", refined"
        multipliers = (np.array(solution["lam_x"]).ravel(), np.array(solution["lam_g"]).ravel())
        return x[n:] * problem.moment_scale, x, multipliers, status, success, iterations

    def _continued(self, target: TargetShape, tip_target: np.ndarray):
        """Cold solve by continuation in the tip from the straight robot (see ``solve``)."""
        model, problem = self.problem.model, self.problem
        reference = model.reference_coordinates
        start_tip = reference[-COORDINATES_PER_NODE:][:3]
        base = reference[:3]
        rotation = reference[3:12].reshape(3, 3).T
        steps = max(1, math.ceil(np.linalg.norm(tip_target - start_tip)
                                 / (problem.settings.continuation_step * problem.length)))
        x = np.concatenate([model.free_coordinates(reference) / self._coordinate_scale,
                            np.zeros(problem.actuation.count)])
        state = _Start(start_tip, x, (np.zeros(x.size), np.zeros(self._n_g)))
        arc_positions = np.concatenate([[0.0], np.cumsum(model.properties[:, 0])])
        iterations = 0
        for k in range(1, steps + 1):
            tip = start_tip + k / steps * (tip_target - start_tip)
            shape = target if k == steps else target_shape(
                TipTarget(tuple(tip), name=f"{target.name} (continuation {k})"), base,
                rotation, problem.length, arc_positions)
            moments, x, multipliers, status, success, its = self._ipopt(
                shape, tip, state, None, refine=k == steps, fallback=False)
            iterations += its
            if not success:
                return (moments, x, multipliers,
                        f"{status} (continuation step {k} of {steps})", success, iterations)
            state = _Start(tip, x, multipliers)
        return moments, x, multipliers, status, success, iterations

    def _nlp_tip_error(self, x: np.ndarray, tip_target: np.ndarray) -> float:
        e = self.problem.model.nodal_coordinates(x[:self._n_free] * self._coordinate_scale)
        return float(np.linalg.norm(e[-COORDINATES_PER_NODE:][:3] - tip_target)
                     / self.problem.length)

    def _verify(self, name, method, tip_target, moments, status, success, iterations,
                solve_time, previous, primal, multipliers) -> InverseResult:
        problem = self.problem
        start = time.perf_counter()
        initial = previous.forward if previous is not None and previous.forward.converged \
            else None
        forward = self.forward.solve(problem.loads(moments), initial=initial)
        forward_time = time.perf_counter() - start
        tip = forward.nodal_coordinates[-COORDINATES_PER_NODE:][:3]
        error = float(np.linalg.norm(tip - tip_target) / problem.length)
        lower, upper = np.array(problem.actuation.lower), np.array(problem.actuation.upper)
        margin = 1e-6 * problem.moment_scale
        active = [node for node, m, lo, hi in zip(problem.actuation.nodes, moments, lower, upper)
                  if m <= lo + margin or m >= hi - margin]
        respected = bool(np.all(moments >= lower) and np.all(moments <= upper))
        reached = forward.converged and error <= problem.settings.tip_tolerance
        if not forward.converged:
            status = f"{status}; forward check did not converge: {forward.status}"
        elif not reached:
            status = (f"{status}; target not reached: closest tip {error:.3g} L away"
                      + (f", bounds active at nodes {active}" if active else "")
                      + ("" if respected else ", moments outside the actuator bounds"))
        return InverseResult(name, method, tip_target, moments, reached, status, success,
                             iterations, solve_time, forward_time, error, tip, active,
                             respected, forward, primal, multipliers)

    def trajectory(self, targets: list[TargetShape], method: Method | None = None,
                   progress: Callable[[int, InverseResult], None] | None = None,
                   ) -> list[InverseResult]:
        """Targets in order, each warm-started from the last solution IPOPT finished."""
        results: list[InverseResult] = []
        for k, target in enumerate(targets):
            good = [r for r in results if r.solver_success and r.forward.converged]
            previous = good[-1] if good else None
            before = good[-2] if len(good) > 1 else None
            results.append(self.solve(target, previous, before, method))
            if progress is not None:
                progress(k, results[-1])
        return results
