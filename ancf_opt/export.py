"""Deformed shapes for ParaView: the centre lines as VTK polylines (via meshio)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import centre_line_points


def write_shapes_vtk(shapes: list[tuple[str, np.ndarray]], lengths: np.ndarray,
                     path: Path, rims: list[list[np.ndarray]] | None = None) -> None:
    """One VTK unstructured grid (``.vtu``) with a polyline per shape: the centre line of
    nodal coordinates e (12 n_nodes,) [m, -] sampled 8 times per element of ``lengths``
    (n_elements,) [m], and per shape the closed rims (points, 3) [m] of its spacer discs
    (``rims``, one list per shape). Cell data ``shape`` numbers the shapes in order and
    ``part`` tells the centre line (0) from a disc rim (1); point data ``arc_position``
    [m] is the reference arc length (a rim's: its disc's), so ParaView can colour along
    the robot and threshold one shape."""
    import meshio
    points, lines, shape_index, part, arc = [], [], [], [], []
    total = float(np.sum(lengths))
    for k, (_, e) in enumerate(shapes):
        curve = centre_line_points(e, lengths)
        pieces = [(curve, np.linspace(0.0, total, len(curve)), 0)]
        for ring in (rims[k] if rims is not None else []):
            nearest = np.linalg.norm(curve - ring.mean(axis=0), axis=1).argmin()
            pieces.append((ring, np.full(len(ring), pieces[0][1][nearest]), 1))
        for polyline, arc_positions, kind in pieces:
            start = len(points)
            points.extend(polyline)
            arc.extend(arc_positions)
            lines.extend([start + i, start + i + 1] for i in range(len(polyline) - 1))
            shape_index.extend([k] * (len(polyline) - 1))
            part.extend([kind] * (len(polyline) - 1))
    mesh = meshio.Mesh(np.array(points), [("line", np.array(lines))],
                       point_data={"arc_position": np.array(arc)},
                       cell_data={"shape": [np.array(shape_index)], "part": [np.array(part)]},
                       field_data={name: np.array([k, 1]) for k, (name, _) in enumerate(shapes)})
    meshio.write(path, mesh, file_format="vtu")
