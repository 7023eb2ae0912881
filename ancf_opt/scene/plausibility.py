"""Unit slips a scene's values suggest (issue 34, the first hour): a Young's modulus given
in GPa, a diameter in mm, a disc mass in g, a disc inside the backbone. Each is a
physical value, so it is a warning naming the key and the likely slip, not a refusal."""
from __future__ import annotations

from .spec import Scene

SOFTEST_SOLID = 1e4
"""[Pa] Below any solid a robot is made of (a soft silicone is about 1e5 Pa)."""

STOUTEST_ROD = 0.25
"""The largest outer diameter, as a fraction of the length, of a rod the model is for."""

HEAVIEST_DISC = 0.5
"""[kg] A spacer disc of a continuum robot weighs grams: one of half a kilogram or more is
more likely grams given as kilograms (a ratio to the backbone's weight would flag real
robots: thirty 0.3 g discs on a 1 g NiTi wire)."""


def unit_slips(scene: Scene) -> list[str]:
    """One line per value that looks like a slip of units, naming its key."""
    slips = []
    modulus = scene.material.youngs_modulus
    if modulus < SOFTEST_SOLID:
        slips.append(f"material.youngs_modulus: {modulus:g} Pa is below any solid's (a soft "
                     f"silicone is about 1e5 Pa); GPa meant ({modulus:g}e9 Pa) or MPa "
                     f"({modulus:g}e6 Pa)?")
    diameter = 2.0 * max(section.outer_radius for section in scene.sections)
    if diameter > STOUTEST_ROD * scene.length:
        slips.append(f"geometry.outer_diameter: {diameter:g} m is {diameter / scene.length:.2g} "
                     f"of the robot's length ({scene.length:g} m), not a slender rod; mm "
                     f"meant ({diameter * 1e-3:g} m)?")
    discs = scene.discs
    if discs is not None:
        if max(discs.masses) >= HEAVIEST_DISC:
            slips.append(f"discs.mass: {max(discs.masses):g} kg for one spacer disc; g meant "
                         f"(then {max(discs.masses) * 1e-3:g} kg)?")
        outer = min(section.outer_radius for section in scene.sections)
        if min(discs.radii) <= outer:
            slips.append(f"discs.radius: {min(discs.radii):g} m is not wider than the backbone "
                         f"(outer radius {outer:g} m); spacer discs are, and a disc inside it "
                         f"is never touched")
    return slips
