"""Linear elastic (St. Venant-Kirchhoff) material constants (paper Eq. 16)."""
from __future__ import annotations

from dataclasses import dataclass

from ..core.options import Range


YOUNGS_MODULUS_RANGE = Range(1.0, 1e13)
"""[Pa]: from the softest gels to well beyond steel; outside it numbers overflow."""

POISSONS_RATIO_RANGE = Range(-1.0, 0.5, low_closed=False, high_closed=False)
"""[-]: the bounds of a stable isotropic material."""

DENSITY_RANGE = Range(0.0, 1e5)
"""[kg/m^3]."""


@dataclass(frozen=True)
class Material:
    """Isotropic material: Young's modulus [Pa], Poisson's ratio [-], density [kg/m^3]."""

    youngs_modulus: float
    poissons_ratio: float
    density: float = 0.0

    def __post_init__(self) -> None:
        # The one check of each rule; scenes report these messages as they are.
        for name, accepted, unit in (("youngs_modulus", YOUNGS_MODULUS_RANGE, " Pa"),
                                     ("poissons_ratio", POISSONS_RATIO_RANGE, ""),
                                     ("density", DENSITY_RANGE, " kg/m^3")):
            value = getattr(self, name)
            if not accepted.holds(value):
                raise ValueError(f"material.{name}: must {accepted.requirement}{unit}, "
                                 f"got {value:g}")

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poissons_ratio))
