"""problems/contact_study.toml's verdicts against forward samples (issue 33): every
target the map calls unreachable has its closest tip at least as near as any of 300
forward solves at random moments within the bounds (seeds other than the study's own
samples), and every reached one is forward-verified."""
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.inverse import InverseSolver
from ancf_opt.scene import inverse_problem, parse_scene
from ancf_opt.study.plan import design_id, design_scene, parse_study
from ancf_opt.study.tasks import study_tasks, workspace_task

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = 300


@pytest.mark.slow
@pytest.mark.parametrize("design", [0, 1], ids=["ball at 0.12 m", "ball at 0.18 m"])
def test_unreachable_verdicts_are_not_beaten_by_forward_samples(design):
    study = parse_study(tomllib.loads((ROOT / "problems" / "contact_study.toml").read_text()),
                        "contact_study")
    _, (_, base, spec, workspace, _) = study_tasks(study)[design]
    rows = workspace_task(base, spec, workspace)["rows"]
    scene = parse_scene(design_scene(base, spec))
    solver = InverseSolver(inverse_problem(scene))
    problem = solver.problem
    lower, upper = problem.actuation.bounds.arrays
    rng = np.random.default_rng(100 + design)
    tips = []
    for k in range(SAMPLES):
        moments = rng.uniform(lower, upper)
        if k % 2:   # corners of the bounds, where closest points sit
            moments = np.where(rng.uniform(size=moments.size) < 0.5, lower, upper)
        result = solver.forward.solve(problem.loads(moments))
        if result.converged:
            tips.append(problem.tip(result.nodal_coordinates))
    tips = np.array(tips)
    assert len(tips) >= 0.95 * SAMPLES
    decided = 0
    for row in rows:
        assert row["design"] == design_id(spec)
        point = np.array([row["x"], row["y"], row["z"]])
        nearest = float(np.min(np.linalg.norm(tips - point, axis=1))) / scene.length
        if row["outcome"] == "reached":
            assert row["tip_error_L"] <= problem.settings.tip_tolerance
        elif row["outcome"] == "unreachable" and row["tip_error_L"] is not None:
            decided += 1
            assert row["tip_error_L"] <= nearest + 1e-9, row
    assert decided >= 5
