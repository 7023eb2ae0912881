"""What the benchmarks share: the rolling-up problem (paper Section 6.1) and the
report writers (a JSON of all numbers, a markdown page of tables, a figure)."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Callable

import numpy as np

from ..output.files import ResultFolder

LENGTH, DIAMETER, YOUNG, NU = 0.4, 0.02, 40.0e6, 0.4
EI = YOUNG * np.pi * (DIAMETER / 2) ** 4 / 4
EA = YOUNG * np.pi * (DIAMETER / 2) ** 2
ROLLING_UP = {
    "material": {"youngs_modulus": YOUNG, "poissons_ratio": NU, "density": 1200.0},
    "geometry": {"length": LENGTH, "outer_diameter": DIAMETER},
    "mesh": {"elements": 16},
    "elastic": {"model": "structural"},
    "loads": [{"kind": "moment", "node": "tip", "direction": [0.0, 1.0, 0.0],
               "magnitude": 1.0, "unit": "pi*EI/L"}],
    "cases": {"parameter": "lambda", "values": [0.5, 1.0, 2.0]},
}


def write_report(folder: ResultFolder, stem: str, report: dict, markdown: str,
                 figure: tuple[str, Callable[[Path], object]] | None = None) -> None:
    """``stem``.json and ``stem``.md (and the figure ``(name, draw)``: ``draw(path)``)
    into ``folder``."""
    report = {**report, "load_average_when_written": os.getloadavg()[0]}
    # NaN stays allowed (a suite without a reference reports NaN); the staging folder is
    # new, so plain writes cannot meet a planted link.
    folder.path(f"{stem}.json").write_text(json.dumps(report, indent=1))
    written = [f"{stem}.json", f"{stem}.md"]
    folder.path(written[1]).write_text(markdown + f"\nLoad average (1 min) when written: "
                                       f"{report['load_average_when_written']:.2f}.\n")
    if figure is not None:
        name, draw = figure
        draw(folder.path(name))
        written.append(name)
    print("wrote " + ", ".join(str(folder.out / name) for name in written))


def markdown_table(header: list[str], rows: list[list]) -> str:
    def fmt(v):
        if isinstance(v, float):
            return f"{v:.2e}" if (abs(v) < 1e-2 or abs(v) >= 1e4) and v != 0 else f"{v:.3g}"
        return str(v)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def observed_order(elements: list[int], errors: list[float]) -> float:
    """Least-squares slope of log(error) against log(1/elements)."""
    return float(-np.polyfit(np.log(elements), np.log(errors), 1)[0])
