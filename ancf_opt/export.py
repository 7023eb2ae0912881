"""Deformed shapes for ParaView: the centre lines as VTK polylines (via meshio)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import centre_line_points


def write_shapes_vtk(shapes: list[tuple[str, np.ndarray]], lengths: np.ndarray,
                     path: Path) -> None:
    """One VTK unstructured grid (``.vtu``) with a polyline per shape: the centre line of
    nodal coordinates e (12 n_nodes,) [m, -] sampled 8 times per element of ``lengths``
    (n_elements,) [m]. Cell data ``shape`` numbers the shapes in order; point data
    ``arc_position`` [m] is the reference arc length, so ParaView can colour along the
    robot and threshold one shape."""
    import meshio
    points, lines, shape_index, arc = [], [], [], []
    reference_arc = None
    for k, (_, e) in enumerate(shapes):
        curve = centre_line_points(e, lengths)
        if reference_arc is None:
            reference_arc = np.linspace(0.0, float(np.sum(lengths)), len(curve))
        start = len(points)
        points.extend(curve)
        arc.extend(reference_arc)
        lines.extend([start + i, start + i + 1] for i in range(len(curve) - 1))
        shape_index.extend([k] * (len(curve) - 1))
    mesh = meshio.Mesh(np.array(points), [("line", np.array(lines))],
                       point_data={"arc_position": np.array(arc)},
                       cell_data={"shape": [np.array(shape_index)]},
                       field_data={name: np.array([k, 1]) for k, (name, _) in enumerate(shapes)})
    meshio.write(path, mesh, file_format="vtu")
