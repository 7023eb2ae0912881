"""Compare two result trees number by number: ``python3 docs/compare_results.py OLD NEW``.

Every result.json, study.json and CSV under OLD is read beside its namesake under NEW:
each number must be equal (a difference is reported with its size; ``--tolerance``
allows a relative one), each string and flag the same, except the fields that record
the run rather than its answer (the version, wall times, the machine, paths of a clone).
Figures and VTK files are not compared (they carry no number the JSON does not).
``--only REGEX`` compares only the fields whose names match (for the benchmarks' error
and iteration columns: their other columns are times).
Exit code 0 when every number is equal, 1 when one differs, 2 for bad arguments.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from pathlib import Path

RUN_SUFFIXES = ("_s", "_ms", "_us", "_seconds")
RUN_WORDS = ("time", "version", "machine", "load_average", "wall", "elapsed", "date", "host",
             "digest")
RUN_NAMES = ("source", "path", "out", "output", "compiled")
"""A field named with one of these describes the run (its clock, its machine, its
files), not its answer; a nested record under such a name is skipped whole."""


def _is_run_field(name: str) -> bool:
    name = name.lower()
    return (name.endswith(RUN_SUFFIXES) or any(word in name for word in RUN_WORDS)
            or name in RUN_NAMES)


def _number(text: str):
    try:
        return float(text)
    except ValueError:
        return None


def differences(old, new, where: str, tolerance: float, only=None) -> list[str]:
    """The differences between two JSON values (or CSV cells) at ``where``; ``only``: a
    compiled pattern the name of a compared leaf field must match (None: every field)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new)):
            value = old.get(key, new.get(key))
            leaf = not any(isinstance(v, (dict, list))
                           for v in (value if isinstance(value, list) else [value]))
            if _is_run_field(key) or (only is not None and leaf and not only.search(key)):
                continue
            if key not in old or key not in new:
                out.append(f"{where}/{key}: only in {'new' if key in new else 'old'}")
            else:
                out += differences(old[key], new[key], f"{where}/{key}", tolerance, only)
        return out
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return [f"{where}: {len(old)} entries, now {len(new)}"]
        return [d for k, (a, b) in enumerate(zip(old, new))
                for d in differences(a, b, f"{where}[{k}]", tolerance, only)]
    a = _number(old) if isinstance(old, str) else old
    b = _number(new) if isinstance(new, str) else new
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        if a == b or (math.isnan(a) and math.isnan(b)):
            return []
        if abs(a - b) <= tolerance * max(abs(a), abs(b)):
            return []
        return [f"{where}: {a!r} -> {b!r} (difference {b - a:.3g})"]
    return [] if old == new else [f"{where}: {old!r} -> {new!r}"]


def _csv(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def compare(old: Path, new: Path, tolerance: float, only=None) -> tuple[int, list[str]]:
    """(files compared, differences) of the trees."""
    found, count = [], 0
    for path in sorted(old.rglob("*")):
        if path.suffix not in (".json", ".csv") or "tasks" in path.parts:
            continue
        relative = path.relative_to(old)
        other = new / relative
        if not other.exists():
            found.append(f"{relative}: missing in {new}")
            continue
        count += 1
        read = _csv if path.suffix == ".csv" else (lambda p: json.loads(p.read_text()))
        found += differences(read(path), read(other), str(relative), tolerance, only)
    return count, found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--tolerance", type=float, default=0.0,
                        help="relative difference allowed (default 0: every number equal)")
    parser.add_argument("--only", type=re.compile, default=None,
                        help="compare only fields whose names match this regular expression")
    args = parser.parse_args(argv)
    for folder in (args.old, args.new):
        if not folder.is_dir():
            print(f"{folder}: not a folder", file=sys.stderr)
            return 2
    count, found = compare(args.old, args.new, args.tolerance, args.only)
    for line in found:
        print(line)
    print(f"{count} files compared, {len(found)} differences")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
