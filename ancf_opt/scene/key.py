"""One scene key's record (:class:`Key`): what the reader checks and the reference
prints; the keys themselves are in :mod:`.keys` and :mod:`.calibration_keys`."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..core.options import Range

REQUIRED = "required"


class Described(str):
    """A default that depends on other keys, given in words; the reader supplies it."""


READ_AS = {"number": "number", "integer": "int", "string": "str", "bool": "bool",
           "number or inf": "number or inf"}
"""How the reader checks a key of each documented type (other types: by the reader)."""


@dataclass(frozen=True)
class Key:
    """One scene key: ``name`` as written (``loads[].kind`` for arrays of tables), its
    TOML type, unit, default (REQUIRED if it must be given, :class:`Described` if it
    depends on other keys), what it accepts (a :class:`.options.Range` or a tuple of
    choices, which the reader checks, or words for what the reader checks itself), its
    meaning, and how the reader checks its type (``point``: 3 numbers within
    MAX_COORDINATE; default from ``kind``)."""

    name: str
    kind: str
    unit: str
    default: Any
    accepted: str | Range | tuple
    meaning: str
    read_as: str = ""

    @property
    def check(self) -> str:
        """The reader's type check (:func:`.table.check_type`)."""
        return self.read_as or READ_AS.get(self.kind, "any")

    @property
    def accepted_text(self) -> str:
        if isinstance(self.accepted, tuple):
            return ", ".join(str(a) for a in self.accepted)
        return str(self.accepted)
