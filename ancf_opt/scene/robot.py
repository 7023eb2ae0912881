"""Reading the robot itself: material, sections, base, boundary conditions, elastic
model."""
from __future__ import annotations

import numpy as np

from ..element.cross_section import CircularSection
from ..element.elastic import ELASTIC_MODELS, ElasticModel
from ..element.material import Material
from ..model.markers import Marker
from .spec import COORDINATE_NAMES, Discs, SceneError
from .table import Table, check_type, in_range, per_element

def read_material(t: Table, n: int) -> tuple[Material, tuple[float, ...]]:
    """The material, and Young's modulus per element [Pa] when it is given as a list
    (one per element, or a pattern repeated along the mesh; else empty: the material's
    one value everywhere). The material holds element 1's modulus."""
    raw = t.get("youngs_modulus")
    moduli = tuple(per_element(raw, n, "material.youngs_modulus")) \
        if isinstance(raw, list) else ()
    try:
        material = Material(youngs_modulus=moduli[0] if moduli else raw,
                            poissons_ratio=t.get("poissons_ratio"),
                            density=t.get("density"))
        for value in moduli:
            Material(youngs_modulus=value, poissons_ratio=material.poissons_ratio)
    except ValueError as err:
        raise SceneError(str(err)) from None
    except TypeError:
        raise SceneError(f"material.youngs_modulus: expected a number or a list of numbers "
                         f"[Pa], got {raw!r}") from None
    t.finish()
    return material, moduli


def read_sections(t: Table, n: int) -> tuple[float, tuple[CircularSection, ...], str]:
    length = t.get("length")
    outer = [in_range(v, "geometry.outer_diameter")
             for v in per_element(t.get("outer_diameter"), n, "geometry.outer_diameter")]
    inner = [in_range(v, "geometry.inner_diameter")
             for v in per_element(t.get("inner_diameter"), n, "geometry.inner_diameter")]
    average = t.get("average_second_moment")
    t.finish()
    sections = []
    for j, (do, di) in enumerate(zip(outer, inner)):
        try:
            sections.append(CircularSection(do, di))
        except ValueError as err:
            raise SceneError(f"geometry (element {j + 1}): {err}") from None
    return length, tuple(sections), average


def read_base(t: Table):
    position = t.get("position")
    rotation = read_rotation(t.get("rotation"), "base.rotation")
    t.finish()
    return position, rotation


def read_rotation(value, key: str) -> tuple[tuple[float, float, float], ...]:
    """A 3 x 3 rotation matrix (rows) given as lists; SceneError naming ``key``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SceneError(f"{key}: expected a 3 x 3 matrix of numbers") from None
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise SceneError(f"{key}: expected a 3 x 3 matrix of numbers")
    # Entries beyond 1 cannot be a rotation's (and would overflow the products below).
    if np.max(np.abs(a)) > 1.0 + 1e-9 or not (
            np.allclose(a.T @ a, np.eye(3), atol=1e-9) and np.linalg.det(a) > 0):
        raise SceneError(f"{key}: must be a rotation (orthonormal, det = +1); its columns "
                         f"are the {'body' if key == 'base.rotation' else 'box'} axes in the "
                         f"structure frame" + (" (A_o, Eq. 2)" if key == "base.rotation" else ""))
    return tuple(tuple(row) for row in a.tolist())


def read_boundary(t: Table, n_nodes: int):
    clamped = t.get("clamp")
    if not isinstance(clamped, list) or not all(isinstance(k, int) and not isinstance(k, bool)
                                                for k in clamped):
        raise SceneError("boundary.clamp: expected a list of node numbers")
    fixed = []
    for i, ft in enumerate(t.entries("fix")):
        node = ft.get("node")
        names = ft.get("coordinates")
        ft.finish()
        if not isinstance(names, list) or not names:
            raise SceneError(f"boundary.fix[{i}].coordinates: expected a list such as "
                             f"['r', 'r_x']")
        for name in names:
            if name not in COORDINATE_NAMES:
                raise SceneError(f"boundary.fix[{i}].coordinates: unknown {name!r}; use "
                                 f"{', '.join(COORDINATE_NAMES)}")
            fixed.append((node, name))
    t.finish()
    for node in list(clamped) + [nd for nd, _ in fixed]:
        if not 1 <= node <= n_nodes:
            raise SceneError(f"boundary: node {node} does not exist (nodes 1..{n_nodes})")
    if not clamped and not fixed:
        raise SceneError("boundary: nothing is fixed, the robot would float freely")
    return tuple(clamped), tuple(fixed)


def read_elastic(t: Table) -> ElasticModel:
    try:
        model = _elastic_model(t)
    except ValueError as err:   # a model's own range checks name their elastic.* key
        raise SceneError(str(err)) from None
    t.finish()
    return model


def _elastic_model(t: Table) -> ElasticModel:
    """The model elastic.model names, from the keys given (its fields' defaults for the
    rest)."""
    model = ELASTIC_MODELS[t.get("model")]
    return model(**t.given(model))


def read_nodes_at(nodes_at: list, length: float, n_elements: int) -> tuple[float, ...]:
    """mesh.nodes_at [m], checked: numbers increasing inside (0, length), fewer than the
    elements (:mod:`..model.mesh`)."""
    if not isinstance(nodes_at, list):
        raise SceneError(f"mesh.nodes_at: expected a list of arc positions [m], got "
                         f"{nodes_at!r}")
    values = [check_type(v, "number", f"mesh.nodes_at[{i}]") for i, v in enumerate(nodes_at)]
    for i, (a, b) in enumerate(zip([0.0] + values, values + [length])):
        if not b > a:
            where = f"mesh.nodes_at[{i}]" if i < len(values) else f"mesh.nodes_at[{i - 1}]"
            raise SceneError(f"{where}: arc positions must increase strictly inside (0, "
                             f"{length:g}) m (geometry.length), each once")
    if n_elements < len(values) + 1:
        raise SceneError(f"mesh.elements: {n_elements} elements cannot put a node at each of "
                         f"the {len(values)} mesh.nodes_at (at least {len(values) + 1} needed)")
    return tuple(values)


def read_discs(t: Table, nodes: np.ndarray) -> Discs:
    """The [discs] table: positions at every node but the clamp's, or listed, each once;
    a radius and a mass for all or one per disc. ``nodes`` (n_nodes,) [m]: the mesh."""
    at = t.get("at")
    length = float(nodes[-1])
    if at == "nodes":
        positions = tuple(float(s) for s in nodes[1:])
    elif isinstance(at, list) and at:
        positions = tuple(check_type(v, "number", f"discs.at[{i}]") for i, v in enumerate(at))
        for i, (a, b) in enumerate(zip(positions, positions[1:])):
            if not b > a:
                raise SceneError(f"discs.at[{i + 1}]: {b:g} m is not beyond discs.at[{i}] = "
                                 f"{a:g} m; discs sit at increasing arc positions, each once")
        if not 0 < positions[0] or positions[-1] > length * (1 + 1e-12):
            raise SceneError(f"discs.at: arc positions must lie in (0, {length:g}] m (the "
                             f"robot's length)")
    else:
        raise SceneError(f"discs.at: expected \"nodes\" or a list of arc positions [m], got "
                         f"{at!r}")
    radii = _per_disc(t.get("radius"), len(positions), "discs.radius")
    masses = _per_disc(t.get("mass"), len(positions), "discs.mass")
    t.finish()
    return Discs(positions, radii, masses)


def _per_disc(value, count: int, key: str) -> tuple[float, ...]:
    """One number for every disc, or a list of one per disc, each within the key's range."""
    if isinstance(value, list):
        if len(value) != count:
            raise SceneError(f"{key}: give one number for all discs or one per disc "
                             f"({count}), got {len(value)}")
        return tuple(in_range(check_type(v, "number", f"{key}[{i}]"), key)
                     for i, v in enumerate(value))
    return (in_range(check_type(value, "number", key), key),) * count


def read_markers(tables: list[Table], length: float) -> tuple[Marker, ...]:
    """The [[markers]]: points fixed to a section at an arc position, offset in its
    frame; names unique."""
    markers = []
    for i, t in enumerate(tables):
        key = f"markers[{i}]"
        name = t.get("name", f"marker {i + 1}")
        at = t.get("at")
        arc = length if at == "tip" else check_type(at, "number", f"{key}.at")
        if not 0.0 <= arc <= length * (1 + 1e-12):
            raise SceneError(f"{key}.at: {arc:g} m is not on the robot [0, {length:g}] m "
                             f"(geometry.length)")
        if name in [m.name for m in markers]:
            raise SceneError(f"{key}.name: {name!r} is also another marker's name; results "
                             f"list markers by name")
        markers.append(Marker(name, min(arc, length), t.get("offset")))
        t.finish()
    return tuple(markers)
