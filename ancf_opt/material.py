"""Linear elastic (St. Venant-Kirchhoff) material constants (paper Eq. 16)."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Material:
    """Isotropic material: Young's modulus [Pa], Poisson's ratio [-], density [kg/m^3]."""

    youngs_modulus: float
    poissons_ratio: float
    density: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.youngs_modulus) and self.youngs_modulus > 0):
            raise ValueError(f"material.youngs_modulus: must be > 0 Pa, got {self.youngs_modulus}")
        if not (math.isfinite(self.poissons_ratio) and -1.0 < self.poissons_ratio < 0.5):
            raise ValueError("material.poissons_ratio: must lie in (-1, 0.5), "
                             f"got {self.poissons_ratio}")
        if not (math.isfinite(self.density) and self.density >= 0):
            raise ValueError(f"material.density: must be >= 0 kg/m^3, got {self.density}")

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poissons_ratio))
