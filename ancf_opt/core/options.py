"""Settings fields that document and check themselves.

A settings dataclass declares each field with :func:`option`: its default, its meaning
and its accepted range live with the field; the choices of a string field are the
arguments of its ``Literal`` type (one copy of every value list). :func:`check_options`
checks an instance against them once, in ``__post_init__``, and the scene reference
(:mod:`.scene.keys`) and the scene reader read the same fields: nothing is restated.
"""
from __future__ import annotations

import math
import typing
from dataclasses import MISSING, Field, dataclass, field, fields
from functools import lru_cache
from typing import Any, Literal


@dataclass(frozen=True)
class Range:
    """Accepted numbers: from ``low`` to ``high``, each end included when closed; the
    value must be finite."""

    low: float = -math.inf
    high: float = math.inf
    low_closed: bool = True
    high_closed: bool = True

    def holds(self, value: float) -> bool:
        above = value >= self.low if self.low_closed else value > self.low
        below = value <= self.high if self.high_closed else value < self.high
        return above and below and math.isfinite(value)

    @property
    def requirement(self) -> str:
        """The rule in words after "must": "be > 0", "lie in (0, 1]"."""
        return f"lie in {self}" if math.isfinite(self.low) and math.isfinite(self.high) \
            else f"be {self}"

    def __str__(self) -> str:
        low, high = _short(self.low), _short(self.high)
        if math.isinf(self.high):
            return f"{'>=' if self.low_closed else '>'} {low}"
        if math.isinf(self.low):
            return f"{'<=' if self.high_closed else '<'} {high}"
        return (f"{'[' if self.low_closed else '('}{low}, {high}"
                f"{']' if self.high_closed else ')'}")


def _short(value: float) -> str:
    """1e13 for 1e+13, 1e5 for 100000, 1e-4 for 0.0001, 0.5 for 0.5."""
    text = f"{value:.6g}" if value == 0 or 1e-3 <= abs(value) < 1e5 else f"{value:.6e}"
    mantissa, _, exponent = text.partition("e")
    if not exponent:
        return mantissa
    mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exponent)}"


POSITIVE = Range(0.0, low_closed=False)
NON_NEGATIVE = Range(0.0)
AT_LEAST_ONE = Range(1)


def option(default: Any, doc: str, accepted: Range | None = None, unit: str = "") -> Any:
    """A settings field with its meaning, (for numbers) its accepted range and unit."""
    return field(default=default, metadata={"doc": doc, "accepted": accepted, "unit": unit})


def _optional(hint: Any) -> Any:
    """T of ``T | None``, else the hint itself."""
    args = typing.get_args(hint)
    if type(None) in args and len(args) == 2:
        return next(a for a in args if a is not type(None))
    return hint


def choices(hint: Any) -> tuple[str, ...] | None:
    """The values of a ``Literal`` of strings, else None."""
    if typing.get_origin(hint) is Literal:
        return typing.get_args(hint)
    return None


@lru_cache(maxsize=None)
def option_kinds(settings: type) -> dict[str, str]:
    """The TOML kind ("number", "int", "bool", "str") of every field of a settings
    dataclass, from its resolved type; a TypeError for a type it does not know (a new
    setting must say how it is read)."""
    kinds = {}
    for name, hint in typing.get_type_hints(settings).items():
        if typing.get_origin(hint) is typing.ClassVar or name.startswith("_"):
            continue
        hint = _optional(hint)
        if hint is float:
            kinds[name] = "number"
        elif hint is bool:
            kinds[name] = "bool"
        elif hint is int:
            kinds[name] = "int"
        elif hint is str or choices(hint) is not None:
            kinds[name] = "str"
        else:
            raise TypeError(f"{settings.__name__}.{name}: no scene kind for {hint!r}")
    return kinds


@lru_cache(maxsize=None)
def option_choices(settings: type) -> dict[str, tuple[str, ...]]:
    """The accepted strings of every ``Literal`` field."""
    hints = typing.get_type_hints(settings)
    return {name: values for name, hint in hints.items()
            if (values := choices(hint)) is not None}


def option_fields(settings: type) -> tuple[Field, ...]:
    """The fields of a settings dataclass, each declared with :func:`option`."""
    out = tuple(fields(settings))
    for f in out:
        if "doc" not in f.metadata or f.default is MISSING:
            raise TypeError(f"{settings.__name__}.{f.name}: declare it with option()")
    return out


def accepted_text(settings: type, name: str) -> str:
    """What a field accepts, in the words of the scene reference."""
    if name in option_choices(settings):
        return ", ".join(option_choices(settings)[name])
    accepted = next(f for f in fields(settings) if f.name == name).metadata["accepted"]
    kind = option_kinds(settings)[name]
    return str(accepted) if accepted is not None else \
        {"bool": "true, false", "number": "finite"}.get(kind, "any")


def check_options(settings: Any, table: str) -> None:
    """ValueError naming ``table.field`` for the first field outside its choices or range."""
    cls = type(settings)
    kinds = option_kinds(cls)
    for f in option_fields(cls):
        value = getattr(settings, f.name)
        key = f"{table}.{f.name}"
        if value is None and f.default is None:
            continue          # an optional field left to its documented default
        allowed = option_choices(cls).get(f.name)
        if allowed is not None:
            if value not in allowed:
                raise ValueError(f"{key}: unknown {value!r}; choose one of {', '.join(allowed)}")
            continue
        expected = {"number": (int, float), "int": int, "bool": bool}[kinds[f.name]]
        if not isinstance(value, expected) or (kinds[f.name] != "bool"
                                               and isinstance(value, bool)):
            raise ValueError(f"{key}: expected {kinds[f.name]}, got {value!r}")
        accepted = f.metadata["accepted"]
        if accepted is not None and not accepted.holds(value):
            raise ValueError(f"{key}: must {accepted.requirement}, got {value!r}")
