"""One load step of forward statics with contact (:mod:`.statics`): Newton's method on
the equilibrium with the contact conditions, each iteration the quadratic program of
its linearization solved in the contact forces (:mod:`.complementarity`), the rolling
candidates moved onto their obstacles before it (:mod:`.rolling`)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..statics.banded import FLOOR_MARGIN, BandedLU, positive_definite_on
from ..statics.forward import ForwardSolver
from ..model.beam import BeamModel
from ..statics.settings import ForwardSettings
from .candidates import ContactPoints
from .complementarity import nonnegative_quadratic
from .gaps import linearized_gaps
from .obstacles import Obstacle
from .rolling import add_contact_tangent, follow

NEAR = 0.25
"""Constraints with a gap below NEAR L (or carrying a force) enter a Newton step."""


@dataclass
class Step:
    """One load step's outcome: converged or not, the candidates and the iterate it ended
    at, its Newton iterations, scaled residual, why it failed."""

    converged: bool
    points: ContactPoints
    p: np.ndarray
    forces: np.ndarray
    iterations: int
    residual: float
    reason: str = ""
    floor: float = 0.0
    """The last step |dp| / L where it stalled above the step tolerance, else 0."""
    definite: bool = True
    """Whether the converged iterate's tangent with the contact forces' share is shown
    positive definite on the null space of the held contacts' gaps (the banded test of
    :func:`..banded.positive_definite_on`; True where the step was not asked to test):
    then its equilibrium is stable; where not, the dense eigenproblem decides
    (:func:`.statics._unstable`)."""


def _contact_step(model: BeamModel, band: np.ndarray, r: np.ndarray, jacobian: np.ndarray,
                  g: np.ndarray, forces: np.ndarray, near: np.ndarray,
                  entry: float) -> tuple[np.ndarray, np.ndarray] | str:
    """(dp, lambda) of one Newton step with tangent ``band`` (its quadratic program in
    the forces of the constraints ``near``, gaps below -``entry`` [m] entering), or why
    it failed."""
    try:
        factorization = BandedLU.factorize(band, model.half_bandwidth)
        dp = factorization.solve(-r)
        new_forces = np.zeros_like(forces)
        if near.size:
            j_near = jacobian[near]
            x = factorization.solve(np.ascontiguousarray(j_near.T)).reshape(model.n_free, -1)
            schur = j_near @ x
            solved = nonnegative_quadratic(0.5 * (schur + schur.T), g[near] + j_near @ dp,
                                           entry)
            if solved is None:
                return ("contact step: the tangent is not positive definite (the equilibrium "
                        "lost its stability: the load path passes a fold or a bifurcation, "
                        "which the contact iteration cannot follow)")
            new_forces[near] = solved
            dp = dp + x @ solved
    except (np.linalg.LinAlgError, ValueError) as err:
        return f"singular tangent: {err}"
    return dp, new_forces


@dataclass(frozen=True)
class ContactNewton:
    """The load step's Newton iteration of one solver: its ``model``, the plain
    ``forward`` solver on the 3D element (residual and step weights, the MIP update),
    ``settings``, ``obstacles``, ``gap_tolerance`` [m], ``length_scale`` [m] and
    ``entry`` [m] (how far a gap must be below 0 to enter the quadratic program)."""

    model: BeamModel
    forward: ForwardSolver
    settings: ForwardSettings
    obstacles: tuple[Obstacle, ...]
    gap_tolerance: float
    length_scale: float
    entry: float

    def _definite(self, band: np.ndarray, following, constraints) -> bool:
        """Whether the tangent ``band`` with the contact forces' share is positive
        definite on the held contacts' null space (the banded test on a copy)."""
        band, b = band.copy(), self.model.half_bandwidth
        add_contact_tangent(band, b, following, constraints)
        return positive_definite_on(band, b, self.forward.residual_weight,
                                    constraints.jacobian[following.forces > 0])

    def __call__(self, points: ContactPoints, p: np.ndarray, forces: np.ndarray,
                 u: np.ndarray, residual_limit: float, step_limit: float,
                 stability: bool = False) -> Step:
        """Newton from (p, forces) under loads u to ``residual_limit`` [N] and
        ``step_limit`` [-] (the step tolerance), with the candidates ``points``;
        ``stability``: test the converged iterate's tangent (:attr:`Step.definite`)."""
        model, settings = self.model, self.settings
        weight = self.forward.residual_weight
        sigma = model.stresses(model.nodal_coordinates(p))
        step = previous = math.inf
        at_floor: Step | None = None
        for iteration in range(1, settings.max_step_iterations + 1):
            following = follow(model, points, self.obstacles, p, forces)
            points, forces = following.points, following.forces
            r, band = model.residual_and_tangent(p, u, sigma)
            constraints = linearized_gaps(self.obstacles, points, p)
            jacobian = constraints.jacobian
            g = np.where(following.imposed, constraints.gaps, np.inf)
            residual = float(np.max(np.abs((r - jacobian.T @ forces) * weight)))
            if not math.isfinite(residual):
                return Step(False, points, p, forces, iteration, math.inf,
                             "non-finite residual")
            touching = forces > 0
            settled = (residual <= residual_limit and np.all(g >= -self.gap_tolerance)
                       and np.all(np.abs(g[touching]) <= self.gap_tolerance))

            def converged(floor: float = 0.0) -> Step:
                """This iterate as converged, its tangent tested where asked."""
                return Step(True, points, p, forces, iteration - 1, residual, floor=floor,
                            definite=not stability or self._definite(band, following,
                                                                     constraints))
            if settled and step <= step_limit:
                return converged()
            if settled and step <= FLOOR_MARGIN * step_limit and step > 0.5 * previous:
                # The steps stopped shrinking just above the tolerance: many touching
                # candidates nearly dependent (a rod lying along a surface) make the
                # forces' split, and so dp, as uncertain as the Schur complement is
                # ill-conditioned. Converged there, and the status says so.
                return converged(step)
            if settled and step <= FLOOR_MARGIN * step_limit and \
                    (at_floor is None or step < at_floor.floor):
                # Kept in case the steps keep wandering at the floor instead of stalling
                # (touching candidates trading force): the best such iterate converged.
                at_floor = converged(step)
            # The constraints within reach of this step: a far obstacle's linearization
            # says nothing about it.
            # A candidate at a held node (a rolling one reaching the clamp) cannot move.
            near = np.flatnonzero(((g < NEAR * self.length_scale) | touching)
                                  & np.any(jacobian != 0, axis=1))
            add_contact_tangent(band, model.half_bandwidth, following, constraints)
            solved = _contact_step(model, band, r, jacobian, g, forces, near, self.entry)
            if isinstance(solved, str):
                return Step(False, points, p, forces, iteration, math.inf, solved)
            dp, new_forces = solved
            previous, step = step, float(np.linalg.norm(dp * self.forward.step_weight))
            if not math.isfinite(step) or step > 1e3:
                return Step(False, points, p, forces, iteration, math.inf,
                             f"diverged (|dp| = {step:.3g})")
            # The mixed (MIP) update of the forward solver: the stresses linearized along
            # the step, which keeps Newton from wandering after large rotations.
            (p, sigma), forces = self.forward.predict(p, dp), new_forces
        if at_floor is not None:
            return dataclasses.replace(at_floor, iterations=settings.max_step_iterations)
        return Step(False, points, p, forces, settings.max_step_iterations, math.inf,
                     f"no convergence in {settings.max_step_iterations} contact Newton "
                     f"iterations")
