"""The parameters a calibration fits: each a scalar that sets entries of the model's
values (:class:`ModelValues`), with its bounds, an optional Gaussian prior and a start."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ModelValues:
    """What a calibration may change in a scene, in SI units:
    ``youngs_modulus`` (n_elements,) [Pa] per element; ``motor_zero`` (n_cables,) [m]
    what each motor has reeled in at a command of zero (a pretension, or the motor's
    offset); ``tendon_stiffness`` (n_cables,) [N] each tendon's EA (inf: inextensible);
    ``tracker_translation`` t (3,) [m] and ``tracker_rotation`` w (3,) [rad] of the
    tracker's frame: a point x of the robot's structure frame is measured at R(w) x + t,
    R(w) = Rz(w_z) Ry(w_y) Rx(w_x) about the structure axes; ``marker_offset``
    (n_markers, 3) [m] each marker's offset in its section's frame; ``tendon_angle``
    (n_cables,) [rad] each cable's angle in the section at the base and
    ``tendon_offset`` (n_cables,) [m] its offset there (a converging cable's end offset
    keeps its ratio to it); ``pretension`` (n_cables,) [N] added to each tension command;
    ``disc_mass`` (n_discs,) [kg] each spacer disc's mass (its weight under the scene's
    gravity); ``gravity`` (3,) [m/s^2] the scene's gravity vector in the structure frame
    (zero without a gravity load)."""

    youngs_modulus: np.ndarray
    motor_zero: np.ndarray
    tendon_stiffness: np.ndarray
    tracker_translation: np.ndarray
    tracker_rotation: np.ndarray
    marker_offset: np.ndarray
    tendon_angle: np.ndarray
    tendon_offset: np.ndarray
    pretension: np.ndarray
    disc_mass: np.ndarray
    gravity: np.ndarray
    tendon_friction: np.ndarray

    def with_entries(self, field: str, index: tuple[int, ...], value: float) -> "ModelValues":
        """A copy with ``field``'s entries ``index`` (flat) set to ``value``."""
        array = np.array(getattr(self, field), dtype=float)
        array.reshape(-1)[list(index)] = value
        return dataclasses.replace(self, **{field: array})

    def entry(self, field: str, index: tuple[int, ...]) -> float:
        """The value of ``field``'s first entry of ``index`` (flat)."""
        return float(np.asarray(getattr(self, field)).reshape(-1)[index[0]])


QUANTITIES: dict[str, tuple[str, str]] = {
    "youngs_modulus": ("Pa", "Young's modulus of the elements in a stretch"),
    "motor_zero": ("m", "what a motor has reeled in at a command of zero"),
    "tendon_stiffness": ("N", "a tendon's axial stiffness EA"),
    "tracker_translation": ("m", "the tracker frame's origin, one axis"),
    "tracker_rotation": ("rad", "the tracker frame's rotation about one structure axis"),
    "marker_offset": ("m", "a marker's offset in its section frame, one axis"),
    "tendon_angle": ("rad", "a cable's angle in the section"),
    "tendon_offset": ("m", "a cable's offset from the centre line"),
    "pretension": ("N", "a tension added to a cable's tension commands"),
    "disc_mass": ("kg", "the mass of each listed spacer disc"),
    "gravity": ("m/s^2", "the gravity vector, one structure axis (its direction and size)"),
    "tendon_friction": ("-", "a cable's friction coefficient mu at its guides"),
}
"""The fields of :class:`ModelValues` a parameter may set: (unit, meaning)."""


@dataclass(frozen=True)
class Parameter:
    """One fitted scalar: it sets ``field``'s flat entries ``index`` of the
    :class:`ModelValues` (several for a Young's modulus over several elements) to one
    value [the field's unit], kept in [lower, upper]; ``prior`` (mean, sigma) adds the
    residual (value - mean) / sigma; ``start`` the fit's first value (None: the scene's).
    ``scale``: the value's typical size, which the fit divides by."""

    name: str
    field: str
    index: tuple[int, ...]
    lower: float
    upper: float
    prior: tuple[float, float] | None = None
    start: float | None = None

    def __post_init__(self) -> None:
        if self.field not in QUANTITIES:
            raise ValueError(f"{self.name}: no such quantity {self.field!r}")
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)
                and self.lower < self.upper):
            raise ValueError(f"{self.name}: bounds must be finite with lower < upper, got "
                             f"[{self.lower:g}, {self.upper:g}]")

    @property
    def unit(self) -> str:
        return QUANTITIES[self.field][0]

    @property
    def scale(self) -> float:
        """[unit] the bounds' width: the fit works in value / scale."""
        return self.upper - self.lower


def values_of(parameters: tuple[Parameter, ...], base: ModelValues,
              x: np.ndarray) -> ModelValues:
    """The model values with every parameter set to its entry of x (n_parameters,)."""
    values = base
    for parameter, value in zip(parameters, x):
        values = values.with_entries(parameter.field, parameter.index, float(value))
    return values


def start_vector(parameters: tuple[Parameter, ...], base: ModelValues) -> np.ndarray:
    """(n_parameters,) each parameter's start: its own, else the scene's value."""
    return np.array([p.start if p.start is not None else base.entry(p.field, p.index)
                     for p in parameters])
