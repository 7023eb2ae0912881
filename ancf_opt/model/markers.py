"""Points carried by the robot anywhere along it: the centre line at an arc position,
or a marker rigidly offset from it in the section frame there (a motion-capture marker on
a tip cap, a tool point), with their derivatives with respect to the element coordinates
and to the offset (what a calibration needs)."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..element.kinematics import (COORDINATES_PER_NODE, centre_line, centre_line_gradient,
                                  directors, section_frame)
from ..loads.routing import locate
from .beam import BeamModel


@dataclass(frozen=True)
class Marker:
    """A point fixed to the section at reference arc position ``arc`` [m] in [0, L]:
    the centre line there plus ``offset`` (3,) [m] in the section frame (t, n2, n3) of
    :func:`..element.kinematics.section_frame` (t the unit tangent: an offset (0.008, 0,
    0) at the tip is 8 mm beyond it, along the tip's axis)."""

    name: str
    arc: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@lru_cache(maxsize=1)
def _marker_function() -> ca.Function:
    """(e (24,), xi, l [m], offset (3,) [m]) -> (position (3,) [m], d position / d e
    (3, 24), d position / d offset (3, 3))."""
    e = ca.SX.sym("e", 2 * COORDINATES_PER_NODE)
    xi, length = ca.SX.sym("xi"), ca.SX.sym("l")
    offset = ca.SX.sym("offset", 3)
    t, n2, n3 = section_frame(centre_line_gradient(e, xi, length), *directors(e, xi))
    point = centre_line(e, xi, length) + offset[0] * t + offset[1] * n2 + offset[2] * n3
    return ca.Function("marker", [e, xi, length, offset],
                       [point, ca.jacobian(point, e), ca.jacobian(point, offset)])


@dataclass(frozen=True)
class MarkerPoint:
    """Where a marker is in one configuration: ``position`` (3,) [m]; the element it
    sits on (0-based) and ``d_element`` (3, 24), the derivative of its position with
    respect to that element's coordinates; ``d_offset`` (3, 3) [-], with respect to the
    marker's offset."""

    position: np.ndarray
    element: int
    d_element: np.ndarray
    d_offset: np.ndarray

    def d_coordinates(self, n_coordinates: int) -> np.ndarray:
        """(3, n_coordinates): the derivative with respect to every nodal coordinate."""
        out = np.zeros((3, n_coordinates))
        start = COORDINATES_PER_NODE * self.element
        out[:, start:start + 2 * COORDINATES_PER_NODE] = self.d_element
        return out


def marker_point(model: BeamModel, e: np.ndarray, marker: Marker) -> MarkerPoint:
    """The marker in the configuration of full nodal coordinates e (n_coordinates,) of
    the model. A marker at a node is read on the element that ends there (the tip's is on
    the last)."""
    lengths = model.properties[:, 0]
    if not 0.0 <= marker.arc <= lengths.sum() * (1 + 1e-12):
        raise ValueError(f"marker {marker.name!r}: arc {marker.arc:g} m is not on the "
                         f"robot [0, {lengths.sum():g}] m")
    j, xi = locate(marker.arc, lengths, "end")
    start = COORDINATES_PER_NODE * j
    local = np.asarray(e, dtype=float)[start:start + 2 * COORDINATES_PER_NODE]
    point, d_e, d_offset = _marker_function()(local, xi, lengths[j], np.array(marker.offset))
    return MarkerPoint(np.array(point).ravel(), j, np.array(d_e), np.array(d_offset))


def marker_positions(model: BeamModel, e: np.ndarray,
                     markers: tuple[Marker, ...]) -> np.ndarray:
    """(n_markers, 3) [m] positions of the markers in the model's configuration e
    (n_coordinates,)."""
    return np.array([marker_point(model, e, m).position for m in markers]
                    ).reshape(-1, 3)
