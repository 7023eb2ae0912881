"""The model's prediction of every recorded row and its exact derivatives with respect to
the parameters.

Each row is an equilibrium under its motor commands: by length (what each motor reeled
in, plus its zero; the tendon stretches by T l / EA, or hangs slack at T = 0,
:mod:`..statics.length_control`) or by tension. Rows are solved in order, each from the
last's equilibrium. At an equilibrium p with taut cables A the implicit function theorem
gives, for a parameter theta,

    K s = -dR/dtheta                 (the change at fixed tensions; the LU of K is the
                                      forward solve's, one back-substitution per column)
    J_g dT_A = -(dg_A/dtheta - dl_A/dp s),   J_g = diag(l_f / EA) - dl_A/dp dp/dT_A
    dp/dtheta = s + dp/dT_A dT_A

with g the cables' length gaps. Young's modulus enters R linearly (every stiffness of the
rod is E times geometry, at fixed nu), so dR/dE of a stretch is that stretch's elastic
force over E, taken as the residual of a model with E doubled there minus the model's
(exact: linear); a disc's mass likewise (its weight). A pretension and the gravity
vector are loads: K s = dQ_ext/du. The motor's zero and the tendon's EA enter g alone; a
tendon's angle and offset enter both (:mod:`.cable_geometry`). A marker's position and
the tracker's frame act after the equilibrium: y = R(w) x(e, offset) + t, with
R = Rz(w_z) Ry(w_y) Rx(w_x) about the structure axes."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..model.beam import BeamModel
from ..scene.build import build_model, load_cases
from ..scene.spec import Scene
from ..statics.counting import CountingSolver
from ..statics.forward import ForwardResult, ForwardSolver
from ..statics.length_control import LengthCommand, solve_by_length
from .cable_geometry import CableRouting
from .friction_rows import predict_with_friction
from .measurements import Measurements
from .parameters import ModelValues, Parameter
from .prediction import Prediction, TrackedMarkers

YOUNGS_MODULUS_COLUMN = 1
"""The column of Young's modulus in the model's element properties."""


@dataclass(frozen=True)
class _Model:
    """A model for some parameter values, its forward solver and its cables'
    reference lengths (n_cables,) [m]."""

    model: BeamModel
    solver: ForwardSolver
    rest_lengths: np.ndarray
    routing: dict = dataclasses.field(default_factory=dict)
    """cable -> (its :class:`.cable_geometry.CableRouting`, dl/d(angle, offset) on the
    reference robot), built when a routing parameter first needs it."""
    friction_steps: list = dataclasses.field(default_factory=list)
    """The model's :class:`..friction.FrictionSteps`, built by the first prediction with
    friction (:mod:`.friction_rows`)."""

    def cable_routing(self, cable: int):
        if cable not in self.routing:
            routing = CableRouting.of(self.model, cable)
            self.routing[cable] = (routing,
                                   routing.derivatives(self.model.reference_coordinates)[1])
        return self.routing[cable]


class Predictor:
    """Predictions of a scene's rows for given parameters. ``by_length``: the commands
    are motor displacements [m] (else tensions [N])."""

    def __init__(self, scene: Scene, parameters: tuple[Parameter, ...], by_length: bool):
        self.scene, self.parameters, self.by_length = scene, parameters, by_length
        self.base_model = build_model(scene)
        self.settings = dataclasses.replace(scene.solver, element="spatial")
        self.markers = scene.markers
        cases = load_cases(scene)
        n_u = self.base_model.n_load_parameters
        self.loads = np.zeros(n_u) if not cases else np.array(cases[0].loads, dtype=float)
        self.slots = self.base_model.load_terms.cable_slots
        self.loads[self.slots] = 0.0
        gravity = [k for k, spec in enumerate(scene.loads) if spec.kind == "gravity"]
        self.gravity_slots = (self.base_model.load_terms.load_slices[gravity[0]]
                              if gravity else None)
        self._models: dict[bytes, _Model] = {}
        self.friction = any(spec.cable.friction > 0 for spec in scene.cables)
        """Whether the rows are walked with tendon friction (:mod:`.friction_rows`)."""

    def scene_values(self) -> ModelValues:
        """The scene's own values of everything a parameter may set."""
        cables = [c.cable for c in self.scene.cables]
        # In a calibration scene a cable's displacement is its motor's zero: what it has
        # reeled in at a command of 0 (the recorded commands add to it).
        return ModelValues(self.base_model.properties[:, YOUNGS_MODULUS_COLUMN].copy(),
                           np.array([c.displacement or 0.0 for c in self.scene.cables]),
                           np.array([c.stiffness for c in self.scene.cables]),
                           np.zeros(3), np.zeros(3),
                           np.array([m.offset for m in self.markers]).reshape(-1, 3),
                           np.array([c.angle for c in cables]),
                           np.array([c.offset for c in cables]),
                           np.zeros(len(cables)),
                           np.array(self.scene.discs.masses if self.scene.discs else ()),
                           (self.loads[self.gravity_slots].copy()
                            if self.gravity_slots is not None else np.zeros(3)),
                           np.array([c.friction for c in cables]))

    def _model(self, values: ModelValues) -> "_Model":
        """The model, its solver and its cables' reference lengths for the values' Young's
        moduli and cable routing (kept for the last few)."""
        key = b"".join(np.asarray(a, dtype=float).tobytes() for a in (
            values.youngs_modulus, values.tendon_angle, values.tendon_offset,
            values.disc_mass))
        if key not in self._models:
            if len(self._models) > 8:
                self._models.clear()
            model = self.base_model
            cables = [c.cable for c in self.scene.cables]
            routed = [dataclasses.replace(c, angle=float(a), offset=float(o), offset_end=(
                None if c.offset_end is None else c.offset_end * o / c.offset))
                for c, a, o in zip(cables, values.tendon_angle, values.tendon_offset)]
            discs = self.scene.discs
            masses = tuple(float(m) for m in values.disc_mass)
            if routed != cables or (discs is not None and masses != discs.masses):
                model = build_model(dataclasses.replace(
                    self.scene, cables=tuple(dataclasses.replace(spec, cable=cable)
                                             for spec, cable in zip(self.scene.cables, routed)),
                    discs=None if discs is None else dataclasses.replace(discs, masses=masses)))
            props = model.properties.copy()
            props[:, YOUNGS_MODULUS_COLUMN] = values.youngs_modulus
            model = dataclasses.replace(model, properties=props)
            self._models[key] = _Model(model, ForwardSolver(model, self.settings),
                                       model.cable_lengths(model.reference_coordinates))
        return self._models[key]

    def predict(self, values: ModelValues, rows: Measurements, jacobian: bool = True,
                parameters: tuple[Parameter, ...] | None = None) -> Prediction:
        """Every row solved in order, warm-started from the last converged one of its
        motion pattern (a pattern's first row, and a failed row's second try, from the
        straight robot: so a prediction does not depend on how the rows are split); the
        Jacobian's columns are ``parameters`` (default: the predictor's)."""
        parameters = self.parameters if parameters is None else parameters
        built = self._model(values)
        if self.friction:
            return predict_with_friction(self, built, values, rows, jacobian, parameters)
        model, solver = built.model, built.solver
        counting = CountingSolver(solver)
        n_rows, n_markers = rows.n_rows, len(self.markers)
        positions = np.full((n_rows, n_markers, 3), np.nan)
        tensions = np.full((n_rows, len(self.scene.cables)), np.nan)
        derivative = np.full((n_rows, n_markers, 3, len(parameters)), np.nan) \
            if jacobian else None
        converged = np.zeros(n_rows, dtype=bool)
        failures = []
        probes = self.probes(values, parameters) if jacobian else {}
        previous = None
        for k in range(n_rows):
            if k and rows.patterns[k] != rows.patterns[k - 1]:
                previous = None
            solved = self._solve_row(counting, built, values, rows.commands[k], previous)
            if solved is None:
                solved = self._solve_row(counting, built, values, rows.commands[k], None)
            if isinstance(solved, str):
                failures.append((k, solved))
                continue
            forward, active, cables = solved
            previous = forward
            converged[k] = True
            tensions[k] = forward.loads[self.slots]
            markers = TrackedMarkers(model, forward.nodal_coordinates, self.markers, values)
            positions[k] = markers.positions
            if jacobian:
                dp = self._equilibrium_derivatives(built, values, forward, active, cables,
                                                   rows.commands[k], probes, parameters)
                derivative[k] = markers.jacobian(parameters, model.free_map.step(dp))
        return Prediction(positions, derivative, converged, tensions, counting.solves,
                          tuple(failures))

    def _solve_row(self, solver, built: "_Model", values: ModelValues,
                   commands: np.ndarray, previous: ForwardResult | None):
        """(forward, active (n_commanded,) bool, commanded cable indices), a failure's
        reason (str) from a cold start, or None when a warm start failed."""
        u = self.loads.copy()
        if self.gravity_slots is not None:
            u[self.gravity_slots] = values.gravity
        commanded = np.flatnonzero(np.isfinite(commands))
        if not self.by_length:
            u[self.slots[commanded]] = commands[commanded] + values.pretension[commanded]
            forward = solver.solve(u, previous)
            if forward.converged:
                return forward, np.zeros(0, bool), np.zeros(0, int)
            return None if previous is not None else f"forward solve: {forward.status}"
        if previous is not None:
            u[self.slots] = previous.loads[self.slots]
        try:
            length_commands = tuple(LengthCommand(
                int(c), float(built.rest_lengths[c]),
                float(commands[c] + values.motor_zero[c]), float(values.tendon_stiffness[c]))
                for c in commanded)
        except ValueError as err:
            return f"length command: {err}"
        solved = solve_by_length(solver, u, length_commands, previous)
        if solved.converged:
            return solved.forward, ~solved.slack, commanded
        return None if previous is not None else solved.status

    def probes(self, values: ModelValues,
                parameters: tuple[Parameter, ...]) -> dict[int, tuple[BeamModel, float]]:
        """Per parameter the residual is linear in (Young's modulus, a disc's mass): a
        model with that parameter's entries moved by a step, and the step: E doubled,
        a mass raised by itself or 1 g (from zero)."""
        probes = {}
        for j, parameter in enumerate(parameters):
            if parameter.field not in ("youngs_modulus", "disc_mass"):
                continue
            value = values.entry(parameter.field, parameter.index)
            step = value if parameter.field == "youngs_modulus" else max(value, 1e-3)
            moved = values.with_entries(parameter.field, parameter.index, value + step)
            probes[j] = (self._model(moved).model, step)
        return probes

    def _equilibrium_derivatives(self, built: "_Model", values: ModelValues,
                                 forward: ForwardResult, active: np.ndarray,
                                 cables: np.ndarray, commands: np.ndarray, probes: dict,
                                 parameters: tuple[Parameter, ...]) -> np.ndarray:
        """dp/dtheta (n_free, n_parameters) at a row's equilibrium (module docstring)."""
        model, solver = built.model, built.solver
        taut = cables[active]
        slots = self.slots[taut]
        directions = np.zeros((model.n_load_parameters, taut.size))
        directions[slots, np.arange(taut.size)] = 1.0
        derivatives = solver.derivatives(forward, directions)
        dp_dt = derivatives.sensitivity
        p, u = forward.free_coordinates, forward.loads
        e = forward.nodal_coordinates
        load_matrix = model.load_matrix(e)
        dl_dp = -load_matrix[:, slots].T
        tension = u[slots]
        stiffness = values.tendon_stiffness[taut]
        free_length = built.rest_lengths[taut] - (commands[taut] + values.motor_zero[taut])
        compliance = np.where(np.isinf(stiffness), 0.0, free_length / stiffness)
        stretch = np.where(np.isinf(stiffness), 0.0, tension / stiffness)
        gap_jacobian = np.diag(compliance) - dl_dp @ dp_dt
        out = np.zeros((p.size, len(parameters)))
        residual = model.residual(p, u) if probes else None
        routed = {}
        for j, parameter in enumerate(parameters):
            s = np.zeros(p.size)
            dg = np.zeros(taut.size)
            if j in probes:
                probe, step = probes[j]
                s = -derivatives.factorization.solve((probe.residual(p, u) - residual) / step)
            elif parameter.field in ("pretension", "gravity"):
                columns = (self.slots if parameter.field == "pretension"
                           else np.arange(self.gravity_slots.start, self.gravity_slots.stop))
                s = derivatives.factorization.solve(
                    load_matrix[:, columns[list(parameter.index)]].sum(axis=1))
            elif parameter.field in ("tendon_angle", "tendon_offset"):
                column = 0 if parameter.field == "tendon_angle" else 1
                d_residual = np.zeros(e.size)
                for cable in parameter.index:
                    if cable not in routed:
                        routing, d_rest = built.cable_routing(cable)
                        routed[cable] = (routing.derivatives(e), d_rest)
                    (d_gradient, d_length), d_rest = routed[cable]
                    d_residual += u[self.slots[cable]] * d_gradient[:, column]
                    if cable in taut:
                        i = int(np.flatnonzero(taut == cable)[0])
                        # g = (l_0 - Delta)(1 + T / EA) - l(q): both lengths move
                        dg[i] = d_rest[column] * (1.0 + stretch[i]) - d_length[column]
                s = -derivatives.factorization.solve(model.free_map.reduce(d_residual))
            elif parameter.field in ("motor_zero", "tendon_stiffness"):
                for i, cable in enumerate(taut):
                    if cable in parameter.index:
                        dg[i] = (-(1.0 + stretch[i]) if parameter.field == "motor_zero"
                                 else -free_length[i] * tension[i] / stiffness[i]**2)
            if taut.size and (np.any(dg) or np.any(s)):
                dt = -np.linalg.solve(gap_jacobian, dg - dl_dp @ s)
                out[:, j] = s + dp_dt @ dt
            else:
                out[:, j] = s
        return out
