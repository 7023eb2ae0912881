"""Calibration with tendon friction (issue 37): the rows of a pattern walked with the
stick/slip history, and the exact derivatives carried along it (against central
differences of the whole walk), mu among the parameters."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from ancf_opt.calibration.measurements import Measurements
from ancf_opt.calibration.parameters import Parameter, values_of
from ancf_opt.calibration.predict import Predictor
from ancf_opt.calibration.synthetic import ROBOT
from ancf_opt.scene.read import parse_scene

MU = 0.2


def _scene(friction: float = MU):
    data = copy.deepcopy(ROBOT)
    for cable in data["cables"]:
        cable["friction"] = friction
    return parse_scene(data)


def _rows() -> Measurements:
    """Two patterns, each out and back: c0 and c3 reeled in and paid out again [m]."""
    reel = [(0.5, 0.2), (1.0, 0.5), (0.6, 0.3), (0.3, 0.1), (0.4, 0.6), (0.8, 0.9), (0.5, 0.4)]
    commands = np.zeros((len(reel), 6))
    commands[:, 0], commands[:, 3] = np.array(reel).T * 1e-3
    return Measurements(commands, np.full((len(reel), 1, 3), np.nan),
                        ("a",) * 4 + ("b",) * 3, "test")


PARAMETERS = (
    Parameter("youngs_modulus", "youngs_modulus", tuple(range(10)), 1e10, 1e11),
    Parameter("motor_zero[c0]", "motor_zero", (0,), -2e-3, 2e-3),
    Parameter("tendon_stiffness[c3]", "tendon_stiffness", (3,), 100.0, 2000.0),
    Parameter("tendon_friction", "tendon_friction", tuple(range(6)), 0.0, 1.0),
    Parameter("tracker_translation.x", "tracker_translation", (0,), -0.01, 0.01),
)
STEPS = (1e-6 * 50e9, 1e-8, 1e-3, 1e-6, 1e-7)
"""Central-difference steps, one per parameter [its unit]."""


@pytest.fixture(scope="module")
def predicted():
    predictor = Predictor(_scene(), PARAMETERS, by_length=True)
    values = predictor.scene_values()
    return predictor, values, predictor.predict(values, _rows())


def test_the_rows_with_friction_carry_their_history(predicted):
    """Every row converged; the same command out and back (c0 at 0.5 mm then at 0.6 and
    0.3 on the way back) is a different tip, and mu = 0 is the frictionless prediction."""
    predictor, values, prediction = predicted
    assert prediction.converged.all()
    plain = Predictor(_scene(0.0), PARAMETERS[:3], by_length=True)
    no_friction = plain.predict(plain.scene_values(), _rows(), jacobian=False)
    moved = np.linalg.norm(prediction.positions - no_friction.positions, axis=2)
    assert moved.max() > 5e-5
    zero = predictor.predict(values.with_entries("tendon_friction", tuple(range(6)), 0.0),
                             _rows(), jacobian=False)
    np.testing.assert_allclose(zero.positions, no_friction.positions, atol=1e-10)


def test_the_derivatives_through_the_history_are_exact(predicted):
    """d(marker)/d(theta) of every row, the stick/slip history carried along each
    pattern, against central differences of the whole walk (1e-6 of each column's
    largest entry)."""
    predictor, values, prediction = predicted
    _against_central_differences(predictor, values, _rows(), PARAMETERS, STEPS, prediction)


def _against_central_differences(predictor, values, rows, parameters, steps, prediction):
    """Each parameter's column of the prediction's Jacobian against central differences
    of the whole walk with the given steps: within 1e-6 of the column's largest entry."""
    x = np.array([values.entry(p.field, p.index) for p in parameters])
    for j, step in enumerate(steps):
        moved = []
        for sign in (1, -1):
            trial = x.copy()
            trial[j] += sign * step
            moved.append(predictor.predict(values_of(parameters, values, trial), rows,
                                           jacobian=False).positions)
        numeric = (moved[0] - moved[1]) / (2 * step)
        exact = prediction.jacobian[..., j]
        scale = np.max(np.abs(exact))
        assert scale > 0, parameters[j].name
        assert np.max(np.abs(numeric - exact)) <= 1e-6 * scale, parameters[j].name


@pytest.mark.slow
def test_a_fit_recovers_the_friction_coefficient(tmp_path):
    """Synthetic rows of the two-segment robot with mu = 0.15 at every hole (30 rows in
    patterns of ten, each walked with its history; 0.01 mm noise): mu and a segment's E
    fitted from mu = 0.05 come back within three standard errors."""
    from ancf_opt.calibration.read import load_calibration
    from ancf_opt.calibration.run import run_calibration
    from ancf_opt.calibration.synthetic import calibration_scene, write_rows, write_scene
    cables = [c["name"] for c in ROBOT["cables"]]
    parameters = [{"kind": "tendon_friction", "cables": cables, "shared": True,
                   "bounds": [0.0, 1.0]},
                  {"kind": "youngs_modulus", "between": [0.0, 0.1], "bounds": [1e10, 1e11]}]
    data = calibration_scene(parameters, sigma=1e-5)
    for cable in data["cables"]:
        cable["friction"] = 0.05
    path = write_scene(tmp_path, data)
    true = {f"tendon_friction[{', '.join(cables)}]": 0.15, "youngs_modulus[0:0.1 m]": 45e9}
    write_rows(tmp_path / "train.csv", path, 30, 1, noise=1e-5, true=true)
    write_rows(tmp_path / "validation.csv", path, 10, 2, noise=1e-5, true=true)
    calibration = load_calibration(path)
    run = run_calibration(calibration, progress=lambda line: None)
    fit = run.fit
    for parameter, value, error in zip(calibration.parameters, fit.values, fit.standard_errors):
        assert abs(value - true[parameter.name]) <= 3 * error, parameter.name
    assert abs(fit.values[0] - 0.15) < 0.01


def test_the_derivatives_by_tension_are_exact():
    """The same robot commanded by tension (c0 and c3 pulled, out and back; the others at
    zero tension): pretension, mu and E against central differences of the walk."""
    data = copy.deepcopy(ROBOT)
    for cable in data["cables"]:
        cable.pop("displacement")
        cable.update(friction=MU, tension=0.0)
    scene = parse_scene(data)
    parameters = (PARAMETERS[0], PARAMETERS[3],
                  Parameter("pretension[c0]", "pretension", (0,), 0.0, 5.0))
    steps = (STEPS[0], STEPS[3], 1e-5)
    rows = _rows()
    rows = Measurements(np.where(rows.commands > 0, rows.commands * 3e3, 0.0),
                        rows.positions, rows.patterns, "test")
    predictor = Predictor(scene, parameters, by_length=False)
    values = predictor.scene_values()
    prediction = predictor.predict(values, rows)
    assert prediction.converged.all()
    _against_central_differences(predictor, values, rows, parameters, steps, prediction)
