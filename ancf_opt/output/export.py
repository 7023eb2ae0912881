"""Deformed shapes for ParaView: the centre lines as VTK polylines (via meshio)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import centre_line_points


def write_shapes_vtk(shapes: list[tuple[str, np.ndarray]], lengths: np.ndarray,
                     path: Path, rims: list[list[np.ndarray]] | None = None,
                     obstacles: tuple = (), contacts: list | None = None) -> None:
    """One VTK unstructured grid (``.vtu``) with a polyline per shape: the centre line of
    nodal coordinates e (12 n_nodes,) [m, -] sampled 8 times per element of ``lengths``
    (n_elements,) [m], and per shape the closed rims (points, 3) [m] of its spacer discs
    (``rims``, one list per shape); the obstacles' surfaces as triangles and, per shape,
    its contact points (``contacts``: a :class:`.contact.ContactState` or None per
    shape) as vertices. Cell data ``shape`` numbers the shapes in order (-1 for an
    obstacle) and ``part`` tells the centre line (0) from a disc rim (1), an obstacle
    (2) and a contact point (3); point data ``arc_position`` [m] is the reference arc
    length (a rim's: its disc's; an obstacle's: -1) and ``contact_force`` (3,) [N] the
    contact force at a contact point (0 elsewhere), so ParaView can colour along the
    robot, threshold one shape and draw the forces as glyphs."""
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
    forces = [np.zeros(3)] * len(points)
    triangles, triangle_part, vertices, vertex_shape = [], [], [], []
    robot = np.array(points)
    for obstacle in obstacles:
        surface = obstacle.surface(robot.mean(axis=0), 1.2 * total)
        triangles.extend(surface.triangles + len(points))
        points.extend(surface.points)
        arc.extend([-1.0] * len(surface.points))
        forces.extend([np.zeros(3)] * len(surface.points))
        triangle_part.extend([2] * len(surface.triangles))
    for k, contact in enumerate(contacts or []):
        if contact is None:
            continue
        for c, o in zip(*np.nonzero(contact.active)):
            vertices.append([len(points)])
            vertex_shape.append(k)
            points.append(contact.positions[c])
            arc.append(float(contact.points.arc[c]))
            forces.append(contact.forces[c, o] * contact.normals[c, o])
    cells = [("line", np.array(lines))]
    shape_data, part_data = [np.array(shape_index)], [np.array(part)]
    if triangles:
        cells.append(("triangle", np.array(triangles)))
        shape_data.append(np.full(len(triangles), -1))
        part_data.append(np.array(triangle_part))
    if vertices:
        cells.append(("vertex", np.array(vertices)))
        shape_data.append(np.array(vertex_shape))
        part_data.append(np.full(len(vertices), 3))
    mesh = meshio.Mesh(np.array(points), cells,
                       point_data={"arc_position": np.array(arc),
                                   "contact_force": np.array(forces)},
                       cell_data={"shape": shape_data, "part": part_data},
                       field_data={name: np.array([k, 1]) for k, (name, _) in enumerate(shapes)})
    meshio.write(path, mesh, file_format="vtu")
