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
T_0 = T_cmd, by length sum lambda_j = l_0 - Delta. A frictionless cable by length is one
piece with the complementarity min(T / k, g) = 0 of :mod:`..statics.length_control`.

The step is solved in the few cable unknowns z = (T, lambda) by semismooth Newton (an
active set: each hole sticks or slides by the branch of its mid), every iterate a warm
forward solve under the piece tensions, with the exact Jacobian

    dl_j/dT_i = dl_j/de W dp/dT_i,   dtheta_k/dT_i likewise,

dp/dT from the forward solver's load sensitivity (one banded LU for all columns). The
same Jacobian at the solution gives the step's derivatives (:meth:`FrictionStep.solve_linear`).
Why semismooth rather than a smoothed friction law: docs/friction.md (measured).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..loads import PieceTensions
from ..statics.forward import ForwardResult, ForwardSolver
from ..statics.length_control import MAX_HALVINGS, LengthCommand
from .chain import Chain, chain_of

STATES = ("stick", "in", "out")
"""A hole's state: sticks, slides in (towards the motor), slides out (towards the tip)."""


@dataclass(frozen=True)
class ChainState:
    """What a chain carries to the next step: unstretched piece lengths (n,) [m] and the
    piece tensions (n,) [N] (a start)."""

    unstretched: np.ndarray
    tensions: np.ndarray


@dataclass(frozen=True)
class ChainResult:
    """A chain at a step's solution: tensions (n,) [N] proximal to distal, unstretched
    lengths (n,) [m], wrap angles (n - 1,) [rad] and hole states (n - 1,) of
    :data:`STATES`; ``slack`` for a frictionless cable by length at zero tension."""

    cable: int
    name: str
    tensions: np.ndarray
    unstretched: np.ndarray
    wraps: np.ndarray
    states: tuple[str, ...]
    slack: bool

    @property
    def state(self) -> ChainState:
        return ChainState(self.unstretched, self.tensions)


@dataclass(frozen=True)
class FrictionStep:
    """A step's outcome: the equilibrium (``forward``, under the piece tensions found),
    each chain's :class:`ChainResult`, Newton iterations and hole state changes;
    ``jacobian`` dF/dz at the solution and ``tension_sensitivity`` dp/dT (n_free, n_T)
    for its derivatives."""

    forward: ForwardResult
    chains: tuple[ChainResult, ...]
    iterations: int
    state_changes: int
    converged: bool
    status: str
    jacobian: np.ndarray | None = None
    tension_sensitivity: np.ndarray | None = None
    forward_solves: int = 0
    newton_iterations: int = 0
    """Over every forward solve of the step."""
    solve_time_s: float = 0.0

    @property
    def states(self) -> tuple[ChainState, ...]:
        return tuple(c.state for c in self.chains)


class FrictionSteps:
    """The friction steps of one forward solver's model: build once, call :meth:`solve`
    per step. The chains are the cables with piece tensions (:class:`.PieceTensions`:
    those with friction) and the cables commanded by length. ``commands``: the cables
    commanded by length (:class:`LengthCommand`); every other chain is commanded by its
    tension T_0 in u; ``stiffness``
    (n_cables,) EA_c [N] of the tension-commanded cables (inf: inextensible)."""

    def __init__(self, solver: ForwardSolver, commands: tuple[LengthCommand, ...] = (),
                 stiffness: np.ndarray | None = None):
        self.solver = solver
        model = solver.model
        self.by_length = {c.cable: c for c in commands}
        with_pieces = [load.cable for load in model.loads if isinstance(load, PieceTensions)]
        cables = [k for k, cable in enumerate(model.cables)
                  if cable in with_pieces or k in self.by_length]
        self.chains = tuple(chain_of(model, k) for k in cables)
        stiffness = np.full(len(model.cables), math.inf) if stiffness is None \
            else np.asarray(stiffness, dtype=float)
        self.stiffness = np.array([self.by_length[c.cable].stiffness if c.cable in self.by_length
                                   else stiffness[c.cable] for c in self.chains])
        sizes = [c.n_pieces for c in self.chains]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.n_tensions = int(self.offsets[-1])
        directions = np.zeros((model.n_load_parameters, self.n_tensions))
        for chain, start in zip(self.chains, self.offsets):
            directions[np.ix_(chain.slots, np.arange(start, start + chain.n_pieces))] = \
                chain.tension_directions
        self.directions = directions
        self.tolerance = solver.settings.length_tolerance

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
    def _residual(self, z, u, previous, forward, jacobian: bool, ties):
        """F(z) (2 n_T,) [m or N], the branches taken, and if asked dF/dz; ``ties`` per
        chain the branch of a hole whose cone is a point (a straight cable)."""
        model = self.solver.model
        n_t = self.n_tensions
        tensions, unstretched = z[:n_t], z[n_t:]
        e = forward.nodal_coordinates
        rows = np.zeros(2 * n_t)
        scale = self._tension_scale(u)
        c = scale / (1e-3 * model.length)
        jac = np.zeros((2 * n_t, 2 * n_t)) if jacobian else None
        dt = self._geometry_sensitivity(forward) if jacobian else None
        branches = []
        for i, (chain, start) in enumerate(zip(self.chains, self.offsets)):
            n = chain.n_pieces
            idx = np.arange(start, start + n)
            t, lam = tensions[idx], unstretched[idx]
            lengths, wraps, geometry_jacobian = chain.evaluate(e)
            ea = self.stiffness[i]
            compliance = lam / ea if math.isfinite(ea) else np.zeros(n)
            gaps = lam * (1 + t / ea if math.isfinite(ea) else 1.0) - lengths
            command = self.by_length.get(chain.cable)
            rows_g = start + np.arange(n)              # piece equations [m]
            rows_h = n_t + start + np.arange(n - 1)    # hole equations [N]
            row_c = n_t + start + n - 1                # the command
            dgeo = geometry_jacobian @ dt if jacobian else None  # (2n-1, n_T)
            slack_piece = False
            if n == 1 and command is not None and t[0] / c < gaps[0]:
                rows[rows_g] = t / c            # slack: T = 0
                slack_piece = True
            else:
                rows[rows_g] = gaps
            if jacobian:
                if slack_piece:
                    jac[rows_g[0], idx[0]] = 1.0 / c
                else:
                    jac[np.ix_(rows_g, np.arange(n_t))] = -dgeo[:n]
                    jac[rows_g, idx] += compliance
                    jac[rows_g, n_t + idx] = 1 + (t / ea if math.isfinite(ea) else 0.0)
            moved = np.cumsum((lam - previous[i].unstretched)[::-1])[::-1]  # Dm_k
            chain_branches = []
            for k in range(1, n):
                ratio = math.exp(chain.friction * wraps[k - 1])
                low, high = t[k] / ratio, t[k] * ratio
                trial = t[k - 1] - c * moved[k]
                row = rows_h[k - 1]
                if high - low <= 1e-12 * max(t[k], 1.0) and low - 1e-12 <= trial <= high + 1e-12:
                    # A straight cable's cone is a point: it slides the way it is pulled.
                    trial = high if ties[i] == "in" else low
                if trial >= high:
                    branch, bound, sign = "in", high, 1.0
                elif trial <= low:
                    branch, bound, sign = "out", low, -1.0
                else:
                    branch = "stick"
                chain_branches.append(branch)
                if branch == "stick":
                    rows[row] = c * moved[k]
                    if jacobian:
                        jac[row, n_t + idx[k:]] = c
                    continue
                rows[row] = t[k - 1] - bound
                if jacobian:
                    jac[row, idx[k - 1]] += 1.0
                    jac[row, idx[k]] -= ratio ** sign
                    jac[row, :n_t] -= bound * sign * chain.friction * dgeo[n + k - 1]
            branches.append(tuple(chain_branches))
            if command is not None:
                rows[row_c] = np.sum(lam) - command.free_length
                if jacobian:
                    jac[row_c, n_t + idx] = 1.0
            else:
                rows[row_c] = t[0] - u[chain.slots[0]]
                if jacobian:
                    jac[row_c, idx[0]] = 1.0
        return rows, branches, jac

    def _geometry_sensitivity(self, forward: ForwardResult) -> np.ndarray:
        """de/dT (n_coords, n_T): the full-coordinate change per unit piece tension."""
        dp = self.solver.load_sensitivity(forward, self.directions)
        return self.solver.model.free_map.step(dp)

    def _tension_scale(self, u) -> float:
        return max(1.0, float(np.max(np.abs(u[[c.slots[0] for c in self.chains]]),
                                     initial=0.0)))

    def _merit(self, rows, u) -> float:
        n_t = self.n_tensions
        weights = self._weights(u)
        return float(np.linalg.norm(rows * weights)) if n_t else 0.0

    def _weights(self, u) -> np.ndarray:
        """Per residual row: 1 / L for the piece rows [m], 1 / T_scale for the rest [N]
        (a by-length command row is in m, but its scale does not decide convergence)."""
        n_t = self.n_tensions
        model = self.solver.model
        return np.concatenate([np.full(n_t, 1.0 / model.length),
                               np.full(n_t, 1.0 / self._tension_scale(u))])

    # -- the step ---------------------------------------------------------------------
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
        solver = _Counted(self.solver)
        previous = self.initial_states() if previous is None else previous
        u = np.array(loads, dtype=float)
        start_t = np.concatenate([self._start_tensions(chain, state, u)
                                  for chain, state in zip(self.chains, previous)])
        z = np.concatenate([start_t, np.concatenate([s.unstretched for s in previous])])
        ties = [self._pull_direction(chain, state, u) for chain, state in
                zip(self.chains, previous)]
        forward = solver.solve(self.loads_with(u, z[:self.n_tensions]), initial)
        if not forward.converged:
            return self._failed(forward, z, 0, 0, f"forward solve: {forward.status}", solver)
        # Start on the branch the commands suggest: every hole sliding the way its cable is
        # pulled (capstan from T_0 at the wraps just found), the pieces at their lengths.
        z = self._sliding_start(z, u, ties, forward)
        forward = solver.solve(self.loads_with(u, z[:self.n_tensions]), forward)
        if not forward.converged:
            return self._failed(forward, z, 0, 0, f"forward solve: {forward.status}", solver)
        rows, branches, _ = self._residual(z, u, previous, forward, False, ties)
        changes = 0
        for iteration in range(1, solver.settings.max_length_iterations + 1):
            if self._settled(rows, u):
                return self._solved(forward, z, u, previous, iteration - 1, changes,
                                    derivatives, ties, solver)
            rows, branches, jac = self._residual(z, u, previous, forward, True, ties)
            step = np.linalg.solve(jac, -rows)
            merit = self._merit(rows, u)
            for _ in range(MAX_HALVINGS):
                trial = z + step
                result = solver.solve(self.loads_with(u, trial[:self.n_tensions]), forward)
                if result.converged:
                    trial_rows, trial_branches, _ = self._residual(trial, u, previous, result,
                                                                   False, ties)
                    if self._merit(trial_rows, u) < merit * (1 - 1e-4) + self.tolerance:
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

    def _sliding_start(self, z, u, ties, forward) -> np.ndarray:
        """z with each chain's tensions by the capstan law from its first piece's, in the
        direction ``ties`` gives, and (by tension) its unstretched lengths such that every
        piece is at its length."""
        z = z.copy()
        n_t = self.n_tensions
        for chain, start, tie, ea in zip(self.chains, self.offsets, ties, self.stiffness):
            idx = np.arange(start, start + chain.n_pieces)
            lengths, wraps, _ = chain.evaluate(forward.nodal_coordinates)
            sign = -1.0 if tie == "in" else 1.0
            z[idx[1:]] = z[idx[0]] * np.exp(sign * chain.friction * np.cumsum(wraps))
            if chain.cable not in self.by_length:
                z[n_t + idx] = lengths / (1 + z[idx] / ea)
        return z

    def _pull_direction(self, chain: Chain, state: ChainState, u) -> str:
        """"in" when the command pulls harder than the last step's, else "out"."""
        command = self.by_length.get(chain.cable)
        if command is not None:
            return "in" if command.free_length < np.sum(state.unstretched) else "out"
        return "in" if u[chain.slots[0]] >= state.tensions[0] else "out"

    def _start_tensions(self, chain: Chain, state: ChainState, u) -> np.ndarray:
        """A by-length chain starts from its last tensions; a by-tension one from its
        last distribution scaled to the new command (uniform from none)."""
        if chain.cable in self.by_length:
            return state.tensions.copy()
        command = u[chain.slots[0]]
        if state.tensions[0] > 0:
            return state.tensions * (command / state.tensions[0])
        return np.full(chain.n_pieces, command)

    def _settled(self, rows, u) -> bool:
        return bool(np.max(np.abs(rows * self._weights(u)), initial=0.0) <= self.tolerance)

    def _solved(self, forward, z, u, previous, iterations, changes, derivatives,
                ties, solver) -> FrictionStep:
        rows, branches, jac = self._residual(z, u, previous, forward, derivatives, ties)
        n_t = self.n_tensions
        chains = []
        for i, (chain, start) in enumerate(zip(self.chains, self.offsets)):
            idx = slice(start, start + chain.n_pieces)
            tensions = z[:n_t][idx]
            _, wraps, _ = chain.evaluate(forward.nodal_coordinates)
            slack = chain.n_pieces == 1 and chain.cable in self.by_length and \
                tensions[0] <= 0
            if chain.friction > 0 and np.any(tensions <= 0):
                return self._failed(forward, z, iterations, changes,
                                    f"cable {chain.name}: a piece would go slack; a cable "
                                    f"with friction must stay taut (raise its tension or "
                                    f"its displacement)", solver)
            chains.append(ChainResult(chain.cable, chain.name, np.maximum(tensions, 0.0),
                                      z[n_t:][idx].copy(), wraps, branches[i], slack))
        sensitivity = self.solver.load_sensitivity(forward, self.directions) \
            if derivatives else None
        return FrictionStep(forward, tuple(chains), iterations, changes, True, "converged",
                            jac, sensitivity, *solver.counts())

    def _failed(self, forward, z, iterations, changes, status, solver) -> FrictionStep:
        return FrictionStep(forward, (), iterations, changes, False, status, None, None,
                            *solver.counts())


class _Counted:
    """The forward solver, counting its solves, their Newton iterations and the time
    since the step began."""

    def __init__(self, solver: ForwardSolver):
        self.solver, self.settings, self.model = solver, solver.settings, solver.model
        self.solves = self.iterations = 0
        self.start = time.perf_counter()

    def solve(self, loads, initial=None) -> ForwardResult:
        result = self.solver.solve(loads, initial)
        self.solves += 1
        self.iterations += result.newton_iterations
        return result

    def load_sensitivity(self, result, directions):
        return self.solver.load_sensitivity(result, directions)

    def counts(self) -> tuple[int, int, float]:
        return self.solves, self.iterations, time.perf_counter() - self.start
