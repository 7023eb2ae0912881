"""Linear elastic (St. Venant-Kirchhoff) material constants (paper Eq. 16)."""
from __future__ import annotations

import math
from dataclasses import dataclass


YOUNGS_MODULUS_RANGE = (1.0, 1e13)
"""[Pa]: from the softest gels to well beyond steel; outside it numbers overflow."""

DENSITY_RANGE = (0.0, 1e5)
"""[kg/m^3]."""


@dataclass(frozen=True)
class Material:
    """Isotropic material: Young's modulus [Pa], Poisson's ratio [-], density [kg/m^3]."""

    youngs_modulus: float
    poissons_ratio: float
    density: float = 0.0

    def __post_init__(self) -> None:
        # The one check of each rule; scenes report these messages as they are.
        if not (math.isfinite(self.youngs_modulus)
                and YOUNGS_MODULUS_RANGE[0] <= self.youngs_modulus <= YOUNGS_MODULUS_RANGE[1]):
            raise ValueError(f"material.youngs_modulus: must lie in [{YOUNGS_MODULUS_RANGE[0]:g}, "
                             f"{YOUNGS_MODULUS_RANGE[1]:g}] Pa, got {self.youngs_modulus:g}")
        if not (math.isfinite(self.poissons_ratio) and -1.0 < self.poissons_ratio < 0.5):
            raise ValueError("material.poissons_ratio: must lie in (-1, 0.5), "
                             f"got {self.poissons_ratio}")
        if not (math.isfinite(self.density)
                and DENSITY_RANGE[0] <= self.density <= DENSITY_RANGE[1]):
            raise ValueError(f"material.density: must lie in [{DENSITY_RANGE[0]:g}, "
                             f"{DENSITY_RANGE[1]:g}] kg/m^3, got {self.density:g}")

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poissons_ratio))
