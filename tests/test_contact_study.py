"""problems/contact_study.toml's verdicts against forward samples (issue 33): every
target the map calls unreachable has its closest tip at least as near as any of 300
forward solves at random moments within the bounds (seeds other than the study's own
samples), and every reached one is forward-verified; and the retries that decide a missed
target."""
import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.inverse import InverseSolver
from ancf_opt.scene import inverse_problem, parse_scene
from ancf_opt.study.plan import design_id, design_scene, parse_study
from ancf_opt.study.tasks import _retried, study_tasks, workspace_task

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


@dataclasses.dataclass(frozen=True)
class _Answer:
    outcome: str
    tip_error_L: float
    status: str = ""

    @property
    def reached(self) -> bool:
        return self.outcome == "reached"


class _Scripted:
    """A stand-in for InverseSolver.solve: the answer from each start, by its name."""

    def __init__(self, answers):
        self.answers, self.starts = answers, []

    def solve(self, shape, start):
        self.starts.append(start.status)
        return self.answers[start.status]


def test_a_failed_target_is_retried_from_reached_then_unreachable_neighbours():
    """study/tasks.py's retries: the two nearest reached answers first; where the target
    still failed, the two nearest unreachable ones, the best outcome kept and named."""
    failed = _Answer("failed", 0.3, "first")
    answered = [(k, np.array([x, 0.0, 0.0]), _Answer(outcome, 0.0, name))
                for k, x, outcome, name in ((1, 1.0, "reached", "r1"), (2, 2.0, "reached", "r2"),
                                            (3, 9.0, "reached", "far"),
                                            (4, 1.5, "unreachable", "u1"),
                                            (5, 3.0, "unreachable", "u2"),
                                            (6, 8.0, "unreachable", "u3"))]
    scripted = _Scripted({"r1": failed, "r2": _Answer("failed", 0.2, "from r2"),
                          "u1": _Answer("unreachable", 0.05, "from u1"),
                          "u2": _Answer("unreachable", 0.04, "from u2")})
    result = _retried(scripted, None, np.zeros(3), failed, None, answered)
    assert scripted.starts == ["r1", "r2", "u1", "u2"]
    assert result.outcome == "unreachable" and result.tip_error_L == 0.04
    assert result.status == "from u2 (started from the answer to grid 5)"
    # A target that is unreachable after the reached starts is not retried further.
    scripted = _Scripted({"r1": _Answer("unreachable", 0.1, "u"), "r2": failed})
    assert _retried(scripted, None, np.zeros(3), failed, None, answered).outcome == \
        "unreachable"
    assert scripted.starts == ["r1", "r2"]
