"""What a prediction of calibration rows is (:class:`Prediction`), the tracker's frame
(y = R(w) x + t) and the Jacobian columns a marker adds after the equilibrium: shared by
the frictionless rows (:mod:`.predict`) and the rows with friction
(:mod:`.friction_rows`)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..model.markers import marker_point
from .parameters import Parameter


@lru_cache(maxsize=1)
def tracker_function() -> ca.Function:
    """(x (3,), w (3,) [rad], t (3,) [m]) -> (y, dy/dx, dy/dw): y = Rz Ry Rx x + t."""
    x, w, t = ca.SX.sym("x", 3), ca.SX.sym("w", 3), ca.SX.sym("t", 3)

    def turn(angle, i, j):
        m = ca.SX.eye(3)
        m[i, i], m[j, j] = ca.cos(angle), ca.cos(angle)
        m[i, j], m[j, i] = -ca.sin(angle), ca.sin(angle)
        return m

    rotation = turn(w[2], 0, 1) @ turn(w[1], 2, 0) @ turn(w[0], 1, 2)
    y = rotation @ x + t
    return ca.Function("tracker", [x, w, t], [y, ca.jacobian(y, x), ca.jacobian(y, w)])


def tracker_rotation(w: np.ndarray) -> np.ndarray:
    """R(w) (3, 3) of the tracker's rotation angles w (3,) [rad]."""
    return np.array(tracker_function()(np.zeros(3), w, np.zeros(3))[1])


@dataclass(frozen=True)
class Prediction:
    """The rows as the model sees them: ``positions`` (n_rows, n_markers, 3) [m] in the
    tracker's frame (NaN where a row's solve failed); ``jacobian`` (n_rows, n_markers, 3,
    n_parameters) [m per parameter unit] or None; ``converged`` (n_rows,) bool;
    ``tensions`` (n_rows, n_cables) [N]; ``forward_solves`` the forward solves it took
    (length control takes several per row); ``failures`` (row, reason) of the rows
    that did not converge."""

    positions: np.ndarray
    jacobian: np.ndarray | None
    converged: np.ndarray
    tensions: np.ndarray
    forward_solves: int
    failures: tuple[tuple[int, str], ...]


def marker_columns(parameters: tuple[Parameter, ...], marker: int, dy_dtheta: np.ndarray,
                   dy_doffset: np.ndarray, dy_dw: np.ndarray) -> np.ndarray:
    """(3, n_parameters): the equilibrium's columns, plus the tracker's and the
    marker offset's own."""
    out = dy_dtheta.copy()
    for j, parameter in enumerate(parameters):
        if parameter.field == "tracker_translation":
            out[list(parameter.index), j] += 1.0
        elif parameter.field == "tracker_rotation":
            out[:, j] += dy_dw[:, list(parameter.index)].sum(axis=1)
        elif parameter.field == "marker_offset":
            for flat in parameter.index:
                if flat // 3 == marker:
                    out[:, j] += dy_doffset[:, flat % 3]
    return out


class TrackedMarkers:
    """The markers of a row's equilibrium as the tracker sees them: ``positions``
    (n_markers, 3) [m] in its frame; :meth:`jacobian` their derivatives by the
    parameters given dp/dtheta."""

    def __init__(self, model, e: np.ndarray, markers, values):
        self.e = e
        self.points = [marker_point(model, e, dataclasses.replace(
            marker, offset=tuple(values.marker_offset[i]))) for i, marker in
            enumerate(markers)]
        self.tracked = [tracker_function()(pt.position, values.tracker_rotation,
                                           values.tracker_translation) for pt in self.points]
        self.positions = np.array([np.array(y).ravel() for y, _, _ in self.tracked])

    def jacobian(self, parameters: tuple[Parameter, ...], de: np.ndarray) -> np.ndarray:
        """(n_markers, 3, n_parameters) from the full-coordinate change de (n_coords,
        n_parameters) of the equilibrium (:func:`marker_columns`)."""
        out = []
        for i, (pt, (_, dy_dx, dy_dw)) in enumerate(zip(self.points, self.tracked)):
            dy_dx = np.array(dy_dx)
            out.append(marker_columns(parameters, i, dy_dx @ pt.d_coordinates(self.e.size) @ de,
                                      dy_dx @ pt.d_offset, np.array(dy_dw)))
        return np.array(out)
