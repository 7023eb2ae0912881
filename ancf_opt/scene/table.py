"""Reading TOML tables: keys handed out once, types and ranges checked, every error
naming its key."""
from __future__ import annotations

import copy
import difflib
import math
from dataclasses import fields
from typing import Any

from ..loads import unit_direction
from ..core.options import Range
from .keys import REQUIRED, Described, Key, key_named, siblings
from .spec import SceneError

MAX_COORDINATE = 1e6
"""Largest position coordinate [m] of a base, tip target or via-point."""

MAX_LOAD = 1e12
"""Largest load vector component [N, N m, m/s^2] a scene may produce (loads beyond it
overflow the residual's squares)."""

class Table:
    """A TOML table that hands out its documented keys (:mod:`.keys`) once, checked, and
    complains about the ones left over."""

    read: list | None = None
    """When a list: the path of every key handed out is appended (the tests check that
    every documented key is read)."""

    def __init__(self, data: Any, path: str):
        if not isinstance(data, dict):
            raise SceneError(f"{path}: expected a table")
        self.data, self.path, self.used = data, path, set()

    def _key(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def get(self, key: str, default: Any = ...) -> Any:
        """The value of a documented key (:mod:`.keys`), checked for its type, range and
        choices; its default from the table. ``default`` is given only for a key whose
        default depends on other keys (:class:`.keys.Described`); without it, such a key
        is required."""
        self.used.add(key)
        spec = key_named(self._key(key))
        described = isinstance(spec.default, Described)
        if default is not ... and not described:
            raise TypeError(f"{spec.name}: its default is in scene/keys.py, not the reader")
        if Table.read is not None:
            Table.read.append(self._key(key))
        if key not in self.data:
            if default is ... and (described or spec.default is REQUIRED):
                near = [k for k in self._unknown() if difflib.get_close_matches(k, [key])]
                raise SceneError(f"{self._key(key)}: missing required key" + (
                    f" ({self._key(near[0])} is not a key: misspelt?)" if near else ""))
            return default if described else \
                check_type(copy.deepcopy(spec.default), spec.check, spec.name)
        return accepted(check_type(self.data[key], spec.check, self._key(key)), spec,
                        self._key(key))

    def given(self, settings: type) -> dict[str, Any]:
        """The fields of a settings dataclass that this table gives, checked: the keyword
        arguments to make it from (its own defaults for the rest)."""
        return {f.name: self.get(f.name) for f in fields(settings) if f.name in self.data}

    def entries(self, key: str) -> list["Table"]:
        """The tables of an array of tables (``[[loads]]``), none when it is absent."""
        self.used.add(key)
        raw = self.data.get(key, [])
        if not isinstance(raw, list):
            raise SceneError(f"{self._key(key)}: expected [[{self._key(key)}]] tables")
        for i, entry in enumerate(raw):
            if not isinstance(entry, dict):
                raise SceneError(f"{self._key(key)}[{i}]: expected a [[{self._key(key)}]] "
                                 f"table, got {entry!r}")
        return [Table(entry, f"{self._key(key)}[{i}]") for i, entry in enumerate(raw)]

    def table(self, key: str, required: bool = False) -> "Table":
        self.used.add(key)
        if key not in self.data:
            if required:
                raise SceneError(f"{self._key(key)}: missing required table")
            return Table({}, self._key(key))
        return Table(self.data[key], self._key(key))

    def _unknown(self) -> list[str]:
        """The keys given here that this table does not document."""
        known = set(siblings(self.path))
        return sorted(k for k in self.data if isinstance(k, str) and k not in known)

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            near = difflib.get_close_matches(unknown[0], siblings(self.path), n=1)
            raise SceneError(f"{self._key(unknown[0])}: unknown key"
                             + (f"; did you mean {near[0]}?" if near else "")
                             + (f" (also {', '.join(unknown[1:])})" if len(unknown) > 1 else ""))


def check_type(value: Any, kind: str, key: str) -> Any:
    if kind == "number or inf":   # inf means none (an inextensible tendon)
        return math.inf if value == math.inf else check_type(value, "number", key)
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


def accepted(value: Any, spec: Key, key: str) -> Any:
    """value, unless its key's range or choices (:attr:`.keys.Key.accepted`) refuse it."""
    if isinstance(spec.accepted, Range) and isinstance(value, (int, float)) \
            and not spec.accepted.holds(value):
        raise SceneError(f"{key}: must {spec.accepted.requirement} {spec.unit}".rstrip()
                         + f", got {value:g}")
    if isinstance(spec.accepted, tuple) and value not in spec.accepted:
        raise SceneError(f"{key}: unknown {value!r}; choose one of "
                         f"{', '.join(spec.accepted)}")
    return value


def in_range(value: float, key: str) -> float:
    """A number for a key given as a list (geometry.outer_diameter), within the key's
    range."""
    return accepted(value, key_named(key), key)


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
