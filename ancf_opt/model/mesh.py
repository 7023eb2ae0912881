"""Where the nodes of a mesh sit along the robot: equal elements, or elements graded so
that nodes fall on given arc positions (segment ends, cable terminations, discs).

A cable's termination and a segment's end are where the bending moment jumps; an ANCF
element interpolates its moment continuously, so a jump inside an element costs accuracy
the mesh can avoid by putting a node there."""
from __future__ import annotations

import numpy as np


def _stretches(length: float, elements: int,
               nodes_at: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(breaks (m + 1,) [m], element counts (m,)) of the m stretches between the ends and
    ``nodes_at``."""
    breaks = np.concatenate([[0.0], np.asarray(nodes_at, dtype=float), [length]])
    if np.any(np.diff(breaks) <= 0):
        raise ValueError(f"nodes_at: arc positions must increase strictly inside (0, "
                         f"{length:g}) m")
    stretches = np.diff(breaks)
    if elements < stretches.size:
        raise ValueError(f"elements: {elements} elements cannot place a node at each of "
                         f"the {stretches.size - 1} arc positions (at least "
                         f"{stretches.size} needed)")
    counts = np.ones(stretches.size, dtype=int)
    for _ in range(elements - stretches.size):
        # Ties go to the first stretch, so equal stretches share the elements alike.
        counts[int(np.argmax(stretches / counts))] += 1
    return breaks, counts


def node_arc_positions(length: float, elements: int,
                       nodes_at: tuple[float, ...] = ()) -> np.ndarray:
    """(elements + 1,) [m] reference arc position of every node, from 0 to ``length`` [m].

    ``nodes_at`` [m]: arc positions strictly inside (0, length), increasing, where a node
    must sit. They cut the robot into stretches; each stretch gets at least one element,
    and each further element goes to the stretch whose elements are then the longest, so
    the longest element is as short as ``elements`` allows; inside a stretch the elements
    are equal. Without ``nodes_at``, ``elements`` equal elements. ValueError when there
    are fewer elements than stretches."""
    breaks, counts = _stretches(length, elements, nodes_at)
    pieces = [np.linspace(a, b, k + 1)[:-1] for a, b, k in zip(breaks, breaks[1:], counts)]
    return np.concatenate(pieces + [[length]])


def element_lengths(length: float, elements: int,
                    nodes_at: tuple[float, ...] = ()) -> np.ndarray:
    """(elements,) [m] reference length of every element of :func:`node_arc_positions`'
    mesh: a stretch's length over its element count (for equal elements exactly L / n,
    not a difference of node positions)."""
    breaks, counts = _stretches(length, elements, nodes_at)
    return np.repeat(np.diff(breaks) / counts, counts)


def node_at(arc_positions: np.ndarray, s: float, tolerance: float = 1e-9) -> int | None:
    """The 0-based node at arc position ``s`` [m] (within ``tolerance`` x L), if any."""
    k = int(np.argmin(np.abs(arc_positions - s)))
    return k if abs(arc_positions[k] - s) <= tolerance * arc_positions[-1] else None
