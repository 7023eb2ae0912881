"""The friction reference (validation/friction_subsegment.py): tendons with capstan
friction at the disc holes of the Rao benchmark robot, solved along tension and length
paths, against the frictionless subsegment model and the capstan law itself."""
import numpy as np
import pytest

from ancf_opt.validation.friction_subsegment import FRICTION_EXAMPLE, SlackTendonError, \
    friction_subsegment_path
from ancf_opt.validation.subsegment import subsegment_tendon_tip

# The reference's own checks run with the full set: tests/test_friction.py compares the
# toolkit with it in the default set.
pytestmark = pytest.mark.slow

EXAMPLE = FRICTION_EXAMPLE
TURN = 35.0
"""[deg] about the robot's axis."""


def _tendons(mu=None, turn=0.0):
    out = []
    for tendon in EXAMPLE["tendons"]:
        changed = dict(tendon)
        if mu is not None:
            changed["mu"] = mu
        if turn:
            y, z = tendon["hole"]
            c, s = np.cos(np.radians(turn)), np.sin(np.radians(turn))
            changed["hole"] = (c * y - s * z, s * y + c * z)
        out.append(changed)
    return out


def _run(tendons, kind="tension"):
    return friction_subsegment_path(tendons, EXAMPLE["discs"], *EXAMPLE["stiffness"],
                                    EXAMPLE[f"{kind}_path"], command=kind)


@pytest.fixture(scope="module")
def rough():
    return _run(_tendons())


@pytest.fixture(scope="module")
def smooth():
    return _run(_tendons(mu=0.0))


def _rotation_x(degrees):
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_without_friction_the_tendons_pull_uniformly_and_the_tips_are_the_subsegment_models(
        smooth):
    references = {}
    for step, result in zip(EXAMPLE["tension_path"], smooth):
        for tension, values in zip(step, result["tensions"]):
            np.testing.assert_allclose(values, tension, rtol=0, atol=1e-12)
        key = tuple(step)
        if key not in references:
            references[key] = subsegment_tendon_tip(
                [(t, tendon["termination"], tendon["hole"])
                 for t, tendon in zip(step, EXAMPLE["tendons"])],
                EXAMPLE["discs"], *EXAMPLE["stiffness"])
        assert np.max(np.abs(result["tip"] - references[key])) <= 1e-9, \
            (step, result["tip"], references[key])
    assert np.linalg.norm(smooth[3]["tip"] - [0.4, 0.0, 0.0]) > 0.1   # it bends a lot


def _wraps(holes):
    e = np.diff(holes, axis=0)
    e /= np.linalg.norm(e, axis=1)[:, None]
    return np.arctan2(np.linalg.norm(np.cross(e[:-1], e[1:]), axis=1),
                      np.einsum("ki,ki->k", e[:-1], e[1:]))


def test_sliding_holes_follow_the_capstan_law_and_sticking_ones_stay_in_its_cone(rough):
    seen = set()
    previous = None
    for number, result in enumerate(rough):
        for i, tendon in enumerate(EXAMPLE["tendons"]):
            tensions, states = result["tensions"][i], result["states"][i]
            wraps = _wraps(result["holes"][i])
            np.testing.assert_allclose(result["wraps"][i], wraps, rtol=0, atol=1e-12)
            assert len(states) == len(tensions) - 1 == len(wraps)
            assert np.all(wraps > 1e-3)                 # the holes really wrap
            behind = np.cumsum(result["unstretched"][i][::-1])[::-1]
            before = (np.cumsum(previous[i][::-1])[::-1] if previous is not None else
                      tendon["termination"] - np.concatenate([[0.0], EXAMPLE["discs"]])
                      [:len(tensions)])
            moved = (behind - before)[1:]
            ratio = tensions[:-1] / tensions[1:]
            capacity = np.exp(tendon["mu"] * wraps)
            for k, state in enumerate(states):
                seen.add(state)
                where = (number, i, k + 1, state, ratio[k], capacity[k], moved[k])
                if state == "in":
                    assert abs(ratio[k] - capacity[k]) <= 1e-10 and moved[k] < 0, where
                elif state == "out":
                    assert abs(ratio[k] - 1 / capacity[k]) <= 1e-10 and moved[k] > 0, where
                else:
                    assert state == "stick", where
                    assert 1 / capacity[k] - 1e-10 <= ratio[k] <= capacity[k] + 1e-10, where
                    assert abs(moved[k]) <= 1e-12, where
        previous = result["unstretched"]
    assert seen == {"in", "out", "stick"}


def test_friction_makes_the_way_back_differ_from_the_way_out(rough, smooth):
    fractions = EXAMPLE["tension_fractions"]
    out, back = fractions.index(0.5), len(fractions) - 1 - fractions[::-1].index(0.5)
    assert out < back
    assert np.linalg.norm(rough[out]["tip"] - rough[back]["tip"]) > 1e-3
    assert np.linalg.norm(smooth[out]["tip"] - smooth[back]["tip"]) <= 1e-9


def test_turned_tendons_turn_the_tips_and_keep_the_stick_slip_states(rough):
    turned = _run(_tendons(turn=TURN))
    rotation = _rotation_x(TURN)
    for plain, result in zip(rough, turned):
        assert np.max(np.abs(result["tip"] - rotation @ plain["tip"])) <= 1e-9
        assert result["states"] == plain["states"]
        for a, b in zip(result["tensions"], plain["tensions"]):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_the_length_path_keeps_the_tendons_taut_and_reels_what_it_is_told():
    result = _run(_tendons(), "length")
    assert len(result) == len(EXAMPLE["length_path"])
    assert all(np.all(t > 0) for t in result[0]["tensions"])
    for step, values in zip(EXAMPLE["length_path"], result):
        np.testing.assert_allclose(values["reeled"], step, rtol=0, atol=1e-12)
        assert all(np.all(t > 0) for t in values["tensions"])
    assert np.linalg.norm(max((r["tip"] for r in result), key=lambda t: -t[0])
                          - [0.4, 0.0, 0.0]) > 0.1


def test_paying_a_tendon_out_of_the_straight_robot_is_refused_as_slack():
    with pytest.raises(SlackTendonError, match="slack"):
        friction_subsegment_path(_tendons(), EXAMPLE["discs"], *EXAMPLE["stiffness"],
                                 [[-1e-3, 1e-3]], command="length")
