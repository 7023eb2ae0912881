"""Solid or tubular circular cross-sections (paper Section 3.4, Eq. 42)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CircularSection:
    """Circular cross-section with outer and (optional, 0 = solid) inner diameter [m]."""

    outer_diameter: float
    inner_diameter: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.outer_diameter) and self.outer_diameter > 0):
            raise ValueError(f"outer_diameter: must be > 0 m, got {self.outer_diameter}")
        if not (math.isfinite(self.inner_diameter)
                and 0 <= self.inner_diameter < self.outer_diameter):
            raise ValueError("inner_diameter: must satisfy 0 <= inner_diameter < outer_diameter, "
                             f"got {self.inner_diameter} (outer {self.outer_diameter})")

    @property
    def outer_radius(self) -> float:
        """R_o [m]."""
        return 0.5 * self.outer_diameter

    @property
    def inner_radius(self) -> float:
        """R_i [m]."""
        return 0.5 * self.inner_diameter

    @property
    def area(self) -> float:
        """A = pi (R_o^2 - R_i^2) [m^2]."""
        return math.pi * (self.outer_radius**2 - self.inner_radius**2)

    @property
    def second_moment(self) -> float:
        """I = pi (R_o^4 - R_i^4) / 4 [m^4], the same about every diameter."""
        return math.pi * (self.outer_radius**4 - self.inner_radius**4) / 4.0

    @property
    def polar_moment(self) -> float:
        """J = 2 I [m^4], also the torsion constant of a circular section."""
        return 2.0 * self.second_moment


def section_rule(radial_points: int, angular_points: int):
    """Reference quadrature over a unit annulus, to be scaled to (R_i, R_o).

    Returns (t, w_r, theta, w_theta): Gauss-Legendre nodes t in [0, 1] with weights w_r
    summing to 1 for the radius r = R_i + t (R_o - R_i), and equally spaced angles theta
    with weights 2 pi / n. The radial rule with n points integrates r^k r dr exactly for
    k <= 2n - 2; the angular rule integrates trigonometric polynomials of degree < n
    exactly (the SVK integrand over a section is of degree 4 in (y, z)).
    """
    t, w = np.polynomial.legendre.leggauss(radial_points)
    theta = 2.0 * np.pi * np.arange(angular_points) / angular_points
    return 0.5 * (t + 1.0), 0.5 * w, theta, np.full(angular_points, 2.0 * np.pi / angular_points)


AVERAGE_SECOND_MOMENTS = ("mean_diameter", "arithmetic", "harmonic")


def average_second_moment(sections: list[CircularSection], rule: str) -> float:
    """I_ave [m^4] of a (stepped) robot of equal-length elements, for load units.

    ``mean_diameter``: I of the section with the mean outer and inner diameters;
    ``arithmetic``: the mean of the elements' I; ``harmonic``: 1 / mean(1 / I), the
    uniform I with the same end rotation under a tip moment.
    """
    inertias = np.array([s.second_moment for s in sections])
    if rule == "mean_diameter":
        return CircularSection(float(np.mean([s.outer_diameter for s in sections])),
                               float(np.mean([s.inner_diameter for s in sections]))
                               ).second_moment
    if rule == "arithmetic":
        return float(inertias.mean())
    if rule == "harmonic":
        return float(1.0 / np.mean(1.0 / inertias))
    raise ValueError(f"average_second_moment: choose one of "
                     f"{', '.join(AVERAGE_SECOND_MOMENTS)}, got {rule!r}")
