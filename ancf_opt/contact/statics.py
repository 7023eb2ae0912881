"""Forward statics with frictionless contact (issue 25): the equilibrium of Eq. 38 with
the robot's surface kept out of rigid obstacles,

    Q(p, u) - J(p)^T lambda = 0,    g(p) >= 0,    lambda >= 0,    lambda_k g_k = 0,

g the gaps of the contact candidates (:mod:`.candidates`) to every obstacle, J = dg/dp,
lambda the normal contact forces [N]: the minimum of the potential subject to the
contact constraints. Solved by Newton's method on these conditions (sequential
quadratic programming): each step is the quadratic program of the linearization,

    K~ dp - J^T lambda = -Q,   w = g + J dp >= 0,   lambda >= 0,   lambda . w = 0,

K~ = K - sum lambda_k H_k the tangent with the contact forces' share (H_k = d2 g_k/dp2,
the obstacle's curvature mapped to the coordinates), solved in the forces alone: with
the banded LU of K~, dp = K~^-1 (-Q) + X lambda, X = K~^-1 J^T, it is the linear
complementarity problem of S = J X (:mod:`.complementarity`), over the candidates near
an obstacle. Near the solution the contacts stop changing and the iteration is Newton's
on the equalities of the touching ones: quadratic, forces exactly 0 where a gap is open,
gaps 0 to Newton's accuracy where a force acts. The stresses follow the mixed (MIP)
update of :mod:`..forward`. The load is applied in
steps (halved on failure, grown when easy), each started from the secant prediction of
the last two, so contacts open and close along the path; after every converged step the
centre line is projected onto the obstacles and a candidate is added wherever the
surface penetrates between candidates, and the step solved again. Before every Newton
iteration the touching candidates at a strict minimum of the gap along the backbone
move with the point of contact, with the continuous contact's tangent (:mod:`.rolling`).

The solve runs on the 3D element (an obstacle can push out of any plane).
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..core.arguments import instance_of, real_array
from ..statics.banded import FLOOR_MARGIN, ROUND_OFF
from ..statics.forward import ForwardResult, ForwardSolver
from ..statics.load_path import budget_exhausted, capped_increment, grown_increment, \
    halved_increment
from ..model.beam import BeamModel
from ..statics.settings import ForwardSettings
from .candidates import ContactPoints, ElementMinima, default_candidates
from .clearance import CandidateBounds, Clearance, clearance
from .derivatives import ContactDerivatives, held_derivatives, \
    held_smallest_eigenvalue
from .gaps import linearized_gaps
from .obstacles import Obstacle
from .state import ContactResult, ContactState, contact_of
from .step import NEAR, ContactNewton, Step

MAX_INSERTIONS = 16
"""Rounds of candidate insertion in one load step before it counts as failed."""


def _padded(history: list, size: int) -> list:
    """The load path's (s, p, forces) with every force vector padded by zeros to ``size``
    (candidates were added after them)."""
    return [(s, p, np.concatenate([f, np.zeros(size - f.size)])) for s, p, f in history]


def forward_solver(model: BeamModel, settings: ForwardSettings,
                   obstacles: tuple[Obstacle, ...] = (),
                   discs: tuple[tuple[float, float], ...] = ()) -> "ForwardSolver | ContactSolver":
    """The forward solver of a model: with contact where there are obstacles."""
    if obstacles:
        return ContactSolver(model, settings, obstacles, discs)
    return ForwardSolver(model, settings)


def _predicted(history, s_next: float, guess, p0):
    """(p, lambda) to start the step to load factor s_next: the secant through the last
    two converged steps (forces kept >= 0), or along the guess."""
    if guess is not None and len(history) == 1:
        return p0 + s_next * (guess - p0), history[0][2]
    if len(history) == 1:
        return history[0][1], history[0][2]
    (s0, p_a, f_a), (s1, p_b, f_b) = history[-2], history[-1]
    w = (s_next - s1) / (s1 - s0)
    return p_b + w * (p_b - p_a), np.maximum(f_b + w * (f_b - f_a), 0.0)


def _record(solver: "ContactSolver", converged: bool, status: str, points: ContactPoints,
            p: np.ndarray, forces: np.ndarray, u: np.ndarray, force_scale: float,
            residual: float, start: float, counts: tuple[int, int, int],
            load_factor: float, minima: ElementMinima | None,
            unstable_at: float | None = None) -> ContactResult:
    """The result record of a solve; ``counts``: Newton iterations, load steps, failed
    steps; ``minima``: the elements' projections at p (when converged); ``unstable_at``
    the path's first unstable load factor (:attr:`..forward.ForwardResult.unstable_at`)."""
    model, obstacles = solver.model, solver.obstacles
    e = model.nodal_coordinates(p)
    contact = None
    if converged:
        constraints = linearized_gaps(obstacles, points, p)
        shape = (points.size, len(obstacles))
        gaps = constraints.gaps.reshape(shape)
        contact = ContactState(
            points, obstacles, gaps, forces.reshape(shape),
            constraints.normals.reshape(shape + (3,)), constraints.positions,
            float(np.max(np.abs(forces * constraints.gaps), initial=0.0))
            / (force_scale * solver.length_scale),
            float(min(np.min(minima.gap), np.min(gaps))))
    return ContactResult(
        converged=converged, status=status, nodal_coordinates=e,
        newton_iterations=counts[0], load_steps=counts[1], failed_steps=counts[2],
        load_factor=load_factor, residual_norm=residual / force_scale,
        solve_time_s=time.perf_counter() - start, loads=u, free_coordinates=p,
        stresses=model.stresses(e), contact=contact, unstable_at=unstable_at)


class ContactSolver:
    """Forward statics of one BeamModel among ``obstacles``; build once, ``solve`` for
    many loads. ``discs``: (arc position [m], radius [m]) of every spacer disc, each a
    contact candidate of its radius."""

    planar = False

    def __init__(self, model: BeamModel, settings: ForwardSettings,
                 obstacles: tuple[Obstacle, ...],
                 discs: tuple[tuple[float, float], ...] = ()):
        _check_arguments(model, settings, obstacles, discs)
        self.forward = ForwardSolver(model, dataclasses.replace(settings, element="spatial"))
        self.model = self.kernel = model
        self.settings = settings
        self.obstacles = tuple(obstacles)
        self.candidates = default_candidates(model, settings.contact_points, discs)
        self.length_scale = self.forward.length_scale
        self.gap_tolerance = settings.gap_tolerance * self.length_scale
        self._bounds = CandidateBounds.build(model, self.candidates)
        # Which constraints count as active: lambda - c g > 0 with c = force / length,
        # the round-off of a touching gap (1e-3 of its tolerance) not enough to enter.
        self._step = ContactNewton(model, self.forward, settings, self.obstacles,
                                   self.gap_tolerance, self.length_scale,
                                   1e-3 * self.gap_tolerance)
        _check_clear(self)

    def force_scale(self, u: np.ndarray) -> float:
        return self.forward.force_scale(u)

    def kernel_coordinates(self, p: np.ndarray) -> np.ndarray:
        return p

    # -- the solve ------------------------------------------------------------------------
    def solve(self, loads: np.ndarray, initial: ForwardResult | None = None,
              guess: np.ndarray | None = None) -> ContactResult:
        """Equilibrium with contact under the load vector u (3 n_loads,) [N, N m, m/s^2];
        ``initial`` a converged result of this solver to continue from (its loads start the
        load path, its candidates and contact forces the iteration), ``guess`` predicted
        free coordinates (n_free,) under the full loads (the first step is then the whole
        increment).

        Where nothing touches, the load path is the plain solver's (its predictor, its
        MIP stresses carried from step to step) for as long as the robot stays farther
        than NEAR L from every obstacle at every converged step (:meth:`_far`; no
        constraint would enter the contact iteration there); from the last such step on,
        the contact iteration."""
        model = self.model
        u_full = real_array(loads, "loads", (model.n_load_parameters,))
        start = time.perf_counter()
        contact = contact_of(initial)
        if initial is not None and contact is None:
            raise TypeError("initial: expected a converged ContactResult of this solver")
        if guess is not None:
            guess = real_array(guess, "guess (free coordinates)", (model.n_free,))
        p0 = model.free_coordinates(model.reference_coordinates) if initial is None \
            else initial.free_coordinates
        u0 = np.zeros_like(u_full) if initial is None else initial.loads
        zeros = np.zeros(self.candidates.size * len(self.obstacles))
        if contact is not None and contact.active.any():
            return self._path(u_full, contact.points, p0, contact.forces.ravel(), u0, guess,
                              start)
        if not self._far(p0):
            return self._path(u_full, self.candidates, p0, zeros, u0, guess, start)
        left: list[bool] = []

        def far(p: np.ndarray) -> bool:
            left.append(not self._far(p))
            return not left[-1]

        plain = self.forward.solve(u_full, initial, guess, admissible=far)
        counts = (plain.newton_iterations, plain.load_steps, plain.failed_steps)
        force_scale = self.force_scale(u_full)
        if plain.converged:
            final = self._clearance(plain.free_coordinates, smallest=True)
            return _record(self, True, plain.status, self.candidates, plain.free_coordinates,
                           zeros, u_full, force_scale, plain.residual_norm * force_scale, start,
                           counts, 1.0, final.minima, plain.unstable_at)
        if not left or not left[-1]:
            return _record(self, False, plain.status, self.candidates, plain.free_coordinates,
                           zeros, plain.loads, force_scale, plain.residual_norm * force_scale,
                           start, counts, plain.load_factor, None, plain.unstable_at)
        # The robot came within reach of an obstacle: the contact path from the last step
        # that was still far from every one.
        return self._path(u_full, self.candidates, plain.free_coordinates, zeros, plain.loads,
                          guess if plain.load_factor == 0.0 else None, start, counts,
                          (plain.load_factor, plain.unstable_at))

    def _path(self, u_full: np.ndarray, points: ContactPoints, p0: np.ndarray,
              forces0: np.ndarray, u_start: np.ndarray, guess: np.ndarray | None,
              start: float, counts: tuple[int, int, int] = (0, 0, 0),
              before: tuple[float, float | None] = (0.0, None)) -> ContactResult:
        """The load path from (p0, forces0) under u_start to u_full by the contact
        iteration, counting on from ``counts`` (Newton iterations, load steps, failed
        steps) and the clock from ``start``; ``before``: the whole path's load factor at
        u_start and the first unstable one before it (the plain solver's part). A
        converged step whose tangent is not positive definite is decided on its held
        contacts' null space (:func:`.derivatives.held_smallest_eigenvalue`)."""
        offset, unstable_at = before
        model, settings = self.model, self.settings
        n_o = len(self.obstacles)
        force_scale = self.force_scale(u_full)
        history = [(0.0, p0, forces0)]
        s, ds = 0.0, 1.0 if guess is not None else settings.initial_load_step
        iterations, steps, failed = counts
        status, residual, floor, failure, minima = "", math.nan, 0.0, None, None
        while s < 1.0:
            status = budget_exhausted(settings, s, iterations, start)
            if status:
                break
            s_try = min(1.0, s + ds)
            p_guess, forces_guess = _predicted(history, s_try, guess, p0)
            u = u_start + s_try * (u_full - u_start)
            final = s_try >= 1.0
            tolerance = settings.step_tolerance if final else settings.path_tolerance
            limit = (settings.residual_tolerance if final else settings.path_tolerance) \
                * force_scale
            test = unstable_at is None   # each step's stability, up to the first unstable
            outcome = self._step(points, p_guess, forces_guess, u, limit, tolerance, test)
            points, history = outcome.points, _padded(history, outcome.forces.size)
            iterations += outcome.iterations
            rounds = 0
            while outcome.converged:
                found = self._clearance(outcome.p, smallest=final)
                minima = found.minima
                if not found.insertions:
                    break
                rounds += 1
                if rounds > MAX_INSERTIONS:
                    outcome = Step(False, points, outcome.p, outcome.forces, 0, math.inf,
                                   f"still penetrating after {MAX_INSERTIONS} rounds of "
                                   f"added contact candidates")
                    break
                points = points.with_places(model, found.insertions)
                forces = np.concatenate([outcome.forces,
                                         np.zeros(points.size * n_o - outcome.forces.size)])
                outcome = self._step(points, outcome.p, forces, u, limit, tolerance, test)
                points, history = outcome.points, _padded(history, outcome.forces.size)
                iterations += outcome.iterations
            if outcome.converged:
                s, steps, residual = s_try, steps + 1, outcome.residual
                if unstable_at is None and not outcome.definite and _unstable(
                        self, points, outcome, u):
                    unstable_at = offset + s * (1.0 - offset)
                floor = outcome.floor
                history = history[-1:] + [(s, outcome.p, outcome.forces)]
                ds = capped_increment(grown_increment(ds, outcome.iterations, settings), s,
                                      failure)
                continue
            failed += 1
            ds, status, stop = halved_increment(s, s_try, outcome.reason, settings)
            failure = (s_try, ds)
            if stop:
                break
        converged = s >= 1.0
        _, p, forces = history[-1]
        if not converged:
            residual = self.forward.scaled_residual(p, u_full)
        elif floor:
            status = (f"converged at the contact floor: the last steps stalled at |dp| = "
                      f"{floor:.2g} L, within {FLOOR_MARGIN:g}x solver.step_tolerance = "
                      f"{settings.step_tolerance:g} (nearly dependent touching candidates; "
                      f"residual and gaps within their tolerances)")
        else:
            status = "converged"
        return _record(self, converged, status, points, p, forces,
                       u_start + s * (u_full - u_start), force_scale, residual, start,
                       (iterations, steps, failed), s, minima, unstable_at)

    def corrected(self, loads: np.ndarray, guess: np.ndarray,
                  initial: ForwardResult | None = None) -> ContactResult | None:
        """Equilibrium under ``loads`` by Newton without load steps, from the predicted
        free coordinates ``guess`` (n_free,) and the candidates and forces of ``initial``
        (a converged result of this solver): the plain corrector where nothing touched
        and nothing touches, else the contact iteration; None where that does not
        converge or a candidate must be added (the caller then solves by :meth:`solve`)."""
        contact = contact_of(initial) if initial is not None else None
        if contact is None:
            return None
        model, settings = self.model, self.settings
        start = time.perf_counter()
        u = real_array(loads, "loads", (model.n_load_parameters,))
        force_scale = self.force_scale(u)
        if not contact.active.any() and self._far(initial.free_coordinates):
            plain = self.forward.corrected(u, guess)
            if plain is None:
                return None
            if self._far(plain.free_coordinates):
                found = self._clearance(plain.free_coordinates, smallest=True)
                return dataclasses.replace(_record(
                    self, True, "converged", self.candidates, plain.free_coordinates,
                    np.zeros(self.candidates.size * len(self.obstacles)), u, force_scale,
                    plain.residual_norm * force_scale, start, (plain.newton_iterations, 1, 0),
                    1.0, found.minima), factorization=plain.factorization)
        outcome = self._step(contact.points, guess, contact.forces.ravel(), u,
                             settings.residual_tolerance * force_scale,
                             settings.step_tolerance)
        if not outcome.converged or outcome.floor:
            return None
        found = self._clearance(outcome.p, smallest=True)
        if found.insertions:
            return None
        return _record(self, True, "converged", outcome.points, outcome.p, outcome.forces, u,
                       force_scale, outcome.residual, start, (outcome.iterations, 1, 0), 1.0,
                       found.minima)

    def _far(self, p: np.ndarray) -> bool:
        """Whether every point of the robot is farther than NEAR L from every obstacle at
        free coordinates p: where no constraint would enter a contact Newton step
        (:mod:`.step`), the plain solver's iteration is the contact iteration."""
        gaps = self._bounds.gaps(self.model, self.model.nodal_coordinates(p), self.obstacles)
        return bool(np.min(self._bounds.lower(self.model, gaps)) >= NEAR * self.length_scale
                    and np.min(gaps) >= NEAR * self.length_scale)

    def _clearance(self, p: np.ndarray, smallest: bool) -> Clearance:
        """The robot against the obstacles at free coordinates p (:func:`.clearance.clearance`):
        the projected elements' gaps, and the candidates to add where it penetrates
        between candidates."""
        return clearance(self.model, self._bounds, self.obstacles, p, self.gap_tolerance,
                         smallest)

    # -- derivatives ----------------------------------------------------------------------
    def load_sensitivity(self, result: ForwardResult, directions: np.ndarray) -> np.ndarray:
        """dp/du @ directions (n_free, k) at the equilibrium ``result`` with its contacts
        held (the active gaps stay 0): :class:`.derivatives.ContactDerivatives`. Exact where
        every active contact carries a force > 0 (strict complementarity)."""
        return self.derivatives(result, directions).sensitivity

    def derivatives(self, result: ForwardResult, directions: np.ndarray,
                    reuse_factorization: bool = False,
                    hold: np.ndarray | None = None) -> ContactDerivatives:
        """The derivatives at ``result`` with contacts held
        (:func:`.derivatives.held_derivatives`; ``hold`` as there, default the touching
        ones); ``reuse_factorization``: from the LU the plain corrector kept where
        nothing touched (:meth:`corrected`), as the plain solver's option."""
        if not isinstance(result, ContactResult) or result.contact is None:
            raise ValueError("result: load_sensitivity needs a converged ContactResult")
        return held_derivatives(self.model, self.obstacles, result.contact,
                                result.free_coordinates, result.loads,
                                real_array(directions, "directions"), hold,
                                self.force_scale(result.loads), self.length_scale,
                                NEAR * self.length_scale,
                                result.factorization if reuse_factorization else None)


def _unstable(solver: ContactSolver, points: ContactPoints, outcome: Step,
              u: np.ndarray) -> bool:
    """Whether a step's equilibrium is unstable on its held contacts' null space."""
    smallest, size, _ = held_smallest_eigenvalue(
        solver.model, solver.obstacles, points, outcome.p, u, outcome.forces,
        solver.forward.residual_weight, 1.0)
    return smallest < -ROUND_OFF * size


def _check_arguments(model, settings, obstacles, discs) -> None:
    """TypeError or ValueError naming the argument of a :class:`ContactSolver`."""
    instance_of(settings, ForwardSettings, "settings")
    if isinstance(obstacles, (str, bytes, dict)) or not all(
            isinstance(o, Obstacle) for o in instance_of(obstacles, (tuple, list),
                                                         "obstacles")):
        raise TypeError("obstacles: expected a sequence of obstacles (Sphere, Capsule, "
                        "Box, HalfSpace)")
    length = instance_of(model, BeamModel, "model").length
    for k, (arc, radius) in enumerate(discs):
        if not (0 < arc <= length * (1 + 1e-12) and 0 < radius < math.inf):
            raise ValueError(f"discs[{k}]: (arc position in (0, L = {length:g}] m, "
                             f"radius > 0 m), got ({arc!r}, {radius!r})")


def _check_clear(solver: ContactSolver) -> None:
    """ValueError naming the first obstacle that cuts into the reference robot (its
    backbone or a disc) by more than the gap tolerance: no equilibrium starts there
    (the scene refuses it; from Python it was solved as unconverged)."""
    p = solver.model.free_coordinates(solver.model.reference_coordinates)
    start = solver._clearance(p, smallest=True)
    gaps = np.vstack([start.minima.gap, solver._bounds.gaps(
        solver.model, solver.model.reference_coordinates, solver.obstacles)])
    worst = np.min(gaps, axis=0)
    for obstacle, gap in zip(solver.obstacles, worst):
        if gap < -solver.gap_tolerance:
            raise ValueError(f"obstacles: {obstacle.name!r} cuts {-gap:.3g} m into the "
                             f"straight reference robot; move it clear of the robot")
