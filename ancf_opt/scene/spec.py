"""What a checked scene is: the records the reader (:mod:`.read`) produces and the
builder (:mod:`.build`) consumes. Every key, its unit and default: :mod:`.keys`."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..loads.routing import Cable
from ..contact.obstacles import Obstacle
from ..element.elastic import ElasticModel
from ..core.errors import BadInput
from ..statics.settings import ForwardSettings
from ..inverse import InverseSettings
from ..element.material import Material
from ..element.cross_section import CircularSection
from ..model.markers import Marker
from ..model.mesh import element_lengths, node_arc_positions
from ..targets.shape import TipTarget

LOAD_UNITS = ("1", "EI/L", "pi*EI/L", "EI/L^2", "EI_ave/L", "pi*EI_ave/L")
"""Units a load magnitude may be given in: EI is that of element 1 [N m^2], EI_ave uses
geometry.average_second_moment, L is the length."""

COORDINATE_NAMES = {"r": 0, "r_x": 3, "r_y": 6, "r_z": 9}
"""The 3-vectors of a node (Eq. 1) by name, with their first coordinate's offset."""

LOAD_KINDS = ("force", "moment", "gravity")
"""The kinds of a [[loads]] entry."""

LOAD_FRAMES = ("body", "structure", "section")
"""The frames of a load's direction: the base's body frame, the structure frame, or (a
force only) the deformed section's frame (t, n2, n3): a force that follows the section."""

ACTUATIONS = ("moments", "cables")
"""The choices of inverse.actuation."""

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
class Discs:
    """Rigid spacer discs on the backbone: arc positions (n_discs,) [m], increasing in
    (0, L], their radii (n_discs,) [m] (any size against the backbone's) and masses
    (n_discs,) [kg] (their weight enters gravity, at the centre line)."""

    positions: tuple[float, ...]
    radii: tuple[float, ...]
    masses: tuple[float, ...]

    def at(self, s: float) -> int | None:
        """Index of the disc at arc position s [m], if there is one."""
        for k, position in enumerate(self.positions):
            if abs(position - s) <= 1e-12 * max(abs(s), 1.0):
                return k
        return None


@dataclass(frozen=True)
class CableSpec:
    """One [[cables]] entry: the cable on the mesh (arc positions in m, angles in rad),
    its forward tension [N] (None in a cable-actuated inverse scene, or when commanded by
    length), whether the case parameter scales it, its tension limit [N] (pull-only:
    0 <= T <= max), its length command [m] (what the motor reels in; None when commanded
    by tension) and the tendon's EA [N] (inf: inextensible)."""

    cable: Cable
    tension: float | None
    scaled: bool
    max_tension: float
    displacement: float | None = None
    stiffness: float = math.inf

    @property
    def name(self) -> str:
        return self.cable.name


@dataclass(frozen=True)
class CaseSpec:
    """The [cases] table: a parameter name and the values it takes."""

    parameter: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class InverseSpec:
    """The [inverse] table: what actuates (``moments`` or ``cables``); for moments the
    actuated nodes (1-based), the unit moment axis (3,) of each node in ``frame`` and
    bounds per node [N m]; for cables bounds per cable [N] (0 and max_tension); the
    settings, and whether to run the paper's ISM alongside."""

    actuation: str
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
    cables: tuple[CableSpec, ...] = ()
    discs: Discs | None = None
    obstacles: tuple[Obstacle, ...] = ()
    nodes_at: tuple[float, ...] = ()
    """[m] arc positions where the mesh puts a node (:mod:`..model.mesh`)."""
    markers: tuple[Marker, ...] = ()
    youngs_moduli: tuple[float, ...] = ()
    """(n_elements,) [Pa] Young's modulus per element; empty: the material's everywhere."""

    @property
    def n_elements(self) -> int:
        return len(self.sections)

    @property
    def node_arc_positions(self) -> np.ndarray:
        """(n_elements + 1,) [m] reference arc position of every node."""
        return node_arc_positions(self.length, self.n_elements, self.nodes_at)

    @property
    def element_lengths(self) -> np.ndarray:
        """(n_elements,) [m] reference length of every element."""
        return element_lengths(self.length, self.n_elements, self.nodes_at)

    @property
    def element_moduli(self) -> np.ndarray:
        """(n_elements,) [Pa] Young's modulus of every element."""
        return np.array(self.youngs_moduli) if self.youngs_moduli else \
            np.full(self.n_elements, self.material.youngs_modulus)

    @property
    def loaded_cables(self) -> tuple[tuple[int, CableSpec], ...]:
        """(index, spec) of the cables that act in forward cases (by tension or by
        length), in the load vector's order."""
        return tuple((k, c) for k, c in enumerate(self.cables)
                     if c.tension is not None or c.displacement is not None)


@dataclass(frozen=True)
class LoadCase:
    """A named case: the parameter value, the load vector (3,) of every [[loads]] entry
    (n_loads, 3) [N, N m, m/s^2], the tension of every cable (n_cables,) [N] and the
    length commands."""

    name: str
    parameter: str
    value: float
    vectors: np.ndarray
    tensions: np.ndarray
    displacements: np.ndarray | None = None
    """(n_cables,) [m] what each cable's motor reels in, NaN for a cable commanded by
    tension (its tension is then in ``tensions``; a commanded cable's entry there is 0,
    the start of its solve); None when no cable is commanded by length."""
    piece_differences: int = 0
    """Entries of u after the tensions: the piece tension differences d_j of the cables
    with friction (zero here: the friction step finds them)."""

    @property
    def by_length(self) -> np.ndarray:
        """(n_cables,) bool: the cables commanded by length."""
        if self.displacements is None:
            return np.zeros(self.tensions.size, dtype=bool)
        return ~np.isnan(self.displacements)

    @property
    def loads(self) -> np.ndarray:
        """The model's load vector u: the vectors, the tensions, the piece tension
        differences (zeros)."""
        return np.concatenate([self.vectors.ravel(), self.tensions,
                               np.zeros(self.piece_differences)])
