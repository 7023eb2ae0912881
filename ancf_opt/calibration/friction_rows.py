"""Calibration rows with tendon friction: each motion pattern's rows walked in order by
:class:`..friction.FrictionSteps`, each from the stick/slip state the last one left (a
pattern's first row from the straight, unloaded robot), with exact derivatives by the
parameters carried along the pattern.

Row k's step solves R(z_k; lambda_{k-1}, theta) = 0 in its cable unknowns z = (T, lambda)
(:mod:`..friction.step`), the robot q(T; theta) inside. With s_theta = dp/dtheta at fixed
tensions (as in :mod:`.predict`: K s = -dR_mech/dtheta) and J_k the step's Jacobian,

    J_k dz_k = -(dR/dtheta|_z + dR/dq s_theta + dR/dlambda_{k-1} dlambda_{k-1}/dtheta)
    dp_k/dtheta = s_theta + dp/dT dT_k/dtheta,

the history entering through the slips Dm of the holes (dlambda_{k-1} = 0 at a pattern's
first row). The direct terms: a motor's zero in the command row, a tendon's EA in its
pieces' lengths, mu in the sliding holes' capstan law (:attr:`.laws.HoleRow.by_friction`),
a pretension in the tension command; Young's modulus, disc masses and gravity through
s_theta alone. A tendon's angle and offset are refused with friction (their pieces'
derivatives by the routing are not built).
"""
from __future__ import annotations


import numpy as np

from ..friction import FrictionSteps
from ..statics.length_control import LengthCommand
from .measurements import Measurements
from .parameters import ModelValues, Parameter
from .prediction import Prediction, TrackedMarkers


def predict_with_friction(predictor, built, values: ModelValues, rows: Measurements,
                          jacobian: bool, parameters: tuple[Parameter, ...]) -> Prediction:
    """:meth:`.predict.Predictor.predict` for a scene with friction (module docstring):
    ``predictor`` the :class:`.predict.Predictor`, ``built`` its model for ``values``."""
    model = built.model
    n_rows, n_markers = rows.n_rows, len(predictor.markers)
    commanded = np.flatnonzero(np.isfinite(rows.commands[0]))
    steps = _steps(predictor, built, values, rows.commands[0], commanded)
    positions = np.full((n_rows, n_markers, 3), np.nan)
    tensions = np.full((n_rows, len(predictor.scene.cables)), np.nan)
    derivative = np.full((n_rows, n_markers, 3, len(parameters)), np.nan) \
        if jacobian else None
    converged = np.zeros(n_rows, dtype=bool)
    failures, solves = [], 0
    probes = predictor.probes(values, parameters) if jacobian else {}
    states = forward = None
    history = np.zeros((steps.n_tensions, len(parameters)))
    for k in range(n_rows):
        if k and rows.patterns[k] != rows.patterns[k - 1]:
            states = forward = None
            history[:] = 0.0
        u, commands = _row(predictor, built, values, rows.commands[k], commanded)
        step = steps.solve(u, states, forward, commands, derivatives=jacobian)
        solves += step.forward_solves
        if not step.converged:
            failures.append((k, f"friction step: {step.status}"))
            states = forward = None
            history[:] = 0.0
            continue
        states, forward = step.states, step.forward
        converged[k] = True
        tensions[k] = forward.loads[predictor.slots]
        markers = TrackedMarkers(model, forward.nodal_coordinates, predictor.markers, values)
        positions[k] = markers.positions
        if jacobian:
            dp, history = _derivatives(predictor, built, steps, step, history, probes,
                                       parameters)
            derivative[k] = markers.jacobian(parameters, model.free_map.step(dp))
    return Prediction(positions, derivative, converged, tensions, solves, tuple(failures))


def _steps(predictor, built, values: ModelValues, first: np.ndarray,
           commanded: np.ndarray) -> FrictionSteps:
    """The model's friction steps (built once per model), with the values' mu and EA."""
    if not built.friction_steps:
        _, commands = _row(predictor, built, values, first, commanded)
        built.friction_steps.append(FrictionSteps(built.solver, commands,
                                                  values.tendon_stiffness))
    steps = built.friction_steps[0]
    steps.set_friction(values.tendon_friction)
    steps.set_stiffness(values.tendon_stiffness)
    return steps


def _row(predictor, built, values: ModelValues, commands: np.ndarray,
         commanded: np.ndarray) -> tuple[np.ndarray, tuple[LengthCommand, ...]]:
    """(u, the length commands) of one row."""
    u = predictor.loads.copy()
    if predictor.gravity_slots is not None:
        u[predictor.gravity_slots] = values.gravity
    if not predictor.by_length:
        u[predictor.slots[commanded]] = commands[commanded] + values.pretension[commanded]
        return u, ()
    return u, tuple(LengthCommand(int(c), float(built.rest_lengths[c]),
                                  float(commands[c] + values.motor_zero[c]),
                                  float(values.tendon_stiffness[c])) for c in commanded)


CABLE_FIELDS = ("motor_zero", "pretension", "tendon_stiffness", "tendon_friction")
"""The kinds with a direct derivative of a chain's rows (:func:`_direct_rows`)."""


def _derivatives(predictor, built, steps: FrictionSteps, step, history: np.ndarray,
                 probes: dict, parameters: tuple[Parameter, ...]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(dp/dtheta (n_free, n_parameters), dlambda/dtheta (n_T, n_parameters)) at a row's
    step, from the last row's dlambda/dtheta ``history`` (module docstring)."""
    model = built.model
    forward = step.forward
    derivatives = step.tension_derivatives   # dp/dT and K's LU at the row's equilibrium
    p, u, e = forward.free_coordinates, forward.loads, forward.nodal_coordinates
    residual = model.residual(p, u) if probes else None
    load_matrix = model.load_matrix(e)
    chained = {chain.cable for chain in steps.chains}
    n_t, n_par = steps.n_tensions, len(parameters)
    s = np.zeros((p.size, n_par))
    direct = np.zeros((2 * n_t, n_par))
    for j, parameter in enumerate(parameters):
        if j in probes:
            probe, size = probes[j]
            s[:, j] = -derivatives.factorization.solve((probe.residual(p, u) - residual)
                                                       / size)
        elif parameter.field == "gravity":
            columns = np.arange(predictor.gravity_slots.start, predictor.gravity_slots.stop)
            s[:, j] = derivatives.factorization.solve(
                load_matrix[:, columns[list(parameter.index)]].sum(axis=1))
        elif parameter.field == "pretension":
            # A frictionless cable commanded by tension is a load; a chain's T_0 is its
            # command row's (below).
            loads = [predictor.slots[c] for c in parameter.index if c not in chained]
            if loads:
                s[:, j] = derivatives.factorization.solve(load_matrix[:, loads].sum(axis=1))
        elif parameter.field in ("tendon_angle", "tendon_offset"):
            raise ValueError(f"{parameter.name}: not fitted with friction (the pieces' "
                             f"derivatives by the routing are not built)")
        if parameter.field not in CABLE_FIELDS:
            continue
        for i, (chain, start) in enumerate(zip(steps.chains, steps.offsets)):
            if chain.cable in parameter.index:
                _direct_rows(direct[:, j], parameter.field, steps, step, i, chain, start)
    de = model.free_map.step(s)
    rhs = direct
    for i, (chain, start) in enumerate(zip(steps.chains, steps.offsets)):
        n = chain.n_pieces
        partials = step.partials[i]
        dgeometry = partials.geometry @ de            # d(lengths, wraps) (2n - 1, n_par)
        rhs[start:start + n] -= dgeometry[:n]
        for k, hole in enumerate(partials.holes, start=1):
            row = n_t + start + k - 1
            rhs[row] += hole.by_wrap * dgeometry[n + k - 1]
            rhs[row] -= hole.by_moved * history[start + k:start + n].sum(axis=0)
    dz = -np.linalg.solve(step.jacobian, rhs)
    return s + derivatives.sensitivity @ dz[:n_t], dz[n_t:].copy()


def _direct_rows(column: np.ndarray, field: str, steps: FrictionSteps, step, i: int, chain,
                 start: int) -> None:
    """Add parameter ``field``'s direct derivative of chain i's rows at fixed z."""
    n_t, n = steps.n_tensions, chain.n_pieces
    result = step.chains[i]
    row_c = n_t + start + n - 1
    if field == "motor_zero" and not result.slack:
        column[row_c] += 1.0       # sum lambda - (l_0 - (command + zero))
    elif field == "pretension":
        column[row_c] -= 1.0       # T_0 - (command + pretension)
    elif field == "tendon_stiffness":
        ea = steps.stiffness[i]
        if np.isfinite(ea):
            column[start:start + n] -= result.unstretched * result.tensions / ea**2
    elif field == "tendon_friction":
        for k, hole in enumerate(step.partials[i].holes, start=1):
            column[n_t + start + k - 1] += hole.by_friction
