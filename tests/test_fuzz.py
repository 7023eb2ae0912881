"""Fuzz: random mutations of every shipped scene, as a careless user would make them.

Each mutated scene is written as TOML and given to the CLI in-process. A rejected scene
must exit 2 with one `error: <key>: ...` line naming a key of the scene (or the file);
no mutation may end in an internal error (exit 3) or a traceback. Accepted forward
scenes are solved: a converged case must have finite coordinates and a residual within
the solver's tolerance, a case that is not converged must say why and make the run exit
1. Accepted inverse and study scenes are checked only (their solves take seconds each).
"""
import copy
import json
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.cli.commands import main

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "problems").glob("*.toml"))
MUTATIONS_PER_SCENE = 50
SOLVED_AT_MOST = 40
VALUES = [0, -1, 1e300, -1e300, 1e-300, 1.7e308, float("nan"), float("inf"), "text", True,
          [], [1, 2], [1e300, 0, 0], {"x": 1}, 2**63 - 1, 0.5, 3, "tip", ""]


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(v)}"
                               for k, v in value.items()) + "}"
    raise TypeError(value)


def to_toml(data: dict, prefix: str = "") -> str:
    """A small TOML writer for scene dicts: scalars and inline values, [tables],
    [[arrays of tables]]."""
    lines, tables = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            tables.append((key, value))
        else:
            lines.append(f"{json.dumps(key)} = {toml_value(value)}")
    text = "\n".join(lines) + "\n"
    for key, value in tables:
        name = f"{prefix}{json.dumps(key)}"
        if isinstance(value, dict):
            text += f"\n[{name}]\n" + to_toml(value, f"{name}.")
        else:
            for entry in value:
                text += f"\n[[{name}]]\n" + to_toml(entry, f"{name}.")
    return text


def paths(data, prefix=()):
    """Every (path, value) below the top level, tables and lists included."""
    for key, value in (data.items() if isinstance(data, dict) else enumerate(data)):
        yield prefix + (key,), value
        if isinstance(value, (dict, list)):
            yield from paths(value, prefix + (key,))


def mutate(data: dict, rng: np.random.Generator) -> dict:
    data = copy.deepcopy(data)
    for _ in range(rng.integers(1, 3)):
        options = list(paths(data))
        path, _ = options[rng.integers(len(options))]
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        action = rng.integers(4)
        if action == 0 and isinstance(parent, dict):
            del parent[path[-1]]
        elif action == 1 and isinstance(parent, dict):
            parent[f"{path[-1]}_typo"] = parent[path[-1]]
        else:
            parent[path[-1]] = copy.deepcopy(VALUES[rng.integers(len(VALUES))])
    return data


def keys_of(data: dict) -> set[str]:
    names = set()
    for path, _ in paths(data):
        names.update(str(p) for p in path if isinstance(p, str))
    return names


@pytest.mark.parametrize("shipped", SHIPPED, ids=lambda p: p.stem)
def test_mutated_scenes_are_rejected_by_name_or_solved_honestly(shipped, tmp_path, capsys):
    original = tomllib.loads(shipped.read_text())
    rng = np.random.default_rng(20261215)
    solved = 0
    for k in range(MUTATIONS_PER_SCENE):
        data = mutate(original, rng)
        scene = tmp_path / f"m{k}.toml"
        try:
            scene.write_text(to_toml(data))
            written = tomllib.loads(scene.read_text())
        except (TypeError, tomllib.TOMLDecodeError):
            continue            # not expressible in TOML (e.g. a table in a mixed array)
        code = main(["check", str(scene)])
        captured = capsys.readouterr()
        assert code in (0, 2), (k, data, captured.err)
        assert "Traceback" not in captured.err
        if code == 2:
            line = captured.err.strip().splitlines()[-1]
            match = re.match(r"error: ([^:]+):", line)
            assert match, line
            named = match.group(1)
            assert any(key in named for key in keys_of(written) | keys_of(original)) \
                or str(scene) in named or named.startswith(("study design", "--")), line
            continue
        forward = not {"inverse", "study", "calibration"} & set(written)
        if not forward or solved >= SOLVED_AT_MOST:
            continue
        solved += 1
        out = tmp_path / f"out{k}"
        code = main(["solve", str(scene), "--out", str(out), "--no-plot"])
        assert code in (0, 1), (k, capsys.readouterr().err)
        capsys.readouterr()
        document = json.loads((out / "result.json").read_text())
        for case in document["cases"]:
            if case["converged"]:
                assert np.all(np.isfinite(case["nodal_coordinates"]))
                assert case["residual_norm"] <= 1e-7
            else:
                assert case["status"] and code == 1
