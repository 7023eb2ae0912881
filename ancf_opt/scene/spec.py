"""What a checked scene is: the records the reader (:mod:`.read`) produces and the
builder (:mod:`.build`) consumes. Every key, its unit and default: :mod:`.keys`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..elastic import ElasticModel
from ..errors import BadInput
from ..settings import ForwardSettings
from ..inverse import InverseSettings
from ..material import Material
from ..cross_section import CircularSection
from ..target import TipTarget

LOAD_UNITS = ("1", "EI/L", "pi*EI/L", "EI/L^2", "EI_ave/L", "pi*EI_ave/L")
"""Units a load magnitude may be given in: EI is that of element 1 [N m^2], EI_ave uses
geometry.average_second_moment, L is the length."""

COORDINATE_NAMES = {"r": 0, "r_x": 3, "r_y": 6, "r_z": 9}

class SceneError(BadInput):
    """A scene file that cannot be used; the message names the key."""


@dataclass(frozen=True)
class LoadSpec:
    """One [[loads]] entry as written (node numbers 1-based, as in the paper)."""

    kind: str
    direction: tuple[float, float, float]
    magnitude: float
    unit: str
    frame: str
    node: int | None
    element: int | None
    xi: float
    y: float
    z: float
    scaled: bool
    name: str


@dataclass(frozen=True)
class CaseSpec:
    """The [cases] table: a parameter name and the values it takes."""

    parameter: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class InverseSpec:
    """The [inverse] table: actuated nodes (1-based), the unit moment axis (3,) of each
    node in ``frame``, bounds per node [N m], the settings, and whether to run the
    paper's ISM alongside."""

    nodes: tuple[int, ...]
    axes: tuple[tuple[float, float, float], ...]
    frame: str
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    settings: InverseSettings
    compare_ism: bool


@dataclass(frozen=True)
class Scene:
    """A checked scene; see the README for every key and its unit."""

    name: str
    material: Material
    length: float
    sections: tuple[CircularSection, ...]
    average_second_moment: str
    base_position: tuple[float, float, float]
    base_rotation: tuple[tuple[float, float, float], ...]
    clamped_nodes: tuple[int, ...]
    fixed_coordinates: tuple[tuple[int, str], ...]
    elastic: ElasticModel
    loads: tuple[LoadSpec, ...]
    cases: CaseSpec
    targets: tuple[TipTarget, ...]
    solver: ForwardSettings
    compile: bool
    planar: str = "auto"
    inverse: InverseSpec | None = None
    source: str = ""

    @property
    def n_elements(self) -> int:
        return len(self.sections)


@dataclass(frozen=True)
class LoadCase:
    """A named case: the parameter value and the load vector u (3 n_loads,)."""

    name: str
    parameter: str
    value: float
    loads: np.ndarray


