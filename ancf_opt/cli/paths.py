"""Where a command writes: the --out option."""
from __future__ import annotations

from pathlib import Path

from ..core.errors import BadInput


def out_folder(value: str | None, default: Path) -> Path:
    """The output folder of --out, or ``default`` where it is not given; an empty --out is
    bad input (it named no folder), not the default."""
    if value is None:
        return default
    if not value.strip():
        raise BadInput("--out: empty; name an output folder or leave --out out")
    return Path(value)
