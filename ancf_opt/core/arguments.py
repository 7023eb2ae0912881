"""Checks of the Python API's array arguments, so a misuse raises a TypeError or ValueError
that names the argument instead of an IndexError or a NaN deep inside a solver."""
from __future__ import annotations

import numpy as np


def real_array(value, name: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a float array; TypeError naming ``name`` for booleans, strings or other
    objects, ValueError for complex numbers, another ``shape`` (None: any) or an entry
    that is not finite."""
    array = np.asarray(value)
    count = f"{shape[0]} " if shape is not None and len(shape) == 1 else ""
    if array.dtype.kind == "c":
        raise ValueError(f"{name}: must be {count}real numbers, got complex values")
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{name}: must be {count}numbers, got {array.dtype} values")
    if shape is not None and array.shape != shape:
        wanted = f"{count}numbers" if count else f"an array of shape {shape}"
        raise ValueError(f"{name}: must be {wanted}, got shape {array.shape}")
    array = array.astype(float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: must be finite numbers, got a NaN or an infinity")
    return array


def instance_of(value, kind: type | tuple[type, ...], name: str):
    """``value`` if it is a ``kind`` (or one of them); TypeError naming ``name`` and what
    it got."""
    if not isinstance(value, kind):
        kinds = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
        article = "an" if kinds[0] in "AEIOU" else "a"
        raise TypeError(f"{name}: expected {article} {kinds}, got {type(value).__name__}")
    return value


def positive_length(value, name: str) -> float:
    """A finite length > 0 [m]; TypeError for a non-number, ValueError otherwise."""
    number = float(real_array(value, name, ()))
    if not number > 0:
        raise ValueError(f"{name}: must be a length > 0 m, got {number!r}")
    return number
