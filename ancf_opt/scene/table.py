"""Reading TOML tables: keys handed out once, types and ranges checked, every error
naming its key."""
from __future__ import annotations

import math
import typing
from functools import lru_cache
from typing import Any, Literal

from ..loads import unit_direction
from .spec import SceneError

LIMITS = {"geometry.length": (1e-4, 1e2, "m"),
          "geometry.outer_diameter": (1e-6, 10.0, "m"),
          "geometry.inner_diameter": (0.0, 10.0, "m"),
          "mesh.elements": (1, 1000, "")}
"""Accepted ranges [low, high] of the scene's physical numbers: beyond them the robot is
not a slender body of this toolkit's kind, or its numbers overflow in double precision
(a 1e300 m diameter, a 1e-300 m length). mesh.elements is capped so that a scene cannot
ask for gigabytes of compiled code."""

MAX_COORDINATE = 1e6
"""Largest position coordinate [m] of a base, tip target or via-point."""

MAX_LOAD = 1e12
"""Largest load vector component [N, N m, m/s^2] a scene may produce (loads beyond it
overflow the residual's squares)."""

class Table:
    """A TOML table that hands out keys once and complains about the ones left over."""

    read: list | None = None
    """When a list: every (key, default, kind) handed out is appended (the tests compare
    them with :mod:`.keys`, the scene reference's table)."""

    def __init__(self, data: Any, path: str):
        if not isinstance(data, dict):
            raise SceneError(f"{path}: expected a table")
        self.data, self.path, self.used = data, path, set()

    def _key(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def get(self, key: str, default: Any = ..., kind: str = "any") -> Any:
        self.used.add(key)
        if Table.read is not None:
            Table.read.append((self._key(key), default, kind))
        if key not in self.data:
            if default is ...:
                raise SceneError(f"{self._key(key)}: missing required key")
            return default
        return check_type(self.data[key], kind, self._key(key))

    def table(self, key: str, required: bool = False) -> "Table":
        self.used.add(key)
        if key not in self.data:
            if required:
                raise SceneError(f"{self._key(key)}: missing required table")
            return Table({}, self._key(key))
        return Table(self.data[key], self._key(key))

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise SceneError(f"{self._key(unknown[0])}: unknown key"
                             + (f" (also {', '.join(unknown[1:])})" if len(unknown) > 1 else ""))


def check_type(value: Any, kind: str, key: str) -> Any:
    if kind == "number":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{key}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise SceneError(f"{key}: must be finite, got {value!r}")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{key}: expected an integer, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise SceneError(f"{key}: expected a string, got {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise SceneError(f"{key}: expected true or false, got {value!r}")
        return value
    if kind == "point":
        point = check_type(value, "vector", key)
        if max(abs(v) for v in point) > MAX_COORDINATE:
            raise SceneError(f"{key}: coordinates beyond {MAX_COORDINATE:g} m, got {value!r}")
        return point
    if kind == "vector":
        if (not isinstance(value, list) or len(value) != 3
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
                or not all(math.isfinite(v) for v in value)):
            raise SceneError(f"{key}: expected three finite numbers, got {value!r}")
        return tuple(float(v) for v in value)
    return value


def in_range(value: float, key: str) -> float:
    """value within LIMITS[key], else SceneError naming the key and the range."""
    low, high, unit = LIMITS[key]
    if not low <= value <= high:
        raise SceneError(f"{key}: must lie in [{low:g}, {high:g}] {unit}".rstrip()
                         + f", got {value:g}")
    return value


def check_direction(value: Any, key: str) -> tuple[float, float, float]:
    """A direction of any finite size as the unit vector along it."""
    vector = check_type(value, "vector", key)
    try:
        return tuple(unit_direction(vector).tolist())
    except ValueError as err:
        raise SceneError(f"{key}: {err}") from None


def per_element(value: Any, n: int, key: str) -> list[float]:
    """A number for every element, or a list repeated along the mesh as a pattern."""
    if isinstance(value, list):
        values = [check_type(v, "number", f"{key}[{i}]") for i, v in enumerate(value)]
        if not values or n % len(values):
            raise SceneError(f"{key}: a list is a pattern repeated along the mesh, so its "
                             f"length ({len(values)}) must divide mesh.elements ({n})")
        return values * (n // len(values))
    return [check_type(value, "number", key)] * n


def node_number(raw: Any, key: str, first: int, last: int) -> int:
    """A node number in first..last, or the tip (``"tip"`` = last)."""
    if raw == "tip":
        return last
    if not isinstance(raw, int) or isinstance(raw, bool):
        raise SceneError(f"{key}: expected a node number or 'tip', got {raw!r}")
    if not first <= raw <= last:
        raise SceneError(f"{key}: node {raw} does not exist (nodes {first}..{last})")
    return raw




@lru_cache(maxsize=None)
def setting_kinds(settings: type) -> dict[str, str]:
    """The TOML kind ("number", "int", "bool", "str") of every field of a settings
    dataclass, from its resolved type: one map for the reader and the reference, and a
    TypeError for a field type it does not know (a new setting must say how it is read)."""
    kinds = {}
    for name, hint in typing.get_type_hints(settings).items():
        if hint is float:
            kinds[name] = "number"
        elif hint is bool:
            kinds[name] = "bool"
        elif hint is int:
            kinds[name] = "int"
        elif hint is str or (typing.get_origin(hint) is Literal
                             and all(isinstance(a, str) for a in typing.get_args(hint))):
            kinds[name] = "str"
        elif not name.startswith("_") and typing.get_origin(hint) is not typing.ClassVar:
            raise TypeError(f"{settings.__name__}.{name}: no scene kind for {hint!r}")
    return kinds
