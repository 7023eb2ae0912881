"""Recorded rows: the motors' commands and the measured marker positions, read from a
CSV file whose every column is named in the [calibration] table."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import BadInput


@dataclass(frozen=True)
class Columns:
    """How a CSV file's columns map to the scene: ``commands`` (column, cable index)
    with ``command_scale`` [m or N per CSV unit]; ``markers`` (marker index, the three
    columns x, y, z) with ``position_scale`` [m per CSV unit]; ``pattern`` the column
    naming each row's motion pattern ("" for none); ``ignored`` columns read by no one
    (a timestamp)."""

    commands: tuple[tuple[str, int], ...]
    command_scale: float
    markers: tuple[tuple[int, tuple[str, str, str]], ...]
    position_scale: float
    pattern: str = ""
    ignored: tuple[str, ...] = ()


@dataclass(frozen=True)
class Measurements:
    """Rows of one split: ``commands`` (n_rows, n_cables) [m reeled in, or N], NaN for
    a cable no column commands; ``positions`` (n_rows, n_markers, 3) [m] in the tracker's
    frame, NaN for a marker not measured; ``patterns`` (n_rows,) each row's motion
    pattern (rows of one pattern are consecutive: each warm-starts the next); ``source``
    the file."""

    commands: np.ndarray
    positions: np.ndarray
    patterns: tuple[str, ...]
    source: str

    @property
    def n_rows(self) -> int:
        return self.commands.shape[0]

    def rows(self, keep: np.ndarray) -> "Measurements":
        """The rows ``keep`` (indices or a mask) only."""
        keep = np.arange(self.n_rows)[keep]
        return Measurements(self.commands[keep], self.positions[keep],
                            tuple(self.patterns[k] for k in keep), self.source)


def read_measurements(path: Path, columns: Columns, n_cables: int, n_markers: int,
                      key: str) -> Measurements:
    """The rows of the CSV file at ``path``; BadInput naming ``key`` and the column or
    row for a missing file, a column no key names (or a named one missing), a value that
    is not a finite number."""
    try:
        with open(path, newline="") as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            table = [row for row in reader if row]
    except OSError as err:
        raise BadInput(f"{key}: cannot read {path}: {err.strerror or err}") from None
    if not header:
        raise BadInput(f"{key}: {path} is empty (no header row)")
    named = [c for c, _ in columns.commands] + [c for _, xyz in columns.markers for c in xyz] \
        + ([columns.pattern] if columns.pattern else []) + list(columns.ignored)
    for name in header:
        if name not in named:
            raise BadInput(f"{key}: {path}: column {name!r} names no cable, marker, pattern "
                           f"or ignored column (calibration.commands, calibration.markers, "
                           f"calibration.pattern_column, calibration.ignore_columns)")
    for name in named:
        if name not in header:
            raise BadInput(f"{key}: {path}: no column {name!r}")
    where = {name: header.index(name) for name in header}
    if not table:
        raise BadInput(f"{key}: {path} has no rows")

    def number(row: list[str], name: str, k: int) -> float:
        text = row[where[name]] if where[name] < len(row) else ""
        try:
            value = float(text)
        except ValueError:
            raise BadInput(f"{key}: {path}: row {k + 2}, column {name!r}: {text!r} is not a "
                           f"number") from None
        if not math.isfinite(value):
            raise BadInput(f"{key}: {path}: row {k + 2}, column {name!r}: {text!r} is not "
                           f"finite")
        return value

    commands = np.full((len(table), n_cables), np.nan)
    positions = np.full((len(table), n_markers, 3), np.nan)
    for k, row in enumerate(table):
        for name, cable in columns.commands:
            commands[k, cable] = number(row, name, k) * columns.command_scale
        for marker, xyz in columns.markers:
            positions[k, marker] = [number(row, c, k) * columns.position_scale for c in xyz]
    patterns = tuple(row[where[columns.pattern]] if columns.pattern else "" for row in table)
    return Measurements(commands, positions, patterns, str(path))
