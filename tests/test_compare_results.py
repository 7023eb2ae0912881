"""docs/compare_results.py, the command that shows a change left every result number as
it was: it must see a difference of one unit in the last place, and only there."""
import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "docs" / "compare_results.py"
spec = importlib.util.spec_from_file_location("compare_results", SCRIPT)
compare_results = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare_results)


def _tree(root: Path, tip: float, solve_time: float) -> Path:
    (root / "scene").mkdir(parents=True)
    document = {"ancf_opt_version": str(solve_time), "cases": [
        {"converged": True, "tip_position": [tip, 0.0, 0.4], "solve_time_s": solve_time}]}
    (root / "scene" / "result.json").write_text(json.dumps(document))
    (root / "scene" / "study.csv").write_text(f"target,distance_L\n1,{tip}\n")
    return root


def test_a_difference_in_the_last_place_is_found_and_the_run_fields_are_not(tmp_path, capsys):
    old = _tree(tmp_path / "old", 0.37744203873709065, 1.0)
    same = _tree(tmp_path / "same", 0.37744203873709065, 2.0)   # other timings, version
    moved = _tree(tmp_path / "moved", 0.37744203873709165, 1.0)
    assert compare_results.main([str(old), str(same)]) == 0
    assert compare_results.main([str(old), str(moved)]) == 1
    out = capsys.readouterr().out
    assert "tip_position[0]" in out and "distance_L" in out and "2 differences" in out
    assert compare_results.main([str(old), str(moved), "--only", "converged"]) == 0
    assert compare_results.main([str(old), str(tmp_path / "none")]) == 2
