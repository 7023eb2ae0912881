"""What the benchmarks share: the rolling-up problem (paper Section 6.1) and the
report writers (a JSON of all numbers, a markdown page of tables, a figure)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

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


def write_report(out: Path, stem: str, report: dict, markdown: str, plot=None) -> None:
    """``stem``.json and ``stem``.md (and the figure ``plot(path)`` draws) under ``out``."""
    written = [out / f"{stem}.json", out / f"{stem}.md"]
    report = {**report, "load_average_when_written": os.getloadavg()[0]}
    written[0].write_text(json.dumps(report, indent=1))
    written[1].write_text(markdown + f"\nLoad average (1 min) when written: "
                          f"{report['load_average_when_written']:.2f}.\n")
    if plot is not None:
        written.append(plot())
    print("wrote " + ", ".join(str(p) for p in written))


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
