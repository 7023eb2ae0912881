"""What an inverse statics problem is: the actuation, its bounds, the settings and the
model (Sections 5, 6.3). Solvers are made from a problem (:mod:`.solver`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

from ..settings import ForwardSettings
from ..loads import CableLoad, Moment, unit_direction
from ..model import BeamModel

Method = Literal["reduced", "nlp", "ism"]
METHODS: tuple[str, ...] = ("reduced", "nlp", "ism")
Formulation = Literal["equality", "penalty"]
ReducedSolverName = Literal["trust-region", "ipopt"]


@dataclass(frozen=True)
class ActuatorBounds:
    """Bounds (n_act,) on each actuator: the signed moment about its axis [N m] or a
    cable's tension [N] (``-inf`` / ``inf`` for none); solve-time data: a solver accepts
    other bounds for every target."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "lower", tuple(float(v) for v in self.lower))
        object.__setattr__(self, "upper", tuple(float(v) for v in self.upper))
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

    def load_matrix(self) -> np.ndarray:
        """The identity (n_act, n_act): a cable load's parameter is its tension [N]."""
        return np.eye(self.count)


@dataclass(frozen=True)
class InverseSettings:
    """Method, weights and solver controls (weights are dimensionless: every term is
    scaled to O(1) before weighting).

    method: ``reduced`` (moments only, equilibrium by the forward solver), ``nlp``
    (IPOPT over coordinates and moments) or ``ism`` (the paper's least squares);
    reduced_solver: ``trust-region`` (bounded Gauss-Newton trust region) or ``ipopt`` on
    the reduced problem; tip_tolerance: forward-verified tip error / L at or below which
    a target is reached; continuation_step: tip step / L of the NLP's cold continuation;
    retry_cold: a warm start that misses its target is retried from the zero-moment
    equilibrium (reduced) or by continuation from the straight robot (nlp);
    refine_tip_above, refine_factor: when a solution's tip error / L exceeds the first,
    it is re-solved warm with the shape and effort weights times the second;
    max_iterations: IPOPT iterations, or trust-region iterations, per solve;
    tolerance: IPOPT's ``tol``, and the trust region's relative tolerances;
    warm_mu_init: IPOPT's barrier parameter for warm starts.
    """

    method: Method = "reduced"
    reduced_solver: ReducedSolverName = "trust-region"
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
        choices = {"method": METHODS, "reduced_solver": ("trust-region", "ipopt"),
                   "formulation": ("equality", "penalty"),
                   "hessian": ("exact", "limited-memory")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"inverse.{name}: choose {' or '.join(allowed)}, got "
                                 f"{getattr(self, name)!r}")
        for name in ("tip_weight", "shape_weight", "effort_weight", "residual_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"inverse.{name} must be >= 0, got {value}")
        if not self.tip_weight > 0:
            raise ValueError("inverse.tip_weight must be > 0")
        for name in ("tip_tolerance", "tolerance", "warm_mu_init", "refine_tip_above",
                     "continuation_step", "refine_factor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"inverse.{name} must be > 0, got {value}")
        if self.max_iterations < 1:
            raise ValueError(f"inverse.max_iterations must be >= 1, got {self.max_iterations}")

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
    forward settings used to verify."""

    model: BeamModel
    actuation: Actuation | CableActuation
    settings: InverseSettings = field(default_factory=InverseSettings)
    forward: ForwardSettings = field(default_factory=ForwardSettings)
    fixed_loads: np.ndarray = field(default_factory=lambda: np.zeros(0))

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
