"""Frictionless cables (tendons) as loads: the potential T l(q) of a cable under tension T.

A cable runs from its entry at the base through guides to its termination. Its points are
material points of the ANCF position field at the routing's section coordinates (y, z),

    r(x, y, z) = r_c(x) + y r_y(x) + z r_z(x)        (Eq. 4, x the reference arc),

so the cable's length l(q) is a function of the nodal coordinates (for the rod models,
whose section stays rigid, the section frame replaces r_y, r_z: :func:`cable_point`). For a tension T the
cable's potential is V = T l(q): the generalized forces are Q_ext = -T dl/dq and their
Jacobian -T d^2 l/dq^2, both by automatic differentiation. That one expression holds the
termination force and moment, the guide (distributed) forces and the compression of the
backbone, and the loads follow the deformation by construction.

Two kinds of path:

* ``guides``: spacer discs at arc positions s_k; the path is the polygon
  entry -> guide_1 -> ... -> termination (straight spans between the discs);
* ``channel``: the cable runs in a channel along the body, l = int_0^{s_t} |dC/ds| ds
  with C(s) = r(s, y(s), z(s)), integrated by Gauss-Legendre per element.

Routing: offset radius rho(s) from the centre line, linear from ``offset`` at the base to
``offset_end`` at the termination (converging), and angle theta(s) = ``angle`` +
``twist`` s from body y towards body z (helical when twist != 0); y = rho cos theta,
z = rho sin theta.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..element.kinematics import (centre_line, centre_line_gradient, directors, position,
                                  section_frame)

CHANNEL_POINTS = 4
"""Gauss-Legendre points per element of a channel's length integral; the integrand
|dC/ds| is smooth within an element (tests: 4 and 8 points give tips within 1e-9 L)."""


@dataclass(frozen=True)
class Cable:
    """One cable: routing in the section, where it ends and how it is guided.

    offset [m]: rho at the base; offset_end [m]: rho at the termination (None: = offset);
    angle [rad]: theta at the base from body y towards body z; twist [rad/m]: d theta/ds;
    termination [m]: arc position of the termination (a node); guides: ``"channel"`` or
    the arc positions [m] of the guides in (0, termination], the last at the termination;
    friction [-]: the Coulomb coefficient mu between the cable and its guides (0:
    frictionless; :mod:`ancf_opt.friction`).
    """

    offset: float
    termination: float
    angle: float = 0.0
    twist: float = 0.0
    offset_end: float | None = None
    guides: str | tuple[float, ...] = "channel"
    name: str = "cable"
    friction: float = 0.0

    @property
    def route(self) -> tuple:
        """What fixes the cable's path (not its name): two cables of one route have one
        length function."""
        return (self.offset, self.offset_end if self.offset_end is not None else self.offset,
                round(math.remainder(self.angle, 2 * math.pi), 12), self.twist,
                self.termination, self.guides)

    def __post_init__(self) -> None:
        for name in ("offset", "termination", "angle", "twist"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"cable {self.name}: {name} must be finite")
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise ValueError(f"cable {self.name}: friction must be a finite coefficient >= 0, "
                             f"got {self.friction!r}")
        if not self.termination > 0:
            raise ValueError(f"cable {self.name}: termination must lie beyond the base")
        if self.offset_end is not None and not math.isfinite(self.offset_end):
            raise ValueError(f"cable {self.name}: offset_end must be finite")
        if self.guides != "channel":
            guides = tuple(float(s) for s in self.guides)
            object.__setattr__(self, "guides", guides)
            if not guides:
                raise ValueError(f"cable {self.name}: no guides")
            if any(not 0 < s <= self.termination for s in guides) or \
                    any(b <= a for a, b in zip(guides, guides[1:])):
                raise ValueError(f"cable {self.name}: guides must increase within "
                                 f"(0, termination = {self.termination:g} m]")
            if not math.isclose(guides[-1], self.termination, rel_tol=0, abs_tol=1e-12):
                raise ValueError(f"cable {self.name}: the last guide must be the termination")

    def radius(self, s):
        """rho(s) [m] at arc positions s [m]."""
        end = self.offset if self.offset_end is None else self.offset_end
        return self.offset + (end - self.offset) * np.asarray(s) / self.termination

    def section_point(self, s) -> tuple[np.ndarray, np.ndarray]:
        """(y, z) [m] of the cable in the section at arc positions s [m]."""
        theta = self.angle + self.twist * np.asarray(s)
        rho = self.radius(s)
        return rho * np.cos(theta), rho * np.sin(theta)

    def section_slope(self, s) -> tuple[np.ndarray, np.ndarray]:
        """(dy/ds, dz/ds) [-] at arc positions s [m]."""
        end = self.offset if self.offset_end is None else self.offset_end
        theta = self.angle + self.twist * np.asarray(s)
        rho, rho_s = self.radius(s), (end - self.offset) / self.termination
        return (rho_s * np.cos(theta) - rho * self.twist * np.sin(theta),
                rho_s * np.sin(theta) + rho * self.twist * np.cos(theta))


@dataclass(frozen=True)
class CablePieces:
    """A cable cut into pieces that each touch at most two elements.

    spans (n_spans, 2) int: elements (a, b) of the two ends of each straight span;
    span_geometry (n_spans, 8): [xi_a, y_a, z_a, l_a, xi_b, y_b, z_b, l_b] [-, m];
    channel_elements (n_channel,) int and channel_geometry (n_channel, 1 + 6 n_g):
    [l, (xi, w ds, y, z, dy/ds, dz/ds) per Gauss point] [m, -].
    """

    spans: np.ndarray
    span_geometry: np.ndarray
    channel_elements: np.ndarray
    channel_geometry: np.ndarray


def locate(s: float, element_lengths: np.ndarray, side: str = "start") -> tuple[int, float]:
    """(element, xi) of the reference arc position s [m]. A node is put in the element
    that starts there (``side="start"``) or ends there (``"end"``), so that a span
    between consecutive nodes lies in one element."""
    ends = np.cumsum(element_lengths)
    tol = 1e-12 * ends[-1]
    j = (int(np.searchsorted(ends, s + tol, side="right")) if side == "start"
         else int(np.searchsorted(ends, s - tol, side="left")))
    j = min(j, element_lengths.size - 1)
    start = ends[j] - element_lengths[j]
    return j, float(np.clip((s - start) / element_lengths[j], 0.0, 1.0))


def cable_pieces(cable: Cable, element_lengths: np.ndarray) -> CablePieces:
    """The pieces of ``cable`` on a mesh with these element lengths (n_elements,) [m]."""
    element_lengths = np.asarray(element_lengths, dtype=float)
    if cable.guides == "channel":
        xg, wg = np.polynomial.legendre.leggauss(CHANNEL_POINTS)
        xg, wg = 0.5 * (xg + 1), 0.5 * wg
        starts = np.concatenate([[0.0], np.cumsum(element_lengths)[:-1]])
        elements = np.flatnonzero(starts < cable.termination - 1e-12 * element_lengths.sum())
        rows = []
        for j in elements:
            s = starts[j] + xg * element_lengths[j]
            y, z = cable.section_point(s)
            y_s, z_s = cable.section_slope(s)
            rows.append(np.concatenate([[element_lengths[j]], np.column_stack(
                [xg, wg * element_lengths[j], y, z, y_s, z_s]).ravel()]))
        return CablePieces(np.zeros((0, 2), int), np.zeros((0, 8)), elements,
                           np.array(rows))
    points = (0.0,) + cable.guides
    spans, geometry = [], []
    for s_a, s_b in zip(points, points[1:]):
        ends = []
        for s, side in ((s_a, "start"), (s_b, "end")):
            j, xi = locate(s, element_lengths, side)
            y, z = cable.section_point(s)
            ends.append((j, [xi, float(y), float(z), element_lengths[j]]))
        spans.append([ends[0][0], ends[1][0]])
        geometry.append(ends[0][1] + ends[1][1])
    return CablePieces(np.array(spans), np.array(geometry), np.zeros(0, int),
                       np.zeros((0, 1 + 6 * CHANNEL_POINTS)))


def cable_point(e, xi, y, z, length, rigid_section: bool):
    """The cable's point (3,) [m] at section coordinates (y, z) [m] of the section at xi.

    ``rigid_section`` (the rod models): the point y n2 + z n3 off the centre line in the
    section frame of :func:`.kinematics.section_frame` (the frame of the structural strains,
    the rotation closest to both directors about t), the kinematics of a rod whose
    section stays rigid and normal to the centre line; a cable turned about the axis
    is then the same cable. Otherwise the material point r_c + y r_y + z r_z of Eq. 4,
    whose section may deform (the continuum model). At nodes both agree to the director
    penalty's tolerance; within an element the linearly interpolated r_y, r_z are
    shorter than 1 in a bent element, which puts a channel cable too close to the centre
    line by O((kappa l)^2) (1.9e-3 L tip error at 16 elements on a quarter circle,
    against 1.1e-4 L with the section frame).
    """
    if not rigid_section:
        return position(e, xi, y, z, length)
    d2, d3 = directors(e, xi)
    _, n2, n3 = section_frame(centre_line_gradient(e, xi, length), d2, d3)
    return centre_line(e, xi, length) + y * n2 + z * n3
