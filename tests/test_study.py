"""Design studies: equal to single inverse solves, monotone in the bound, resumable, and
the same on local workers and on a Dask cluster."""
import copy
import csv
import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import ancf_opt.study.tasks
from ancf_opt.inverse import ActuatorBounds, InverseSolver
from ancf_opt.study.figures import cap_coordinates, plot_workspaces
from ancf_opt.scene import SceneError, inverse_problem, parse_scene, target_shapes
from ancf_opt.study import design_scene, parse_study, run_study
from ancf_opt.targets.shape import TipTarget, target_shape

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = tomllib.loads((ROOT / "problems" / "design_study.toml").read_text())


def small_study(**study):
    data = copy.deepcopy(SHIPPED)
    data["study"] = {"max_moment": [0.01, 1.0], "actuated_nodes": [[4, 8, 12, 16]],
                     "workspace": {"radius": [0.38, 0.395, 2], "angle": [10.0, 30.0, 3]},
                     **study}
    return data


def table(out: Path) -> list[dict]:
    with (out / "study.csv").open() as f:
        return list(csv.DictReader(f))


def test_a_one_design_study_equals_the_single_inverse_solves(tmp_path):
    data = small_study(max_moment=[0.1])
    study = parse_study(data)
    rows = run_study(study, tmp_path)["rows"]
    scene = parse_scene(design_scene(data, study.designs[0]))
    solver = InverseSolver(inverse_problem(scene))
    rotation = np.array(scene.base_rotation)
    points = study.workspace.points(np.zeros(3), rotation)
    previous = None
    for row, point in zip(rows, points):
        shape = target_shape(TipTarget(tuple(point)), np.zeros(3), rotation, scene.length,
                             np.linspace(0, scene.length, 17))
        result = solver.solve(shape, previous)
        if result.outcome != "failed":
            previous = result
        assert row["reached"] == result.reached and row["outcome"] == result.outcome
        assert row["tip_error_L"] == pytest.approx(result.tip_error_L, rel=1e-6, abs=1e-12)
        assert np.allclose([row["x"], row["y"], row["z"]], point)


def test_every_grid_target_is_solved_those_on_the_axis_too(tmp_path):
    """Grid targets on the robot's axis short of L have no target curve; they were
    written unreachable without a solve (issue 34). Now each is solved as its tip
    alone: reached by an S-bend here (|M| <= 0.1 N m at every even node), as is every
    other target of this small grid."""
    data = small_study(max_moment=[0.1], actuated_nodes=[[2, 4, 6, 8, 10, 12, 14, 16]],
                       workspace={"radius": [0.385, 0.395, 2], "angle": [0.0, 5.0, 2]})
    rows = run_study(parse_study(data), tmp_path)["rows"]
    on_axis = [row for row in rows if row["x"] == 0.0]
    assert len(on_axis) == 2 and len(rows) == 4
    for row in on_axis:
        assert row["outcome"] == "reached" and row["evaluations"] > 0, row
        assert row["status"].startswith("the tip alone (no target shape")
    assert all(row["reached"] for row in rows)


def test_the_unbounded_workspace_contains_the_bounded_one(tmp_path):
    rows = run_study(parse_study(small_study()), tmp_path)["rows"]
    by_design = {}
    for row in rows:
        by_design.setdefault(row["max_moment"], {})[row["target"]] = row["reached"]
    small, large = by_design[0.01], by_design[1.0]
    assert sum(large.values()) > sum(small.values())
    assert all(large[k] for k, reached in small.items() if reached)


def test_an_interrupted_study_resumes_to_the_same_table(tmp_path):
    study = parse_study(small_study())
    run_study(study, tmp_path / "full")
    first = table(tmp_path / "full")
    tasks = sorted((tmp_path / "full" / "tasks").glob("*.json"))
    kept = tasks[0].stat().st_mtime_ns
    tasks[1].unlink()                       # as if the run stopped before this design
    calls = []
    run_study(study, tmp_path / "full", progress=lambda d, t, n: calls.append((d, n)))
    assert calls[0] == (1, "resumed")       # one task found done, one solved again
    assert tasks[0].stat().st_mtime_ns == kept
    assert table(tmp_path / "full") == first


def test_local_workers_and_a_dask_cluster_give_the_same_table(tmp_path):
    pytest.importorskip("distributed")
    study = parse_study(small_study())
    run_study(study, tmp_path / "serial")
    run_study(study, tmp_path / "workers", workers=2)
    run_study(study, tmp_path / "dask", workers=2, scheduler="local")
    serial = table(tmp_path / "serial")
    assert table(tmp_path / "workers") == serial
    assert table(tmp_path / "dask") == serial


def test_required_actuation_is_the_smallest_bound_that_reaches_all_targets(tmp_path,
                                                                         monkeypatch):
    data = small_study(max_moment=[0.1], required_actuation=True, bisection_steps=5)
    data["targets"] = data["targets"][:3]
    del data["study"]["workspace"]
    study = parse_study(data)
    built = []

    class CountingSolver(InverseSolver):
        def __init__(self, problem):
            built.append(problem)
            super().__init__(problem)

    monkeypatch.setattr(ancf_opt.study.tasks, "InverseSolver", CountingSolver)
    document = run_study(study, tmp_path)
    assert len(built) == 1                  # every bisection probe reuses one solver
    (design,) = document["designs"]
    bound = design["required_bound_Nm"]
    peak = json.loads(design["peak_moment_per_node_Nm"])
    assert 0 < max(peak) <= bound * (1 + 1e-12)
    # just below the bisection's bracket the targets are not all reached any more
    record = json.loads(next((tmp_path / "tasks").glob("required_*.json")).read_text())
    low = float(re.search(r"bracket \[([0-9.e+-]+),", record["status"]).group(1))
    scene = parse_scene(design_scene(data, study.designs[0]))
    solver = InverseSolver(inverse_problem(scene))
    results = solver.trajectory(target_shapes(scene), bounds=ActuatorBounds.symmetric(low, 4))
    assert not all(r.reached for r in results)
    assert all(r.outcome == "unreachable" for r in results if not r.reached)


def test_the_reached_region_encloses_no_unreached_grid_point(tmp_path):
    """A curved workspace (a polar grid, its outer row and the inner row's first angles
    unreached, one hole): the drawn region holds every reached point and no unreached
    one."""
    radius, angle = np.meshgrid(np.linspace(0.3, 0.4, 6), np.radians(np.linspace(0, 80, 15)))
    x, z = (radius * np.sin(angle)).ravel(), (radius * np.cos(angle)).ravel()
    reached = ((radius < 0.39) & ((radius > 0.31) | (angle > 0.3))).ravel()
    reached[40] = False
    rows = [{"design": "d", "x": float(a), "y": 0.0, "z": float(b), "reached": bool(r),
             "outcome": "reached" if r else "unreachable", "tip_error_L": 1e-8}
            for a, b, r in zip(x, z, reached)]
    design = {"design": "d", "targets": len(rows), "reached": int(reached.sum())}
    (region,) = plot_workspaces(rows, [design], tmp_path / "w.png", "test", 1e-4)
    paths = region.get_paths()
    # within 1 um of the region (a reached point on the grid's edge is on its boundary)
    inside = [any(p.contains_point((a, b), radius=r) for p in paths for r in (1e-6, -1e-6))
              for a, b in zip(x, z)]
    assert all(inside[k] for k in np.flatnonzero(reached))
    assert not any(inside[k] for k in np.flatnonzero(~reached))
    # nor does it shade ground off the grid (Delaunay spans the band's concave side):
    # nothing inside the inner arc's chords between neighbouring grid points
    corners = np.concatenate([p.vertices for p in paths])
    chord = 0.3 * np.cos(np.radians(80 / 14 / 2))
    assert np.all(np.hypot(corners[:, 0], corners[:, 1]) >= chord - 1e-9)


@pytest.mark.parametrize("change, message", [
    ({"colour": [1]}, r"study.colour: unknown key"),
    ({"max_moment": 0.1}, r"study.max_moment: expected a non-empty list"),
    ({"max_moment": [-0.1]}, r"inverse.max_moment: must be > 0"),
    ({"workspace": {"radius": [0.3, 0.5, 3], "angle": [0.0, 10.0, 2]}},
     r"study.workspace.radius: must lie in"),
    ({"workspace": {"X": [0.0, 0.1, 2], "Y": [0.0, 0.1, 2]}}, r"study.workspace: give"),
])
def test_bad_study_tables_are_rejected(change, message):
    with pytest.raises(SceneError, match=message):
        parse_study(small_study(**change))


TENDON_STUDY = tomllib.loads((ROOT / "problems" / "tendon_study.toml").read_text())


def small_tendon_study(**study):
    data = copy.deepcopy(TENDON_STUDY)
    data["mesh"] = {"elements": 8}
    for cable in data["cables"]:
        if "termination" in cable:
            cable["termination"] = 5
    data["targets"] = data["targets"][:1]
    data["study"] = {"cable_count": [3, 4], "max_tension": [5.0, 120.0],
                     "workspace": {"radius": [0.39, 0.39, 1], "polar": [15.0, 15.0, 1],
                                   "azimuth": [0.0, 180.0, 3]},
                     "required_actuation": True, "bisection_steps": 3, **study}
    return data


def test_the_spherical_cap_grid_is_at_its_distance_and_angles():
    study = parse_study(small_tendon_study(
        workspace={"radius": [0.3, 0.39, 2], "polar": [0.0, 30.0, 2],
                   "azimuth": [0.0, 90.0, 2]}))
    rotation = np.array(parse_scene(design_scene(TENDON_STUDY, study.designs[0])).base_rotation)
    points = np.array(study.workspace.points(np.zeros(3), rotation))
    assert len(points) == 8
    radius = np.linalg.norm(points, axis=1)
    polar = np.degrees(np.arccos(np.clip(points @ rotation[:, 0] / radius, -1, 1)))
    assert set(np.round(radius, 12)) == {0.3, 0.39}
    assert set(np.round(polar, 9)) == {0.0, 30.0}
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)   # serpentine: neighbours
    assert np.max(steps) <= 0.39 * np.radians(90) + 1e-12


def test_the_cap_map_reads_back_each_grid_points_own_distance_and_angles():
    """workspace.png of a cap places each target at its grid coordinates (distance, polar
    angle, azimuth) about the base, for a base moved and turned in space too."""
    from scipy.spatial.transform import Rotation
    study = parse_study(small_tendon_study(
        workspace={"radius": [0.3, 0.39, 2], "polar": [10.0, 30.0, 3],
                   "azimuth": [0.0, 300.0, 6]}))
    upright = np.array(parse_scene(design_scene(TENDON_STUDY, study.designs[0])).base_rotation)
    for turn, base in ((np.eye(3), np.zeros(3)),
                       (Rotation.from_euler("zx", [30, 20], degrees=True).as_matrix(),
                        np.array([0.1, -0.2, 0.05]))):
        rotation = turn @ upright
        points = np.array(study.workspace.points(base, rotation))
        distance, polar, azimuth = cap_coordinates(points, base, rotation)
        grid = [(a, b, c) for c in np.linspace(0, 300, 6) for b in np.linspace(10, 30, 3)
                for a in (0.3, 0.39)]
        assert sorted(zip(np.round(distance, 12), np.round(polar, 9),
                          np.round(np.degrees(azimuth) % 360, 9) % 360)) == sorted(grid)


def test_a_cable_study_sweeps_count_and_limit_and_reports_tensions(tmp_path):
    """cable_count rebuilds every segment's cables; a 5 N limit reaches nothing that a
    120 N one does not; the required limit is in N and reaches the target."""
    study = parse_study(small_tendon_study())
    counts = [len(design_scene(study.base, d)["cables"]) for d in study.designs]
    assert counts == [6, 6, 8, 8]
    document = run_study(study, tmp_path)
    for count in (3, 4):
        reached = {d["max_tension"]: d["reached"] for d in document["designs"]
                   if d["cable_count"] == count}
        assert reached[5.0] <= reached[120.0] and reached[120.0] > 0
    rows = table(tmp_path)
    assert "max_tension_N" in rows[0] and "max_abs_moment_Nm" not in rows[0]
    for design in document["designs"]:
        assert design["required_bound_N"] is not None and 0 < design["required_bound_N"] <= 120
        scene = parse_scene(design_scene(study.base, {k: design[k] for k in ("cable_count",)}))
        solver = InverseSolver(inverse_problem(scene))
        count = solver.problem.actuation.count
        result = solver.solve(target_shapes(scene)[0], bounds=ActuatorBounds(
            (0.0,) * count, (design["required_bound_N"],) * count))
        assert result.reached
    assert (tmp_path / "study.json").exists()


def test_a_scaled_search_keeps_the_scenes_ratio_of_limits_between_segments(tmp_path):
    """study.required_bounds = "scaled": the smallest factor on the scene's per-cable
    limits (120 N on segment 1, 60 N on segment 2) that reaches the target; every cable's
    bound keeps its segment's ratio, it reaches the target, and the bracket's low end
    does not."""
    data = small_tendon_study(cable_count=[3], required_bounds="scaled", bisection_steps=4)
    del data["study"]["workspace"], data["study"]["max_tension"]
    data["cables"][1]["max_tension"] = 60.0
    study = parse_study(data)
    document = run_study(study, tmp_path)
    (design,) = document["designs"]
    bounds = np.array(json.loads(design["required_bound_per_actuator"]))
    scale = design["required_scale"]
    assert 0 < scale and np.allclose(bounds, scale * np.array([120.0] * 3 + [60.0] * 3))
    assert design["required_bound_N"] == pytest.approx(bounds.max())
    record = json.loads(next((tmp_path / "tasks").glob("required_*.json")).read_text())
    low = float(re.search(r"bracket \[([0-9.e+-]+),", record["status"]).group(1))
    scene = parse_scene(design_scene(data, study.designs[0]))
    solver = InverseSolver(inverse_problem(scene))
    target = target_shapes(scene)[0]
    assert solver.solve(target, bounds=ActuatorBounds((0.0,) * 6, tuple(bounds))).reached
    assert not solver.solve(target, bounds=ActuatorBounds(
        (0.0,) * 6, tuple(low / scale * bounds))).reached


def test_a_scaled_search_needs_a_bound_on_every_actuator_and_the_search():
    data = small_study(required_actuation=True, required_bounds="scaled")
    del data["inverse"]["max_moment"], data["study"]["max_moment"]
    data["inverse"]["lower"] = -0.1   # and no upper bound
    with pytest.raises(SceneError, match="study.required_bounds: .*give every node a "
                                         "max_moment or lower/upper"):
        parse_study(data)
    data = small_tendon_study(required_bounds="scaled", required_actuation=False)
    with pytest.raises(SceneError, match="study.required_bounds: needs required_actuation"):
        parse_study(data)
    with pytest.raises(SceneError, match="study.required_bounds: .*uniform, scaled"):
        parse_study(small_tendon_study(required_bounds="per motor"))


def test_cable_sweeps_need_cables():
    data = small_study(max_tension=[1.0])
    with pytest.raises(SceneError, match=r"study.max_tension: the scene has no \[\[cables\]\]"):
        parse_study(data)


def test_a_required_only_study_of_the_bound_alone_says_its_designs_are_one(tmp_path):
    """Sweeping only the bound with no workspace gave identical answers and a "fraction
    of grid reached = 0" panel without a word (issue 34): a warning, and the summary has
    the required-actuation panel alone."""
    import matplotlib.pyplot as plt
    data = copy.deepcopy(SHIPPED)
    data["study"] = {"max_moment": [0.05, 0.1], "required_actuation": True,
                     "bisection_steps": 2}
    with pytest.warns(RuntimeWarning, match="designs differ only in max_moment"):
        study = parse_study(data)
    figures = []
    original = plt.Figure.savefig

    def keep(figure, *args, **kwargs):
        figures.append(len(figure.axes))
        return original(figure, *args, **kwargs)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(plt.Figure, "savefig", keep)
        run_study(study, tmp_path, figures=True)
    assert figures == [1]   # summary.png: one panel; no workspace.png


@pytest.mark.slow
def test_the_shipped_design_studys_unreachable_verdicts_are_not_beaten_by_samples():
    """results/design_study/study.csv, as `ancf-opt study problems/design_study.toml`
    wrote it: for every design, no forward solve at 200 random or corner moments within
    its bounds puts the tip nearer an unreachable target than its closest tip (the 290
    rows once decided without a solve among them, issue 34), and every reached row is
    within the tip tolerance."""
    with (ROOT / "results" / "design_study" / "study.csv").open() as f:
        rows = list(csv.DictReader(f))
    study = parse_study(SHIPPED)
    assert len(rows) == len(study.designs) * study.workspace.size
    for design in study.designs:
        scene = parse_scene(design_scene(SHIPPED, design))
        solver = InverseSolver(inverse_problem(scene))
        problem = solver.problem
        lower, upper = problem.actuation.bounds.arrays
        rng = np.random.default_rng(3)
        tips = []
        for k in range(200):
            moments = rng.uniform(lower, upper) if k % 2 else \
                np.where(rng.uniform(size=lower.size) < 0.5, lower, upper)
            forward = solver.forward.solve(problem.loads(moments))
            if forward.converged:
                tips.append(problem.tip(forward.nodal_coordinates))
        tips = np.array(tips)
        mine = [r for r in rows if json.loads(r["actuated_nodes"]) == design["actuated_nodes"]
                and float(r["max_moment"]) == design["max_moment"]]
        assert len(mine) == study.workspace.size
        for row in mine:
            point = np.array([float(row["x"]), float(row["y"]), float(row["z"])])
            if row["outcome"] == "reached":
                assert float(row["tip_error_L"]) <= problem.settings.tip_tolerance
                continue
            assert row["outcome"] == "unreachable", row
            nearest = np.min(np.linalg.norm(tips - point, axis=1)) / scene.length
            assert float(row["tip_error_L"]) <= nearest + 1e-9, row
