"""Forward statics with cables commanded by length (issue 23): what a position-controlled
winch does.

A cable commanded to reel in Delta [m] has the free (unstretched) length
l_f = l_0 - Delta, l_0 its length on the reference robot. With the tendon's axial
stiffness EA_c [N] (inf: inextensible) its length under tension T is l_f (1 + T / EA_c),
and the path the robot gives it, l(q), can be no longer: the gap

    g(q, T) = l_f (1 + T / EA_c) - l(q) >= 0,    T >= 0,    T g = 0

(taut at g = 0, or slack at exactly zero tension). For frictionless cables this is the
minimum of the potential subject to the length constraints, solved here in the few
tensions: an active-set Newton iteration on g_A(T_A) = 0 over the taut cables A, each
step a warm forward solve (:class:`.forward.ForwardSolver`) with the exact Jacobian

    dg_A / dT_A = diag(l_f / EA_c) - dl_A/dp dp/dT_A,

dp/dT from the forward solver's load sensitivity (one banded LU for all columns); a cable
whose tension would turn negative leaves A, a slack one that the path stretches
(g < 0) joins it. Tensions of the other cables and every other load stay as given.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .forward import ForwardResult, ForwardSolver

MAX_HALVINGS = 12
"""Backtracking halvings of a Newton step before the solve gives up."""


@dataclass(frozen=True)
class LengthCommand:
    """One cable commanded by length: ``cable`` its index among the model's cables,
    ``rest_length`` l_0 [m] (its length on the reference robot), ``displacement`` Delta
    [m] (what the motor reels in; negative pays out), ``stiffness`` EA_c [N] of the
    tendon (inf: inextensible)."""

    cable: int
    rest_length: float
    displacement: float
    stiffness: float = math.inf

    def __post_init__(self) -> None:
        if isinstance(self.cable, bool) or not isinstance(self.cable, (int, np.integer)) \
                or self.cable < 0:
            raise TypeError(f"cable: the cable's index among the model's cables (an "
                            f"integer >= 0), got {self.cable!r}")
        for name in ("rest_length", "displacement", "stiffness"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise TypeError(f"{name}: must be a number [m or N], got {value!r}")
        if not self.rest_length > 0 or not math.isfinite(self.rest_length):
            raise ValueError(f"rest_length: must be a finite length > 0 m, got "
                             f"{self.rest_length!r}")
        if not math.isfinite(self.displacement) or self.displacement >= self.rest_length:
            raise ValueError(f"displacement: must be finite and below the cable's length "
                             f"{self.rest_length:g} m, got {self.displacement!r}")
        if not self.stiffness > 0:
            raise ValueError(f"stiffness: must be > 0 N (inf for an inextensible cable), "
                             f"got {self.stiffness!r}")

    @property
    def free_length(self) -> float:
        """l_f = l_0 - Delta [m]: the commanded unstretched length."""
        return self.rest_length - self.displacement

    @property
    def compliance(self) -> float:
        """d(l_f (1 + T / EA_c)) / dT [m/N]."""
        return self.free_length / self.stiffness


@dataclass(frozen=True)
class LengthSolve:
    """A forward solve by length: the equilibrium (``forward``, under the tensions found),
    per command its tension [N], gap g [m] and whether it is slack; the complementarity
    residual max |T g| / (T_scale L) [-]; Newton iterations and active-set changes."""

    forward: ForwardResult
    tensions: np.ndarray
    gaps: np.ndarray
    slack: np.ndarray
    complementarity: float
    iterations: int
    active_set_changes: int
    converged: bool
    status: str


def _check_commands(model, commands) -> None:
    """TypeError or ValueError naming the command: each a LengthCommand of a cable of
    this model, once, at its reference length; no two through the same holes."""
    if not isinstance(commands, (tuple, list)) or not all(
            isinstance(c, LengthCommand) for c in commands):
        raise TypeError("commands: expected a sequence of LengthCommand")
    rest = model.cable_lengths(model.reference_coordinates)
    for k, command in enumerate(commands):
        if command.cable >= len(model.cables):
            raise ValueError(f"commands[{k}].cable: {command.cable} is not a cable of this "
                             f"model (0..{len(model.cables) - 1})")
        if abs(command.rest_length - rest[command.cable]) > 1e-9 * model.length:
            raise ValueError(f"commands[{k}].rest_length: {command.rest_length:.9g} m, but "
                             f"cable {command.cable} is {rest[command.cable]:.9g} m long on "
                             f"the reference robot")
        for j, other in enumerate(commands[:k]):
            if other.cable == command.cable:
                raise ValueError(f"commands[{k}]: cable {command.cable} is commanded twice "
                                 f"(also commands[{j}])")
            if model.cables[other.cable].route == model.cables[command.cable].route:
                raise ValueError(f"commands[{k}]: cable {command.cable} runs through the "
                                 f"same holes as cable {other.cable} (commands[{j}]); by "
                                 f"length their tensions are not determined")


def solve_by_length(solver: ForwardSolver, loads: np.ndarray,
                    commands: tuple[LengthCommand, ...],
                    initial: ForwardResult | None = None) -> LengthSolve:
    """The equilibrium with ``commands`` in force: ``loads`` (n_load_parameters,) gives
    every other load and the start of the commanded tensions (their slots; clipped at
    0); ``initial`` a nearby equilibrium to start from. The forward settings give the
    gap [m / robot length] at which a taut cable counts as at its length
    (``length_tolerance``) and the iterations allowed (``max_length_iterations``)."""
    model = solver.model
    _check_commands(model, commands)
    length_tolerance = solver.settings.length_tolerance
    max_iterations = solver.settings.max_length_iterations
    cables = np.array([c.cable for c in commands], dtype=int)
    slots = model.load_terms.cable_slots[cables]
    free = np.array([c.free_length for c in commands])
    compliance = np.array([c.compliance for c in commands])
    tolerance = length_tolerance * model.length
    u = np.array(loads, dtype=float)
    u[slots] = np.maximum(u[slots], 0.0)

    def state(tensions, start):
        trial = u.copy()
        trial[slots] = tensions
        result = solver.solve(trial, start)
        if not result.converged:
            return result, None
        lengths = model.cable_lengths(result.nodal_coordinates)[cables]
        return result, free + compliance * tensions - lengths

    tensions = u[slots].copy()
    forward, gaps = state(tensions, initial)
    if gaps is None:
        return _failed(forward, tensions, commands, 0, 0, f"forward solve: {forward.status}")
    active = (tensions > 0) | (gaps < 0)
    changes = 0
    for iteration in range(1, max_iterations + 1):
        if _settled(tensions, gaps, active, tolerance):
            return _solved(forward, tensions, gaps, active, iteration - 1, changes, model.length)
        jacobian = _gap_jacobian(solver, forward, slots[active], compliance[active])
        step = np.zeros_like(tensions)
        step[active] = np.linalg.solve(jacobian, -gaps[active])
        merit = np.linalg.norm(gaps[active])
        for _ in range(MAX_HALVINGS):
            trial = np.maximum(tensions + step, 0.0)
            result, trial_gaps = state(trial, forward)
            if trial_gaps is not None and np.linalg.norm(
                    np.where(active, trial_gaps, np.minimum(trial_gaps, 0.0))) < merit \
                    + tolerance:
                break
            step *= 0.5
        else:
            return _failed(forward, tensions, commands, iteration, changes,
                           "length control: no Newton step reduced the length gaps")
        tensions, forward, gaps = trial, result, trial_gaps
        now = (tensions > 0) | (gaps < -tolerance)
        changes += int(np.sum(now != active))
        active = now
    return _failed(forward, tensions, commands, max_iterations, changes,
                   f"length control: not settled in {max_iterations} iterations")


def _gap_jacobian(solver: ForwardSolver, forward: ForwardResult, slots: np.ndarray,
                  compliance: np.ndarray) -> np.ndarray:
    """dg_A/dT_A (n_A, n_A) [m/N] at the equilibrium ``forward``."""
    model = solver.model
    directions = np.zeros((model.n_load_parameters, slots.size))
    directions[slots, np.arange(slots.size)] = 1.0
    dp = solver.load_sensitivity(forward, directions)
    # A cable's column of dQ_ext/du is -dl/dp (its tension pulls the path shorter).
    dl_dp = -model.load_matrix(forward.nodal_coordinates)[:, slots].T
    return np.diag(compliance) - dl_dp @ dp


def _settled(tensions, gaps, active, tolerance) -> bool:
    return bool(np.all(np.abs(gaps[active]) <= tolerance) and np.all(tensions >= 0)
                and np.all(gaps[~active] >= -tolerance))


def _solved(forward, tensions, gaps, active, iterations, changes, length) -> LengthSolve:
    tensions = np.where(active, tensions, 0.0)
    scale = max(float(np.max(tensions, initial=0.0)), 1.0)
    return LengthSolve(forward, tensions, gaps, ~active,
                       float(np.max(np.abs(tensions * gaps), initial=0.0)) / (scale * length),
                       iterations, changes, True, "converged")


def _failed(forward, tensions, commands, iterations, changes, status) -> LengthSolve:
    n = len(commands)
    return LengthSolve(forward, tensions, np.full(n, np.nan), np.zeros(n, bool), math.nan,
                       iterations, changes, False, status)


def motor_commands(model, e: np.ndarray, tensions: np.ndarray,
                   stiffness: np.ndarray) -> tuple[LengthCommand, ...]:
    """The length commands that realize an equilibrium: every cable reeled in by
    Delta = l_0 - l(q) / (1 + T / EA_c), what its motor must take up so that its path at e
    (12 n_nodes,) is its length under its tension T (n_cables,) [N] (stiffness EA_c
    (n_cables,) [N], inf: inextensible)."""
    rest = model.cable_lengths(model.reference_coordinates)
    lengths = model.cable_lengths(e)
    return tuple(LengthCommand(k, float(rest[k]),
                               float(rest[k] - lengths[k] / (1 + tensions[k] / stiffness[k])),
                               float(stiffness[k]))
                 for k in range(len(lengths)))


def played_by_length(solver: ForwardSolver, equilibrium: ForwardResult,
                     stiffness: np.ndarray) -> tuple[LengthSolve, tuple[LengthCommand, ...],
                                                     float, float]:
    """The check of an equilibrium's cable tensions by its motors: its length commands
    (:func:`motor_commands`) played forward by length from zero tension. Returns the
    solve, the commands, the largest node position difference [m] and the largest
    tension difference [N] from the equilibrium (NaN when the solve failed)."""
    model = solver.model
    slots = model.load_terms.cable_slots
    tensions = equilibrium.loads[slots]
    commands = motor_commands(model, equilibrium.nodal_coordinates, tensions, stiffness)
    start = np.array(equilibrium.loads, dtype=float)
    start[slots] = 0.0
    solved = solve_by_length(solver, start, commands)
    if not solved.converged:
        return solved, commands, math.nan, math.nan
    positions = model.node_positions(solved.forward.nodal_coordinates) \
        - model.node_positions(equilibrium.nodal_coordinates)
    return (solved, commands, float(np.max(np.linalg.norm(positions, axis=1))),
            float(np.max(np.abs(solved.tensions - tensions))))
