"""Actuator-limited design studies: reachable workspace and required actuation per design.

A study scene is an inverse scene with a ``[study]`` table (docs/studies.md):
the parameters to sweep (moment bound, actuated node sets, Young's modulus, outer
diameter pattern, element count; for cable-actuated robots the tension limit, the cable
offset and the number of cables per segment) and what to compute for each design, namely
the reachable workspace on a grid of tip targets (in the plane of motion, or over a
spherical cap in 3D) and, optionally, the required actuation for the scene's
[[targets]]: the smallest uniform bound (moment or tension limit) that reaches all of
them (bisection) and the peak moment per node or tension per cable.

Designs are independent tasks. Each task builds its solver once and solves its targets
warm-started in a serpentine order over the grid. Tasks run serially, in local worker
processes, or on a Dask cluster, and give the same table. Every finished task is written
to ``OUT/tasks/<id>.json`` atomically, and a re-run skips the tasks it finds there.
May import every layer up to :mod:`ancf_opt.output`; only the command line imports it.
"""
from __future__ import annotations

from .plan import AXES, BOUND_KEYS, COLUMNS, MAX_DESIGN_ERRORS, MAX_TARGET_SOLVES, STUDY_FILES, \
    SWEEPS, Study, Workspace, design_id, design_scene, parse_study
from .run import SCHEDULER_ADDRESS, SCHEDULER_TIMEOUT_S, run_study
from .tables import draw_figures, write_tables
from .tasks import required_task, run_task, source_digest, study_tasks, workspace_task

__all__ = ["AXES", "BOUND_KEYS", "COLUMNS", "MAX_DESIGN_ERRORS", "MAX_TARGET_SOLVES",
           "SCHEDULER_ADDRESS", "SCHEDULER_TIMEOUT_S", "STUDY_FILES", "SWEEPS", "Study",
           "Workspace", "design_id", "design_scene", "draw_figures", "parse_study",
           "required_task", "run_study", "run_task", "source_digest", "study_tasks",
           "workspace_task", "write_tables"]
