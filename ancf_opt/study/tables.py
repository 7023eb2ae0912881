"""A study's tables (study.csv, designs.csv, study.json) and figures, from its task
files."""
from __future__ import annotations

import csv
import json
from pathlib import Path

from ..output.files import ResultFolder, write_atomically, write_json_atomically
from ..scene import parse_scene
from .plan import BOUND_KEYS, COLUMNS, REQUIRED_BOUNDS, REQUIRED_SCALE, Study, design_id, \
    design_scene

def write_tables(study: Study, folder: ResultFolder, names: list[str]) -> dict:
    """study.csv / study.json (one row per design and target), designs.csv (one row per
    design: reachable fraction, required bound), from the task files ``names``."""
    records = [json.loads((folder.state("tasks") / f"{name}.json").read_text())
               for name in names]
    rows = [row for r in records if r["kind"] == "workspace" for row in r["rows"]]
    required = {design_id(r["design"]): r for r in records if r["kind"] == "required"}
    bound_column, peak_column, _ = COLUMNS[study.actuation]
    summary = []
    for design in study.designs:
        structure = design_id({k: v for k, v in design.items()
                                if k != BOUND_KEYS[study.actuation]})
        mine = [r for r in rows if r["design"] == design_id(design)]
        req = required.get(structure, {})
        summary.append({"design": design_id(design),
                        **{k: json.dumps(v) if isinstance(v, list) else v
                           for k, v in design.items()},
                        "targets": len(mine), "reached": sum(r["reached"] for r in mine),
                        bound_column: req.get(bound_column),
                        REQUIRED_SCALE: req.get(REQUIRED_SCALE),
                        REQUIRED_BOUNDS: json.dumps(req.get(REQUIRED_BOUNDS)),
                        peak_column: json.dumps(req.get(peak_column))})
    _write_csv(folder.path("study.csv"), rows)
    _write_csv(folder.path("designs.csv"), summary)
    document = {"study": study.name, "designs": summary, "rows": rows,
                "wall_s": {name: r["wall_s"] for name, r in zip(names, records)}}
    write_json_atomically(folder.path("study.json"), document)
    return document


def draw_figures(study: Study, document: dict, folder: ResultFolder) -> None:
    """workspace.png (where the study maps a workspace) and summary.png."""
    from .figures import plot_study_summary, plot_workspaces, plot_workspaces_3d
    scene = parse_scene(design_scene(study.base, {}))
    tolerance = scene.inverse.settings.tip_tolerance
    title = f"{study.name}: reachable workspace per design"
    # Each design's obstacles, in the order of the designs' table (a sweep can move them).
    obstacles = [parse_scene(design_scene(study.base, design)).obstacles
                 for design in study.designs]
    if study.workspace is not None and study.workspace.kind == "cap":
        plot_workspaces_3d(document["rows"], document["designs"], folder.path("workspace.png"),
                           title, tolerance, scene.base_position, scene.base_rotation,
                           obstacles)
    elif study.workspace is not None:
        plot_workspaces(document["rows"], document["designs"], folder.path("workspace.png"),
                        title, tolerance, (scene.base_position[0], scene.base_position[2]),
                        obstacles)
    plot_study_summary(document["designs"], folder.path("summary.png"),
                       f"{study.name}: " + ("workspace and required actuation"
                                            if study.workspace is not None and study.required
                                            else "workspace" if study.workspace is not None
                                            else "required actuation"),
                       BOUND_KEYS[study.actuation], COLUMNS[study.actuation][0],
                       "N" if study.actuation == "cables" else "N m",
                       workspace=study.workspace is not None, required=study.required,
                       scaled=study.required_scaled)


def _write_csv(path: Path, rows: list[dict]) -> None:
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as f:
            if rows:
                writer = csv.DictWriter(f, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)
    write_atomically(path, write)
