"""Reading the robot itself: material, sections, base, boundary conditions, elastic
model."""
from __future__ import annotations

import numpy as np

from ..cross_section import AVERAGE_SECOND_MOMENTS, CircularSection
from ..elastic import LOCKING_REMEDIES, ContinuumModel, ElasticModel, StructuralModel
from ..loads import MOMENT_FRAMES
from ..material import Material
from .spec import COORDINATE_NAMES, SceneError
from .table import Table, in_range, per_element

def read_material(t: Table) -> Material:
    try:
        material = Material(youngs_modulus=t.get("youngs_modulus", kind="number"),
                            poissons_ratio=t.get("poissons_ratio", kind="number"),
                            density=t.get("density", 0.0, kind="number"))
    except ValueError as err:
        raise SceneError(str(err)) from None
    t.finish()
    return material


def read_sections(t: Table, n: int) -> tuple[float, tuple[CircularSection, ...], str]:
    length = in_range(t.get("length", kind="number"), "geometry.length")
    outer = [in_range(v, "geometry.outer_diameter")
             for v in per_element(t.get("outer_diameter"), n, "geometry.outer_diameter")]
    inner = [in_range(v, "geometry.inner_diameter")
             for v in per_element(t.get("inner_diameter", 0.0), n, "geometry.inner_diameter")]
    average = t.get("average_second_moment", "mean_diameter", kind="str")
    if average not in AVERAGE_SECOND_MOMENTS:
        raise SceneError(f"geometry.average_second_moment: unknown {average!r}; choose one "
                         f"of {', '.join(AVERAGE_SECOND_MOMENTS)}")
    t.finish()
    sections = []
    for j, (do, di) in enumerate(zip(outer, inner)):
        try:
            sections.append(CircularSection(do, di))
        except ValueError as err:
            raise SceneError(f"geometry (element {j + 1}): {err}") from None
    return length, tuple(sections), average


def read_base(t: Table):
    position = t.get("position", (0.0, 0.0, 0.0), kind="point")
    rotation = t.get("rotation", [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
    t.finish()
    try:
        a = np.array(rotation, dtype=float)
    except (TypeError, ValueError):
        raise SceneError("base.rotation: expected a 3 x 3 matrix of numbers") from None
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise SceneError("base.rotation: expected a 3 x 3 matrix of numbers")
    # Entries beyond 1 cannot be a rotation's (and would overflow the products below).
    if np.max(np.abs(a)) > 1.0 + 1e-9 or not (
            np.allclose(a.T @ a, np.eye(3), atol=1e-9) and np.linalg.det(a) > 0):
        raise SceneError("base.rotation: must be a rotation (orthonormal, det = +1); its "
                         "columns are the body axes in the structure frame (A_o, Eq. 2)")
    return position, tuple(tuple(row) for row in a.tolist())


def read_boundary(t: Table, n_nodes: int):
    clamped = t.get("clamp", [1])
    if not isinstance(clamped, list) or not all(isinstance(k, int) and not isinstance(k, bool)
                                                for k in clamped):
        raise SceneError("boundary.clamp: expected a list of node numbers")
    fixed = []
    for i, entry in enumerate(t.get("fix", [])):
        ft = Table(entry, f"boundary.fix[{i}]")
        node = ft.get("node", kind="int")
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
    kind = t.get("model", "structural", kind="str")
    if kind == "structural":
        model = StructuralModel(axial_points=t.get("axial_points", 3, kind="int"),
                                penalty_factor=t.get("penalty_factor", 1e3, kind="number"))
    elif kind == "continuum":
        remedy = t.get("locking_remedy", "fibre_stretch", kind="str")
        if remedy not in LOCKING_REMEDIES:
            raise SceneError(f"elastic.locking_remedy: unknown {remedy!r}; choose one of "
                             f"{', '.join(LOCKING_REMEDIES)}")
        frame = t.get("moment_frame", "section", kind="str")
        if frame not in MOMENT_FRAMES:
            raise SceneError(f"elastic.moment_frame: unknown {frame!r}; choose one of "
                             f"{', '.join(MOMENT_FRAMES)}")
        model = ContinuumModel(locking_remedy=remedy,
                               axial_points=t.get("axial_points", 5, kind="int"),
                               radial_points=t.get("radial_points", 3, kind="int"),
                               angular_points=t.get("angular_points", 5, kind="int"),
                               moment_frame=frame,
                               in_plane_points=t.get("in_plane_points", None, kind="int"))
    else:
        raise SceneError(f"elastic.model: unknown {kind!r}; choose structural or continuum")
    return model


