"""One quasi-static step of cables with friction at their guides, from the state the last
step left (:mod:`.chain` has the pieces and the wrap angles).

Each commanded cable is a chain of n pieces with tensions T_j and unstretched lengths
lambda_j: a piece is as long as the robot makes it, l_j(q) = lambda_j (1 + T_j / EA_c).
Let m_k = sum_{j >= k} lambda_j be the unstretched cable distal of hole k and
Dm_k = m_k - m_k(last step). Coulomb friction at hole k (wrap angle theta_k(q)) is the
capstan law where the cable slides and the friction cone where it sticks:

    Dm_k < 0 (drawn in, towards the motor):  T_{k-1} = T_k exp(+mu theta_k)
    Dm_k > 0 (paid out, towards the tip):    T_{k-1} = T_k exp(-mu theta_k)
    Dm_k = 0 (sticks):   T_k exp(-mu theta_k) <= T_{k-1} <= T_k exp(+mu theta_k),

a box-constrained variational inequality per hole, written as the one semismooth equation

    F_k = T_{k-1} - mid(T_k e^{-mu theta_k}, T_{k-1} - c Dm_k, T_k e^{mu theta_k}) = 0

(any c > 0 [N/m] gives the same solutions). The command closes the chain: by tension
T_0 = T_cmd, by length min(T_0 / c, l_0 - Delta - sum lambda_j) = 0: at its length, or
slack (a frictionless cable by length is one piece: the complementarity of
:mod:`..statics.length_control`). Through the cone a slack first piece makes every piece
slack (T_{k-1} = 0 forces T_k = 0 over a finite wrap): a cable is taut along its length
or slack along it, snug (lambda_j = l_j) at zero tension.

The step is solved in the few cable unknowns z = (T, lambda) by semismooth Newton (an
active set: each hole sticks or slides by the branch of its mid), every iterate a warm
forward solve under the piece tensions, with the exact Jacobian

    dl_j/dT_i = dl_j/de W dp/dT_i,   dtheta_k/dT_i likewise,

dp/dT from the forward solver's load sensitivity (one banded LU for all columns). The
same Jacobian at the solution gives the step's derivatives by the implicit function
theorem (``derivatives=True`` keeps it; :mod:`.inverse` uses it). Why semismooth rather
than a smoothed friction law: docs/friction.md (measured).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..loads import PieceTensions
from ..statics.counting import CountingSolver
from ..statics.forward import ForwardResult, ForwardSolver
from ..statics.length_control import MAX_HALVINGS, LengthCommand
from .chain import chain_of
from .laws import CoulombLaw, FrictionLaw, Hole
from .results import (ChainPartials, ChainResult, ChainState, FrictionStep,
                      hole_states)
from .start import halfway, pull_direction, sliding_start, start_tensions

MAX_ACTIVE_SET_JUMPS = 8
"""Full Newton steps onto a new active set a solve may take without the residual falling."""

MAX_BISECTIONS = 4
"""How often a step that Newton cannot solve is halved (into at most 16 steps)."""

class FrictionEquations:
    """The equations of a friction step (module docstring) on one forward solver's model:
    the chains (the cables with piece tensions, :class:`.PieceTensions`, and the cables
    commanded by length), their residual F(z) and its exact Jacobian. ``commands``: the
    cables commanded by length (:class:`LengthCommand`); every other chain is commanded by
    its tension T_0 in u; ``stiffness`` (n_cables,) EA_c [N] of the tension-commanded
    cables (inf: inextensible); ``law`` the friction law at the holes (:mod:`.laws`: the
    Coulomb cone, or the smooth law it is measured against)."""

    def __init__(self, solver: ForwardSolver, commands: tuple[LengthCommand, ...] = (),
                 stiffness: np.ndarray | None = None, law: FrictionLaw = CoulombLaw()):
        self.solver = solver
        self.law = law
        model = solver.model
        self.by_length = {c.cable: c for c in commands}
        with_pieces = [load.cable for load in model.loads if isinstance(load, PieceTensions)]
        cables = [k for k, cable in enumerate(model.cables)
                  if cable in with_pieces or k in self.by_length]
        self.chains = tuple(chain_of(model, k) for k in cables)
        self.friction = np.array([c.friction for c in self.chains])
        """mu [-] per chain: its cable's, until :meth:`set_friction`."""
        self.set_stiffness(np.full(len(model.cables), math.inf) if stiffness is None
                           else np.asarray(stiffness, dtype=float))
        sizes = [c.n_pieces for c in self.chains]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.n_tensions = int(self.offsets[-1])
        directions = np.zeros((model.n_load_parameters, self.n_tensions))
        for chain, start in zip(self.chains, self.offsets):
            directions[np.ix_(chain.slots, np.arange(start, start + chain.n_pieces))] = \
                chain.tension_directions
        self.directions = directions
        self.tolerance = solver.settings.length_tolerance

    def set_friction(self, friction: np.ndarray) -> None:
        """Each chain's mu from ``friction`` (n_cables,) [-] (a calibration's values)."""
        self.friction = np.array([float(friction[c.cable]) for c in self.chains])

    def set_stiffness(self, stiffness: np.ndarray) -> None:
        """EA_c [N] of the chains commanded by tension from ``stiffness`` (n_cables,)
        (those by length take their command's)."""
        self.stiffness = np.array([self.by_length[c.cable].stiffness if c.cable in
                                   self.by_length else float(stiffness[c.cable])
                                   for c in self.chains])

    def initial_states(self) -> tuple[ChainState, ...]:
        """The reference robot's: every piece snug at its reference length, no tension."""
        return tuple(ChainState(c.rest.copy(), np.zeros(c.n_pieces)) for c in self.chains)

    def loads_with(self, u: np.ndarray, tensions: np.ndarray) -> np.ndarray:
        """u with every chain's slots set from the piece tensions (n_T,) [N]."""
        out = np.array(u, dtype=float)
        for chain, start in zip(self.chains, self.offsets):
            t = tensions[start:start + chain.n_pieces]
            out[chain.slots] = np.concatenate([t[:1], t[1:] - t[0]])
        return out

    # -- the residual and its Jacobian -----------------------------------------------
    def residual(self, z, u, previous, forward, jacobian: bool, ties):
        """F(z) (2 n_T,) [m or N], the branches taken, and if asked dF/dz, at the scales
        of the step being solved (``self.scale``, :meth:`scales`); ``ties`` per chain the
        direction it is pulled ("in" or "out"), for a hole whose cone is a point."""
        n_t = self.n_tensions
        tensions, unstretched = z[:n_t], z[n_t:]
        e = forward.nodal_coordinates
        rows = np.zeros(2 * n_t)
        c = self.slip_scale
        jac = np.zeros((2 * n_t, 2 * n_t)) if jacobian else None
        if jacobian:
            # dp/dT and K's LU, kept: the step's derivatives at its solution are these.
            self.derivatives = self.solver.derivatives(forward, self.directions)
            dt = self.solver.model.free_map.step(self.derivatives.sensitivity)
        branches, partials = [], []
        for i, (chain, start) in enumerate(zip(self.chains, self.offsets)):
            n = chain.n_pieces
            idx = np.arange(start, start + n)
            t, lam = tensions[idx], unstretched[idx]
            lengths, wraps, geometry_jacobian = chain.evaluate(e, jacobian)
            ea = self.stiffness[i]
            compliance = lam / ea if math.isfinite(ea) else np.zeros(n)
            gaps = lam * (1 + t / ea if math.isfinite(ea) else 1.0) - lengths
            command = self.by_length.get(chain.cable)
            rows_g = start + np.arange(n)              # piece equations [m]
            rows_h = n_t + start + np.arange(n - 1)    # hole equations [N]
            row_c = n_t + start + n - 1                # the command
            dgeo = geometry_jacobian @ dt if jacobian else None  # (2n-1, n_T)
            rows[rows_g] = gaps
            if jacobian:
                jac[np.ix_(rows_g, np.arange(n_t))] = -dgeo[:n]
                jac[rows_g, idx] += compliance
                jac[rows_g, n_t + idx] = 1 + (t / ea if math.isfinite(ea) else 0.0)
            moved = np.cumsum((lam - previous[i].unstretched)[::-1])[::-1]  # Dm_k
            chain_branches, holes = [], []
            for k in range(1, n):
                hole = self.law.row(Hole(t[k - 1], t[k], moved[k], self.friction[i],
                                         wraps[k - 1], c, ties[i] == "in"))
                chain_branches.append(hole.state)
                holes.append(hole)
                row = rows_h[k - 1]
                rows[row] = hole.residual
                if jacobian:
                    jac[row, idx[k - 1]] += hole.by_proximal
                    jac[row, idx[k]] += hole.by_distal
                    jac[row, :n_t] += hole.by_wrap * dgeo[n + k - 1]
                    jac[row, n_t + idx[k:]] += hole.by_moved
            branches.append(tuple(chain_branches))
            if jacobian:
                partials.append(ChainPartials(tuple(holes), geometry_jacobian))
            if command is not None:
                # min(T_0 / c, l_f - sum lambda) = 0: at its length, or slack at T_0 = 0
                # (and then, through the cone, at zero tension all along).
                if t[0] / c < command.free_length - np.sum(lam):
                    rows[row_c] = -t[0] / c
                    if jacobian:
                        jac[row_c, idx[0]] = -1.0 / c
                else:
                    rows[row_c] = np.sum(lam) - command.free_length
                    if jacobian:
                        jac[row_c, n_t + idx] = 1.0
            else:
                rows[row_c] = t[0] - u[chain.slots[0]]
                if jacobian:
                    jac[row_c, idx[0]] = 1.0
        self.partials = tuple(partials)
        return rows, branches, jac

    def scales(self, u, previous) -> tuple[float, np.ndarray]:
        """(T_scale [N]: the largest commanded or last tension, at least 1 N; per residual
        row its weight: 1 / L for lengths [m], 1 / T_scale for tensions [N])."""
        model = self.solver.model
        scale = max(1.0, float(np.max(np.abs(u[[c.slots[0] for c in self.chains]]),
                                      initial=0.0)),
                    max((float(np.max(s.tensions, initial=0.0)) for s in previous),
                        default=0.0))
        weights = np.concatenate([np.full(self.n_tensions, 1.0 / model.length),
                                  np.full(self.n_tensions, 1.0 / scale)])
        for chain, start in zip(self.chains, self.offsets):
            if chain.cable in self.by_length:   # its command row is a length
                weights[self.n_tensions + start + chain.n_pieces - 1] = 1.0 / model.length
        return scale, weights

    @property
    def slip_scale(self) -> float:
        """c [N/m] of the residual: the tension scale per 1e-3 L of slip."""
        return self.scale / (1e-3 * self.solver.model.length)


class FrictionSteps(FrictionEquations):
    """The friction steps of one forward solver's model: build once (as
    :class:`FrictionEquations`), call :meth:`solve` per step."""

    def solve(self, loads: np.ndarray, previous: tuple[ChainState, ...] | None = None,
              initial: ForwardResult | None = None, commands: tuple[LengthCommand, ...] = (),
              derivatives: bool = False) -> FrictionStep:
        """The equilibrium under ``loads`` u (every other load; T_0 of the cables
        commanded by tension) from the chains' ``previous`` states (None: the reference
        robot's) and the nearby equilibrium ``initial``; ``commands``: this step's length
        commands (the cables of the constructor's, new displacements); ``derivatives``:
        keep the Jacobian at the solution."""
        if commands:
            if {c.cable for c in commands} != set(self.by_length):
                raise ValueError("commands: a step commands the same cables by length as "
                                 "the FrictionSteps were built with")
            self.by_length = {c.cable: c for c in commands}
            self.stiffness = np.array([self.by_length[c.cable].stiffness if c.cable in
                                       self.by_length else ea
                                       for c, ea in zip(self.chains, self.stiffness)])
        previous = self.initial_states() if previous is None else previous
        step = self._bisected(np.array(loads, dtype=float), previous, initial, derivatives,
                              CountingSolver(self.solver), 0)
        if step.converged:
            return step
        return dataclasses.replace(step, status=(
            f"{step.status} (also with the command step halved {MAX_BISECTIONS} times); "
            f"add cases between the last command and this one"))

    def _bisected(self, u, previous, initial, derivatives, solver, depth) -> FrictionStep:
        """The step, or where Newton fails on it, the path's two halves in turn (the
        chains' commands halfway first, every other load as given): the same linear path
        of commands, in shorter steps, each from the last's state."""
        step = self._attempt(u, previous, initial, derivatives, solver, sliding=True)
        if not step.converged:
            step = self._attempt(u, previous, initial, derivatives, solver, sliding=False)
        if step.converged or depth == MAX_BISECTIONS:
            return step
        full = self.by_length
        half_u, self.by_length = halfway(self.chains, self.by_length, u, previous)
        half = self._bisected(half_u, previous, initial, False, solver, depth + 1)
        self.by_length = full
        if not half.converged:
            return step
        step = self._bisected(u, half.states, half.forward, derivatives, solver, depth + 1)
        return dataclasses.replace(step, bisections=step.bisections + 1)

    def _attempt(self, u, previous, initial, derivatives, solver, sliding) -> FrictionStep:
        """One semismooth Newton solve of the step from :func:`.start.sliding_start`
        (``sliding``), or from the last solution with the new commands (where the first
        failed: measured on the shipped path, the sliding start takes 2 iterations for a
        pull and the last solution fails there; a reversal's inverse needed the other)."""
        start_t = np.concatenate([start_tensions(chain, state, u, self.by_length)
                                  for chain, state in zip(self.chains, previous)])
        z = np.concatenate([start_t, np.concatenate([s.unstretched for s in previous])])
        ties = [pull_direction(chain, state, u, self.by_length) for chain, state in
                zip(self.chains, previous)]
        self.scale, self.weights = self.scales(u, previous)
        forward = solver.solve(self.loads_with(u, z[:self.n_tensions]), initial)
        if not forward.converged:
            return self._failed(forward, z, 0, 0, f"forward solve: {forward.status}", solver)
        if sliding:
            # Every hole sliding the way its cable is pulled (capstan from T_0 at the wraps
            # just found), the pieces at their lengths.
            z = sliding_start(self, z, ties, forward)
            forward = solver.solve(self.loads_with(u, z[:self.n_tensions]), forward)
            if not forward.converged:
                return self._failed(forward, z, 0, 0, f"forward solve: {forward.status}",
                                    solver)
        rows, branches, _ = self.residual(z, u, previous, forward, False, ties)
        changes = jumps = 0
        for iteration in range(1, solver.settings.max_length_iterations + 1):
            if np.max(np.abs(rows * self.weights), initial=0.0) <= self.tolerance:
                return self._solved(forward, z, u, previous, iteration - 1, changes,
                                    derivatives, ties, solver)
            rows, branches, jac = self.residual(z, u, previous, forward, True, ties)
            step = np.linalg.solve(jac, -rows)
            n_t = self.n_tensions
            if max(np.max(np.abs(step[:n_t])) / self.scale,
                   np.max(np.abs(step[n_t:])) / solver.model.length) <= self.tolerance:
                # The correction is below the tolerance: the residual is at its round-off
                # floor (a step that does not move, or a command as the last).
                return self._solved(forward, z, u, previous, iteration - 1, changes,
                                    derivatives, ties, solver)
            merit = float(np.linalg.norm(rows * self.weights))
            for halving in range(MAX_HALVINGS):
                trial = z + step
                result = solver.solve(self.loads_with(u, trial[:self.n_tensions]), forward)
                if result.converged:
                    trial_rows, trial_branches, _ = self.residual(trial, u, previous, result,
                                                                   False, ties)
                    if np.linalg.norm(trial_rows * self.weights) < merit * (1 - 1e-4) \
                            + self.tolerance:
                        break
                    # A full step onto another active set is taken even if the residual
                    # grew (a few times): each hole's branch is then where the linear
                    # model put it, and the nonsmooth residual need not fall on the way.
                    if halving == 0 and trial_branches != branches and \
                            jumps < MAX_ACTIVE_SET_JUMPS:
                        jumps += 1
                        break
                step *= 0.5
            else:
                return self._failed(forward, z, iteration, changes,
                                    "friction: no Newton step reduced the residual", solver)
            changes += sum(a != b for old, new in zip(branches, trial_branches)
                           for a, b in zip(old, new))
            z, forward, rows, branches = trial, result, trial_rows, trial_branches
        return self._failed(forward, z, solver.settings.max_length_iterations, changes,
                            f"friction: not settled in "
                            f"{solver.settings.max_length_iterations} iterations", solver)

    def _solved(self, forward, z, u, previous, iterations, changes, derivatives,
                ties, solver) -> FrictionStep:
        rows, branches, jac = self.residual(z, u, previous, forward, derivatives, ties)
        n_t = self.n_tensions
        chains = []
        for i, (chain, start) in enumerate(zip(self.chains, self.offsets)):
            idx = slice(start, start + chain.n_pieces)
            tensions = z[:n_t][idx]
            _, wraps, _ = chain.evaluate(forward.nodal_coordinates, False)
            command = self.by_length.get(chain.cable)
            slack = command is not None and tensions[0] / self.slip_scale < \
                command.free_length - np.sum(z[n_t:][idx])
            if np.min(tensions) < -self.tolerance * self.scale:
                return self._failed(forward, z, iterations, changes,
                                    f"cable {chain.name}: a piece tension below zero "
                                    f"({np.min(tensions):.3g} N)", solver)
            unstretched = z[n_t:][idx].copy()
            tensions = np.zeros_like(tensions) if slack else np.maximum(tensions, 0.0)
            chains.append(ChainResult(chain.cable, chain.name, tensions,
                                      unstretched, wraps, hole_states(
                                          branches[i], unstretched, previous[i],
                                          self.solver.model.length), slack))
        return FrictionStep(forward, tuple(chains), iterations, changes, True, "converged",
                            jac, self.derivatives if derivatives else None,
                            self.partials if derivatives else (),
                            forward_solves=solver.solves,
                            newton_iterations=solver.newton_iterations,
                            solve_time_s=solver.elapsed_s)

    def _failed(self, forward, z, iterations, changes, status, solver) -> FrictionStep:
        return FrictionStep(forward, (), iterations, changes, False, status,
                            forward_solves=solver.solves,
                            newton_iterations=solver.newton_iterations,
                            solve_time_s=solver.elapsed_s)
