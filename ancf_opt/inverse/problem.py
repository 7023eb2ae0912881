"""What an inverse statics problem is: the actuation, its bounds, the settings and the
model (Sections 5, 6.3). Solvers are made from a problem (:mod:`.solver`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal, get_args

import numpy as np

from ..core.options import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, check_options, option
from ..statics.settings import ForwardSettings
from ..loads import CableLoad, Moment, unit_direction
from ..contact.obstacles import Obstacle
from ..model.beam import BeamModel

Method = Literal["newton", "reduced", "nlp", "ism"]
METHODS: tuple[str, ...] = get_args(Method)
WITH_CONTACT: tuple[str, ...] = ("newton", "reduced", "ism")
"""The methods that solve among obstacles, on the contact solver's equilibria (newton
with the touching contacts held, :mod:`..contact.derivatives`; nlp would need the
complementarity conditions among its equations, which it does not have)."""
Formulation = Literal["equality", "penalty"]
ReducedSolverName = Literal["trust-region", "ipopt"]
Hessian = Literal["exact", "limited-memory"]


@dataclass(frozen=True)
class ActuatorBounds:
    """Bounds (n_act,) on each actuator: the signed moment about its axis [N m] or a
    cable's tension [N] (``-inf`` / ``inf`` for none); solve-time data: a solver accepts
    other bounds for every target."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self) -> None:
        for side in ("lower", "upper"):
            values = getattr(self, side)
            if isinstance(values, (str, bytes)) or not all(
                    isinstance(v, (int, float, np.number)) and not isinstance(v, bool)
                    for v in np.ravel(np.asarray(values, dtype=object))):
                raise TypeError(f"bounds: {side} must be numbers [N m or N] (-inf / inf "
                                f"for none), got {values!r}")
            object.__setattr__(self, side, tuple(float(v) for v in np.ravel(values)))
        if len(self.lower) != len(self.upper):
            raise ValueError("actuator bounds: lower and upper need one entry per actuator")
        for k, (lo, hi) in enumerate(zip(self.lower, self.upper)):
            if math.isnan(lo) or math.isnan(hi):
                raise ValueError(f"inverse.lower / inverse.upper: actuator {k + 1} has a NaN "
                                 f"bound ([{lo}, {hi}]); use -inf or inf for none")
            if not lo <= hi:
                raise ValueError(f"inverse.lower: above inverse.upper for actuator {k + 1} "
                                 f"([{lo}, {hi}])")

    @classmethod
    def symmetric(cls, limit: float, count: int) -> "ActuatorBounds":
        """|m_i| <= limit [N m] for ``count`` actuators."""
        if not (limit > 0 and math.isfinite(limit)):
            raise ValueError(f"actuator bound must be a finite number > 0 N m, got {limit}")
        return cls((-limit,) * count, (limit,) * count)

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.lower), np.array(self.upper)


@dataclass(frozen=True)
class Actuation:
    """Moments about fixed axes at chosen nodes: node numbers (1-based, as in the paper),
    axes (n_act, 3) [-] in the structure frame, and the default bounds (n_act,) [N m] on
    the signed moment about each axis (``-inf``/``inf`` for none)."""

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
        for node, axis in zip(self.nodes, self.axes):
            try:
                unit_direction(axis)
            except ValueError as err:
                raise ValueError(f"actuation axis of node {node}: {err}") from None
        self.bounds  # checks the bounds

    @property
    def count(self) -> int:
        return len(self.nodes)

    @property
    def bounds(self) -> ActuatorBounds:
        return ActuatorBounds(self.lower, self.upper)

    kind = "moments"
    load_type = Moment
    """The load class of an actuator: the model's last ``count`` loads are of it."""
    identified_by = "nodes"
    """What ``identifiers`` number, in words for status texts."""
    unit = "N m"
    pull_only = False

    @property
    def identifiers(self) -> tuple[int, ...]:
        """How results name the actuators: their node numbers."""
        return self.nodes

    def description(self) -> dict:
        """What a result document says of the actuators: nodes and axes, no cables."""
        return {"actuated_nodes": list(self.nodes), "moment_axes": [list(a) for a in self.axes],
                "cables": []}

    def load_matrix(self) -> np.ndarray:
        """B (3 n_act, n_act): the moment vectors u = B m of signed moments m [N m]."""
        b = np.zeros((3 * self.count, self.count))
        for k, axis in enumerate(self.axes):
            b[3 * k:3 * k + 3, k] = unit_direction(axis)
        return b


@dataclass(frozen=True)
class CableActuation:
    """Cable tensions as the actuators: the cables' names and tension limits
    (n_act,) [N]; a cable can only pull, so the bounds are 0 <= T_i <= max_tensions_i."""

    names: tuple[str, ...]
    max_tensions: tuple[float, ...]

    kind = "cables"
    load_type = CableLoad
    identified_by = "cables"
    unit = "N"
    pull_only = True

    def __post_init__(self) -> None:
        if not self.names:
            raise ValueError("inverse.actuation = \"cables\": the scene has no [[cables]]")
        if len(self.max_tensions) != len(self.names):
            raise ValueError("cable actuation: one tension limit per cable")
        for name, limit in zip(self.names, self.max_tensions):
            if not (limit > 0 and math.isfinite(limit)):
                raise ValueError(f"cable {name}: max_tension must be a finite number > 0 N, "
                                 f"got {limit}")

    @property
    def count(self) -> int:
        return len(self.names)

    @property
    def identifiers(self) -> tuple[int, ...]:
        """How results name the actuators: cable numbers 1..n, in scene order."""
        return tuple(range(1, self.count + 1))

    @property
    def lower(self) -> tuple[float, ...]:
        return (0.0,) * self.count

    @property
    def upper(self) -> tuple[float, ...]:
        return tuple(self.max_tensions)

    @property
    def bounds(self) -> ActuatorBounds:
        return ActuatorBounds(self.lower, self.upper)

    def description(self) -> dict:
        """What a result document says of the actuators: the cables' names."""
        return {"actuated_nodes": [], "moment_axes": [], "cables": list(self.names)}

    def load_matrix(self) -> np.ndarray:
        """The identity (n_act, n_act): a cable load's parameter is its tension [N]."""
        return np.eye(self.count)


@dataclass(frozen=True)
class InverseSettings:
    """Method, weights and solver controls of the inverse, each field documented and
    range-checked where it is declared (:func:`.options.option`); weights are
    dimensionless (every term is scaled to O(1) before weighting)."""

    method: Method = option(
        "newton", "newton (the tip as a constraint, SQP with exact second derivatives), "
        "reduced (weighted least squares, equilibrium by the forward solver), nlp (IPOPT "
        "over coordinates and actuation) or ism (the paper's least squares, moments only); "
        "a scene with [[obstacles]] takes newton, reduced or ism")
    reduced_solver: ReducedSolverName = option(
        "trust-region", "reduced method: trust-region (bounded Gauss-Newton trust region) or "
        "ipopt on the reduced problem")
    formulation: Formulation = option("equality", "nlp: equilibrium as equality constraints, "
                                      "or as a penalty")
    tip_weight: float = option(1.0, "weight of |r_tip - r*|^2 / L^2", POSITIVE)
    shape_weight: float = option(
        1e-4, "weight of the mean squared node distance to the target shape / L^2",
        NON_NEGATIVE)
    effort_weight: float = option(1e-5, "weight of mean (actuation / its scale)^2",
                                  NON_NEGATIVE)
    residual_weight: float = option(1e6, "weight of the equilibrium residual (penalty "
                                    "formulation)", NON_NEGATIVE)
    tip_tolerance: float = option(1e-4, "forward-verified tip error / L at or below which "
                                  "a target is reached", POSITIVE)
    continuation_step: float = option(0.05, "tip step / L of the NLP's cold continuation",
                                      POSITIVE)
    refine_tip_above: float = option(
        1e-7, "tip error / L above which a solution is re-solved warm with the shape and "
        "effort weights times refine_factor", POSITIVE)
    refine_factor: float = option(1e-3, "factor on the shape and effort weights when "
                                  "refining", POSITIVE)
    max_iterations: int = option(500, "IPOPT, trust-region or Newton iterations per "
                                 "solve", AT_LEAST_ONE)
    kkt_tolerance: float = option(
        1e-9, "newton: scaled first-order optimality residual (and tip constraint / L) at "
        "or below which Newton stops", POSITIVE)
    tolerance: float = option(1e-10, "IPOPT's tol and the trust region's relative "
                              "tolerances", POSITIVE)
    warm_start: bool = option(True, "start each target from the previous solution")
    retry_cold: bool = option(
        True, "retry a missed warm start from the zero-actuation equilibrium (reduced) or by "
        "continuation from the straight robot (nlp)")
    second_start: bool = option(
        True, "newton: a cold solve whose optimality residual rose more than 100-fold "
        "above its best on the way starts again from the reduced method's answer, and the "
        "lower objective is kept (the result records both)")
    warm_mu_init: float = option(1e-6, "IPOPT's barrier parameter for warm starts", POSITIVE)
    hessian: Hessian = option("exact", "nlp: exact or limited-memory Hessian")

    def __post_init__(self) -> None:
        check_options(self, "inverse")

    @property
    def weights(self) -> "Weights":
        return Weights(self.tip_weight, self.shape_weight, self.effort_weight)


@dataclass(frozen=True)
class Weights:
    """Weights of the objective w_tip |r_tip - r*|^2 / L^2 + w_shape mean|r_node - r*_node|^2
    / L^2 + w_effort mean((m / m_scale)^2) [-]."""

    tip: float
    shape: float
    effort: float

    def regularization_scaled(self, factor: float) -> "Weights":
        return Weights(self.tip, factor * self.shape, factor * self.effort)

    @property
    def tip_only(self) -> "Weights":
        """The closest-point problem: tip distance alone."""
        return Weights(self.tip, 0.0, 0.0)


@dataclass
class InverseProblem:
    """What to solve: a model whose last ``actuation.count`` loads are the actuated
    moments or cables (any loads before them are constant, ``fixed_loads`` [N, N m,
    m/s^2], 3 per vector load and 1 per cable), the actuation, the settings and the
    forward settings used to verify; obstacles (and the discs that may touch them) make
    every equilibrium one with contact."""

    model: BeamModel
    actuation: Actuation | CableActuation
    settings: InverseSettings = field(default_factory=InverseSettings)
    forward: ForwardSettings = field(default_factory=ForwardSettings)
    fixed_loads: np.ndarray = field(default_factory=lambda: np.zeros(0))
    obstacles: tuple[Obstacle, ...] = ()
    """Rigid obstacles the robot must stay out of (:mod:`..contact`)."""
    discs: tuple[tuple[float, float], ...] = ()
    """(arc position [m], radius [m]) of every spacer disc: contact candidates."""

    def __post_init__(self) -> None:
        n_actuated = self.actuation.load_matrix().shape[0]
        self.fixed_loads = np.asarray(self.fixed_loads, dtype=float)
        if self.fixed_loads.size + n_actuated != self.model.n_load_parameters:
            raise ValueError("the model's loads must be the fixed loads followed by one "
                             "load per actuator")
        actuated = self.model.loads[-self.actuation.count:]
        if not all(isinstance(load, self.actuation.load_type) for load in actuated):
            raise ValueError(f"the model's last {self.actuation.count} loads must be the "
                             f"actuated {self.actuation.kind}")
        if np.all(self.tip_index < 0):
            raise ValueError("inverse statics needs a free tip position")
        if self.obstacles and self.settings.method not in WITH_CONTACT:
            raise ValueError(f"settings.method: {self.settings.method!r} does not handle "
                             f"obstacles; choose {' or '.join(WITH_CONTACT)}")

    def loads(self, moments: np.ndarray) -> np.ndarray:
        """The model's load vector u for actuator values (n_act,): signed moments [N m]
        or tensions [N] (the inverse modules call both ``moments``)."""
        return np.concatenate([self.fixed_loads, self._actuation_matrix @ moments])

    @cached_property
    def _actuation_matrix(self) -> np.ndarray:
        return self.actuation.load_matrix()

    @cached_property
    def moment_directions(self) -> np.ndarray:
        """du/dm (3 n_loads, n_act): how the load vector changes with the moments."""
        out = np.zeros((self.model.n_load_parameters, self.actuation.count))
        out[self.fixed_loads.size:] = self.actuation.load_matrix()
        return out

    @property
    def length(self) -> float:
        return self.model.length

    @cached_property
    def moment_scale(self) -> float:
        """[N m or N]: the largest finite default bound, else E I / L of the stiffest
        element (moments)."""
        bounds = np.abs(np.concatenate([self.actuation.lower, self.actuation.upper]))
        finite = bounds[np.isfinite(bounds) & (bounds > 0)]
        return float(finite.max()) if finite.size else self.bending_moment_scale

    @property
    def bending_moment_scale(self) -> float:
        return float(np.max(self.model.bending_stiffness)) / self.length

    @cached_property
    def coordinate_scale(self) -> np.ndarray:
        """(n_free,): L for positions [m], 1 for gradients [-]; p / scale is O(1)."""
        model = self.model
        return np.where(model.free_position_mask, self.length, 1.0)

    @cached_property
    def position_rows(self) -> np.ndarray:
        """Indices into p of the free nodal positions (the shape distance's rows)."""
        return np.flatnonzero(self.coordinate_scale != 1.0)

    @property
    def tip_index(self) -> np.ndarray:
        """(3,) index into p of the tip position's components, -1 where fixed."""
        return self.model.tip_index

    def tip(self, e: np.ndarray) -> np.ndarray:
        """Tip position (3,) [m] of full coordinates e."""
        return self.model.tip_position(e)
