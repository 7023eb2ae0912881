"""Forward statics: solve Q(p) = 0 (Eq. 38) with exact derivatives and adaptive load stepping.

Each load step solves Q(p, s u) = 0 for a load factor s in (0, 1] by Newton's method
(Eqs. 39-40) from a secant prediction of the two previous converged steps. Two inner
iterations are offered:

``mip`` (default)
    Newton on the two-field system (coordinates, stresses at the integration points) of
    the elastic model's quadratic strain energy, condensed element by element. The
    coordinate update is the displacement Newton step with the geometric stiffness taken
    at the linearized stresses C (s + B dp) instead of the stresses of the new
    configuration; its fixed point is the same Q(p) = 0. After a large rotation step the
    displacement Newton sees huge spurious axial stress, which makes it wander; this
    iteration does not (Magisano, Leonetti and Garcea's mixed-integration-point Newton).
``displacement``
    Plain Newton with the exact tangent, solved with the same banded LU.
``rootfinder``
    CasADi's ``rootfinder`` (``newton`` plugin, exact sparse Jacobian by AD, line search
    off since it stalls here) on the symbolic residual of :class:`BeamModel`.

A step converges only when both the scaled step |dp| (Eq. 41; positions divided by the
robot length) and the residual relative to the load scale are below their tolerances, or
when the step tolerance is met and the residual has reached its round-off floor (a
tolerance below what double precision resolves for this mesh: the status says so). A
step fails after ``max_step_iterations``, on divergence, or when after six iterations its
residual is no smaller than at its start; it is then retried with half the increment. An
easy step doubles the next increment, a very easy one quadruples it.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from ..core.arguments import instance_of, real_array
from ..core.interrupts import solver_call
from ..model.beam import BeamModel
from ..model.planar import NotPlanar, PlanarBeamModel, planar_model
from .banded import (FLOOR_MARGIN, BandedLU, floor_status, positive_definite,
                     round_off_floor)
from .curvature import EquilibriumDerivatives, equilibrium_derivatives
from .load_path import (budget_exhausted, extrapolated, grown_increment, halved_increment,
                        load_rate)
from .settings import ForwardSettings

CORRECTOR_ITERATIONS = 8
"""Most steps of :func:`corrected` before the load-stepping solve takes over."""


@dataclass
class ForwardResult:
    """Outcome of one forward solve; coordinates are the 3D model's: full vectors e
    (12 n_nodes,) [m, -] and its free coordinates p, whatever element the solver ran on;
    ``stresses`` are that element's (n_s, n_elements)."""

    converged: bool
    status: str
    nodal_coordinates: np.ndarray
    newton_iterations: int
    load_steps: int
    failed_steps: int
    load_factor: float
    residual_norm: float
    solve_time_s: float
    loads: np.ndarray = field(repr=False)
    free_coordinates: np.ndarray = field(repr=False)
    stresses: np.ndarray = field(repr=False)
    factorization: BandedLU | None = field(default=None, repr=False)
    """The LU of the exact tangent (true stresses) at the last Newton iterate, within the
    step tolerance of the equilibrium, when the solve kept one (:func:`corrected`); the
    solver's derivatives then reuse it."""
    unstable_at: float | None = None
    """The first load factor of the load path [-] where a converged step's tangent was not
    positive definite (the path passed a bifurcation or a fold, or ends unstable there),
    None where every step's was or the solver did not test (:mod:`.stability`)."""


@dataclass
class _Newton:
    converged: bool
    p: np.ndarray
    sigma: np.ndarray
    iterations: int
    residual: float
    reason: str
    factorization: BandedLU | None = None
    floor: float = 0.0
    """The residual's round-off floor where the residual tolerance was below it, else 0."""
    tangent: np.ndarray | None = None
    """The band of the last tangent (before its factorization), for the stability test."""


class ForwardSolver:
    """Forward statics of one BeamModel; build once, call ``solve`` for many loads.

    ``kernel`` is the model Newton runs on: the BeamModel itself, or its planar twin
    (:mod:`.planar`) as ``settings.element`` chooses; results are always the BeamModel's.
    """

    def __init__(self, model: BeamModel, settings: ForwardSettings = ForwardSettings()):
        self.model = instance_of(model, BeamModel, "model")
        self.settings = instance_of(settings, ForwardSettings, "settings")
        self.kernel: BeamModel = (model := _kernel(model, settings.element))
        model.prepare()
        is_position = model.free_position_mask
        nodes = model.node_positions(model.reference_coordinates)
        self.length_scale = float(np.sum(np.linalg.norm(np.diff(nodes, axis=0), axis=1)))
        # Positions in units of the robot length, gradients as they are (dimensionless);
        # residual rows of gradients carry N m, so divide them by the length.
        self.step_weight = np.where(is_position, 1.0 / self.length_scale, 1.0)
        self.residual_weight = np.where(is_position, 1.0, 1.0 / self.length_scale)
        self._stiffness_force = float(np.max(model.bending_stiffness)) / self.length_scale**2
        if settings.method == "rootfinder":
            self._rootfinder = _rootfinder(model, settings, self.length_scale)

    @property
    def planar(self) -> bool:
        """Whether Newton runs on the planar element."""
        return isinstance(self.kernel, PlanarBeamModel)

    def force_scale(self, u: np.ndarray) -> float:
        """Reference force [N]: max(|Q_ext(e0, u)| scaled, max EI / L^2)."""
        # Every load is linear in u: Q_ext(e0, u) = load_matrix(e0) u.
        q_ext = self._reference_load_matrix @ u
        return max(float(np.max(np.abs(q_ext), initial=0.0)), self._stiffness_force)

    @cached_property
    def _reference_load_matrix(self) -> np.ndarray:
        """dQ_ext/du at the reference, rows scaled by the residual weights."""
        return self.kernel.load_matrix(self.kernel.reference_coordinates) \
            * self.residual_weight[:, None]

    def scaled_residual(self, p: np.ndarray, u: np.ndarray) -> float:
        """|Q(p, u) w|_inf [N]: the kernel's residual with the gradients' rows (N m)
        divided by the length (``residual_weight``); inf where it is not finite."""
        r = self.kernel.residual(p, u) * self.residual_weight
        return float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf

    def _newton(self, p: np.ndarray, sigma: np.ndarray, u: np.ndarray,
                residual_limit: float, step_limit: float) -> _Newton:
        model, settings = self.kernel, self.settings
        if settings.method == "rootfinder":
            return _rootfinder_step(self._rootfinder, self.scaled_residual, p, sigma, u,
                                    residual_limit)
        first_size = math.inf
        step_met = False   # the last step met the step tolerance, the residual did not
        for iteration in range(1, settings.max_step_iterations + 1):
            if settings.method == "displacement":
                sigma = model.stresses(model.nodal_coordinates(p))
            r, band = model.residual_and_tangent(p, u, sigma)
            size = float(np.max(np.abs(r * self.residual_weight)))
            if iteration == 1:
                first_size = size
            if step_met:
                floor = round_off_floor(band, model.half_bandwidth, p, self.residual_weight)
                if size <= FLOOR_MARGIN * floor:
                    return _Newton(True, p, sigma, iteration - 1, size, "", factorization,
                                   floor, tangent)
            if iteration > 6 and not size < first_size:
                # After six iterations the residual is still no smaller than where the step
                # began: this start is outside Newton's basin, retry with a smaller step.
                return _Newton(False, p, sigma, iteration - 1, size,
                               f"no progress in {iteration - 1} Newton iterations "
                               f"(scaled residual {size:.3g})")
            try:
                tangent = band.copy()   # factorized in place; kept for the stability test
                factorization = BandedLU.factorize(band, model.half_bandwidth)
                dp = factorization.solve(-r)
            except (np.linalg.LinAlgError, ValueError) as err:
                return _Newton(False, p, sigma, iteration, math.inf, f"singular tangent: {err}")
            step = float(np.linalg.norm(dp * self.step_weight))
            if not math.isfinite(step):   # NaN or inf anywhere in dp
                return _Newton(False, p, sigma, iteration, math.inf, "non-finite Newton step")
            if settings.method == "mip":
                p, sigma = self.predict(p, dp)
            else:
                p = p + dp
            if step > 1e3:
                return _Newton(False, p, sigma, iteration, math.inf, f"diverged (|dp| = {step:.3g})")
            step_met = step <= step_limit
            if step_met:
                residual = self.scaled_residual(p, u)
                if residual <= residual_limit:
                    return _Newton(True, p, sigma, iteration, residual, "", factorization,
                                   tangent=tangent)
        residual = self.scaled_residual(p, u)
        return _Newton(False, p, sigma, settings.max_step_iterations, residual,
                       f"no convergence in {settings.max_step_iterations} Newton iterations "
                       f"(scaled residual {residual:.3g})")

    def solve(self, loads: np.ndarray, initial: ForwardResult | None = None,
              guess: np.ndarray | None = None,
              admissible: Callable[[np.ndarray], bool] | None = None) -> ForwardResult:
        """Equilibrium under the load vector u (3 n_loads,) [N, N m, m/s^2]. ``initial``:
        a converged result to start from (warm start; its loads start the load path).
        ``guess``: predicted free coordinates (n_free,) [m, -] under the full loads (e.g.
        p + dp/du du of :meth:`load_sensitivity`): the first load step is then the whole
        increment, a failed step retried shorter from p0 + s (guess - p0). ``admissible``:
        called with the model's free coordinates (n_free,) of every converged load step;
        False ends the solve unconverged at the step before (the contact solver's test
        that the robot is still far from its obstacles). Each converged step's tangent
        is tested for stability (``unstable_at``)."""
        model, settings = self.kernel, self.settings
        u_full = _checked_loads(loads, initial, self.model)
        if self.planar:
            model.check_loads(u_full)
        start = time.perf_counter()
        if initial is not None:
            p0 = self.kernel_coordinates(initial.free_coordinates)
            sigma0 = initial.stresses
            if sigma0.shape != (model.evaluation.n_stresses, model.n_elements):
                sigma0 = model.stresses(model.nodal_coordinates(p0))   # another element's
            u_start = initial.loads
        else:
            p0 = model.free_coordinates(model.reference_coordinates)
            sigma0 = model.stresses(model.reference_coordinates)
            u_start = np.zeros_like(u_full)
        force_scale = self.force_scale(u_full)
        limit = settings.residual_tolerance * force_scale
        history = [(0.0, p0, sigma0)]
        s, ds = 0.0, settings.initial_load_step
        if guess is not None:
            guess = self.kernel_coordinates(
                real_array(guess, "guess (free coordinates)", (self.model.n_free,)))
            ds = 1.0
            tangent = (guess - p0,
                       model.stresses(model.nodal_coordinates(guess)) - sigma0)
        iterations = steps = failed = 0
        status, residual, unstable_at = "", math.nan, None
        floor = 0.0   # the final step's round-off floor when it ended there
        factorization = rate = None
        if np.array_equal(u_full, u_start):
            residual = self.scaled_residual(p0, u_full)
            if residual <= limit:
                s = 1.0  # already in equilibrium under these loads: nothing to step
        while s < 1.0:
            status = budget_exhausted(settings, s, iterations, start)
            if status:
                break
            s_try = min(1.0, s + ds)
            if guess is not None and len(history) == 1:
                p_guess, sigma_guess = p0 + s_try * tangent[0], sigma0 + s_try * tangent[1]
            elif settings.predictor == "tangent":
                s_last, p_last, sigma_last = history[-1]
                if rate is None or rate[0] != s_last:
                    rate = (s_last, load_rate(model, p_last, sigma_last, u_start + s_last * (
                        u_full - u_start), u_full - u_start, factorization))
                p_guess, sigma_guess = self.predict(p_last, (s_try - s_last) * rate[1])
            else:
                p_guess, sigma_guess = extrapolated(history, s_try)
            u = u_start + s_try * (u_full - u_start)
            # Intermediate steps only start the next one: solve them to path_tolerance.
            if s_try >= 1.0:
                outcome = self._newton(p_guess, sigma_guess, u, limit, settings.step_tolerance)
            else:
                outcome = self._newton(p_guess, sigma_guess, u,
                                       settings.path_tolerance * force_scale,
                                       settings.path_tolerance)
            iterations += outcome.iterations
            if outcome.converged and admissible is not None and not admissible(
                    self.model.free_coordinates(self._spatial_coordinates(
                        model.nodal_coordinates(outcome.p)))):
                status = f"the load step to load factor {s_try:.4g} is not admissible"
                break
            if outcome.converged:
                unstable_at = _first_unstable(unstable_at, outcome, s_try, self)
                s, steps, residual = s_try, steps + 1, outcome.residual
                factorization, floor = outcome.factorization, outcome.floor
                kept = history[len(history) - settings.predictor_order:] \
                    if settings.predictor_order else []
                history = kept + [(s, outcome.p, outcome.sigma)]
                ds = grown_increment(ds, outcome.iterations, settings)
                continue
            failed += 1
            ds, status, stop = halved_increment(s, s_try, outcome.reason, settings)
            if stop:
                break
        converged = s >= 1.0
        _, p, sigma = history[-1]
        if not converged:
            residual = self.scaled_residual(p, u_full)
        elif floor:
            status = floor_status(residual / force_scale, floor / force_scale,
                                   settings.residual_tolerance)
        e = self._spatial_coordinates(model.nodal_coordinates(p))
        return ForwardResult(
            converged=converged, status=status if converged and floor else
            "converged" if converged else status,
            nodal_coordinates=e, newton_iterations=iterations,
            load_steps=steps, failed_steps=failed, load_factor=s,
            residual_norm=residual / force_scale,
            solve_time_s=time.perf_counter() - start,
            loads=u_start + s * (u_full - u_start),
            free_coordinates=self.model.free_coordinates(e), stresses=sigma,
            unstable_at=unstable_at)

    def kernel_coordinates(self, p: np.ndarray) -> np.ndarray:
        """The kernel's free coordinates of the model's free coordinates p."""
        if not self.planar:
            return p
        return self.kernel.free_coordinates(
            self.kernel.from_spatial(self.model.nodal_coordinates(p)))

    def _spatial_coordinates(self, e: np.ndarray) -> np.ndarray:
        """The model's full coordinates of the kernel's full coordinates e."""
        return self.kernel.spatial(e) if self.planar else e

    def predict(self, p: np.ndarray, dp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p + dp, the stresses linearized along dp): the MIP update, and a Newton start."""
        model = self.kernel
        return p + dp, model.stresses(model.nodal_coordinates(p), model.free_map.step(dp))

    def corrected(self, loads: np.ndarray, guess: np.ndarray,
                  initial: ForwardResult | None = None) -> ForwardResult | None:
        """:func:`corrected` (``initial``, what the guess was predicted from: unused)."""
        return corrected(self, loads, guess)

    def load_sensitivity(self, result: ForwardResult, directions: np.ndarray) -> np.ndarray:
        """dp/du @ directions (n_free, k) [m/N, ...] at the equilibrium ``result``: K dp =
        dQ_ext/du du with the exact tangent K there, one banded LU for all k directions
        (n_load_parameters, k) (:func:`.curvature.equilibrium_derivatives` says why not
        the last Newton iteration's); on the planar element mapped to 3D coordinates."""
        return self.derivatives(result, directions).sensitivity

    def derivatives(self, result: ForwardResult, directions: np.ndarray,
                    reuse_factorization: bool = False,
                    hold: np.ndarray | None = None) -> EquilibriumDerivatives:
        """dp/du @ directions as in :meth:`load_sensitivity` with the second derivatives
        along them (:class:`.curvature.EquilibriumDerivatives`); ``reuse_factorization``:
        from the result's LU, if any (to about the step tolerance); ``hold``: none here."""
        if not isinstance(result, ForwardResult) or not result.converged:
            raise ValueError("result: load_sensitivity needs a converged ForwardResult")
        if hold is not None:
            raise ValueError("hold: the solver without obstacles has no contact to hold")
        directions = real_array(directions, "directions")
        if directions.shape[:1] != (n := self.model.n_load_parameters,):
            raise ValueError(f"directions: need {n} rows (one per load parameter), got shape "
                             f"{directions.shape}")
        return equilibrium_derivatives(
            self.kernel, self.kernel_coordinates(result.free_coordinates), result.loads,
            directions, result.factorization if reuse_factorization else None, self.planar)


def corrected(solver: ForwardSolver, loads: np.ndarray, guess: np.ndarray,
              max_iterations: int = CORRECTOR_ITERATIONS) -> ForwardResult | None:
    """Equilibrium under ``loads`` by Newton from free coordinates ``guess``
    (n_free,) that a first-order prediction put close, with the exact tangent (true
    stresses) and no load stepping; the result keeps the LU of its last tangent
    (``factorization``), within the step tolerance of the equilibrium, for its
    derivatives. The same tolerances as :meth:`ForwardSolver.solve`; None unless they are met
    within ``max_iterations`` steps with a falling residual (the caller then solves
    by :meth:`solve`)."""
    start = time.perf_counter()
    model, settings = solver.kernel, solver.settings
    u = np.asarray(loads, dtype=float)
    p = solver.kernel_coordinates(guess)
    limit = settings.residual_tolerance * solver.force_scale(u)
    previous = math.inf
    for iteration in range(1, max_iterations + 1):
        r, band = model.residual_and_tangent(p, u, model.stresses(
            model.nodal_coordinates(p)))
        size = float(np.max(np.abs(r * solver.residual_weight)))
        if not size < previous:
            return None
        previous = size
        try:
            factorization = BandedLU.factorize(band, model.half_bandwidth)
        except np.linalg.LinAlgError:
            return None
        dp = factorization.solve(-r)
        p = p + dp
        if np.linalg.norm(dp * solver.step_weight) <= settings.step_tolerance:
            residual = solver.scaled_residual(p, u)
            if residual <= limit:
                e = solver._spatial_coordinates(model.nodal_coordinates(p))
                return ForwardResult(
                    converged=True, status="converged", nodal_coordinates=e,
                    newton_iterations=iteration, load_steps=1, failed_steps=0,
                    load_factor=1.0, residual_norm=residual / solver.force_scale(u),
                    solve_time_s=time.perf_counter() - start, loads=u,
                    free_coordinates=solver.model.free_coordinates(e),
                    stresses=model.stresses(model.nodal_coordinates(p)),
                    factorization=factorization)
    return None


def _kernel(model: BeamModel, element: str) -> BeamModel:
    """The model Newton runs on: the planar twin where ``element`` allows it and the
    model has one, else the model itself."""
    if element == "spatial":
        return model
    try:
        return planar_model(model)
    except NotPlanar as err:
        if element == "planar":
            raise ValueError(f"solver.element = \"planar\": {err}") from None
        return model


def _first_unstable(unstable_at: float | None, outcome: _Newton, s: float,
                    solver: ForwardSolver) -> float | None:
    """The path's first unstable load factor after the step to s converged."""
    if unstable_at is not None or outcome.tangent is None:
        return unstable_at
    stable = positive_definite(outcome.tangent, solver.kernel.half_bandwidth,
                               solver.residual_weight)
    return None if stable else s


def _rootfinder(model: BeamModel, settings: ForwardSettings, length_scale: float) -> ca.Function:
    """CasADi's Newton on the residual to the step tolerance (method = "rootfinder")."""
    return ca.rootfinder("forward", "newton", model.residual_function,
                         {"line_search": False, "abstol": 1e-300, "error_on_fail": False,
                          "abstolStep": settings.step_tolerance * min(1.0, length_scale),
                          "max_iter": settings.max_step_iterations})


def _rootfinder_step(rootfinder: ca.Function, scaled_residual, p: np.ndarray,
                     sigma: np.ndarray, u: np.ndarray, residual_limit: float) -> _Newton:
    """One load step by CasADi's rootfinder (settings.method = "rootfinder")."""
    with solver_call():
        p_new = np.array(rootfinder(p, u)).ravel()
    stats = rootfinder.stats()
    residual = scaled_residual(p_new, u)
    ok = bool(stats["success"]) and residual <= residual_limit
    return _Newton(ok, p_new, sigma, int(stats["iter_count"]), residual,
                   "" if ok else f"rootfinder: {stats['return_status']}, scaled residual "
                                 f"{residual:.3g}")


def _checked_loads(loads, initial, model: BeamModel) -> np.ndarray:
    """The load vector (3 numbers per vector load, 1 per cable) of a solve, and its
    ``initial`` checked to be a result of this model; TypeError or ValueError naming the
    argument."""
    u = real_array(loads, "loads", (model.n_load_parameters,))
    if initial is not None and not isinstance(initial, ForwardResult):
        raise TypeError(f"initial: expected a ForwardResult of this solver, got "
                        f"{type(initial).__name__}")
    if initial is not None and (initial.free_coordinates.shape != (model.n_free,)
                                or initial.loads.shape != u.shape):
        raise ValueError(f"initial: a result of this model is needed ({model.n_free} free "
                         f"coordinates), got one with {initial.free_coordinates.size}")
    return u
