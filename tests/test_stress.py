"""The stress grid of ``ancf-opt bench stress`` as a test: every case is solved to its
tolerance or reported with a reason; none is silently wrong."""
import pytest

from ancf_opt.bench.stress import _run_forward, forward_cases


@pytest.mark.parametrize("case", forward_cases(), ids=lambda c: c.name)
def test_stress_case_is_solved_or_reported(case):
    record = _run_forward(case)
    assert record["verdict"] in ("ok", "reported"), record
    if record["verdict"] == "reported":
        assert record["status"] and record["status"] != "converged"
    else:
        assert record["finite"]
        assert record.get("error_L", 0.0) <= case.tolerance


def test_the_continuum_model_solves_nu_049_and_refuses_beyond_the_measured_range():
    case = next(c for c in forward_cases() if c.name.startswith("nu=0.49, continuum"))
    assert _run_forward(case)["verdict"] == "ok"
    case.scene["material"]["poissons_ratio"] = 0.495
    record = _run_forward(case)
    assert record["verdict"] == "reported"
    assert "material.poissons_ratio: the continuum model is measured up to nu = 0.49" \
        in record["status"]
