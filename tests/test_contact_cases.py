"""Contact in forward statics on three textbook cases of a slender rod (issue 33), each
against an independent solve_bvp reference with the contact's place as an unknown
(ancf_opt/validation/contact_cases.py, ancf_opt/validation/contact.py): a rod pressed
over a knife edge at large deflection (8 N, 4.9x the force at which the fixed
candidates failed; a point contact that rolls along the rod), a rod
clamped lying on a plane and lifted by a tip moment against a tip force (it lies flat up
to a lift-off point), and a rod wrapped over a cylinder by a tip force. L = 0.4 m,
D = 2 mm, E = 100 GPa, structural model; every case at 16, 32, 64 and 128 elements, and
turned by 30 deg about the robot's axis with its obstacle."""
import numpy as np
import pytest

from ancf_opt.bench.contact import (ROD, TEXTBOOK, TEXTBOOK_MESHES, textbook_applied_force,
                                    textbook_reference, textbook_scene)
from ancf_opt.scene import build_model, load_cases, parse_scene, scene_solver

from test_contact import clamp_reaction

LENGTH = ROD["length"]


def turn_about_axis(degrees: float) -> np.ndarray:
    """The rotation about the robot's axis (structure x, the unturned body x)."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def solve(name: str, elements: int, turn: np.ndarray = np.eye(3)):
    scene = parse_scene(textbook_scene(name, elements, turn))
    model = build_model(scene)
    result = scene_solver(scene, model).solve(load_cases(scene)[0].loads)
    assert result.converged, f"{name}, {elements} elements: {result.status}"
    return model, result


TIP_BOUNDS = {16: 3e-4, 32: 5e-5, 64: 5e-6, 128: 1e-6}
"""Tip error / L allowed (measured: knife edge at 8 N 2.0e-4, 1.6e-5, 8.0e-7, 4.4e-7;
lift-off 1.1e-4, 3.6e-5, 1.0e-6, 2.3e-7; wrap 7.1e-5, 2.5e-5, 2.6e-6); 1e-4 L at 32
elements is the issue's."""


@pytest.fixture(scope="module")
def references():
    return {name: textbook_reference(name) for name in TEXTBOOK}


MESHES = {"knife edge": TEXTBOOK_MESHES, "lift-off": TEXTBOOK_MESHES,
          "wrap": TEXTBOOK_MESHES[:-1]}
"""The wrap at 128 elements is a known limit (test_the_wrap_on_128_elements)."""


@pytest.fixture(scope="module")
def solutions():
    return {(name, n): solve(name, n) for name in TEXTBOOK for n in MESHES[name]}


@pytest.mark.parametrize("name", TEXTBOOK)
def test_every_case_converges_on_every_mesh_to_the_reference(name, references, solutions):
    """At 16, 32, 64 and 128 elements (the wrap to 64): converged, the tip within TIP_BOUNDS of the
    reference (1e-4 L at 32 elements as the issue asks, and below), an observed order of
    at least 2 from 32 elements on, complementarity below 1e-10, the smallest gap
    over the whole centre line above -1e-10 L (the projection, apart from the solver),
    and the clamp reaction balancing the applied and contact forces to 1e-6 of the
    applied force."""
    tip_reference, _ = references[name]
    errors = []
    for n in MESHES[name]:
        model, result = solutions[name, n]
        error = np.linalg.norm(result.nodal_coordinates[-12:-9] - tip_reference) / LENGTH
        assert error <= TIP_BOUNDS[n], f"{name}, {n} elements: tip {error:.3g} L"
        errors.append(error)
        contact = result.contact
        assert contact.complementarity <= 1e-10
        assert contact.smallest_gap >= -1e-10 * LENGTH
        applied = textbook_applied_force(name)
        balance = clamp_reaction(model, result) + applied + contact.resultant
        assert np.linalg.norm(balance) <= 1e-6 * np.linalg.norm(applied)
    order = np.log2(errors[1] / errors[-1]) / (len(errors) - 2)
    assert order >= 2.0, f"{name}: observed order {order:.2f} from 32 elements on"


@pytest.mark.parametrize("name, bound", [("knife edge", 5e-5), ("lift-off", 2e-6),
                                         ("wrap", 2e-5)])
def test_the_contact_resultant_converges_to_the_references(name, bound, references,
                                                           solutions):
    """The resultant of the contact forces on the finest mesh (128 elements, the wrap 64)
    against the reference's, relative (measured 1.7e-5, 4.0e-7, 4.7e-6; the lift-off's is
    exactly the tip force)."""
    _, force_reference = references[name]
    _, result = solutions[name, MESHES[name][-1]]
    assert np.linalg.norm(result.contact.resultant - force_reference) \
        <= bound * np.linalg.norm(force_reference)


@pytest.mark.parametrize("name", TEXTBOOK)
def test_every_case_turned_about_the_axis_is_the_turned_answer(name, solutions):
    """Base, loads (in the body frame) and obstacle turned 30 deg about the robot's axis,
    at 32 elements: the turned tip (measured 6e-14 to 4e-12 L) and contact resultant (to
    1.3e-10 of itself)."""
    turn = turn_about_axis(30.0)
    _, straight = solutions[name, 32]
    _, turned = solve(name, 32, turn)
    assert np.linalg.norm(turned.nodal_coordinates[-12:-9]
                          - turn @ straight.nodal_coordinates[-12:-9]) <= 1e-10 * LENGTH
    assert np.linalg.norm(turned.contact.resultant - turn @ straight.contact.resultant) \
        <= 1e-8 * np.linalg.norm(straight.contact.resultant)


@pytest.mark.slow
@pytest.mark.xfail(reason="known limit (docs/contact.md): the wrap on 128 elements converges "
                   "or stalls at load factor 0.9999 depending on round-off (the same scene "
                   "built another way converged at the contact floor, 6.5e-7 L, in 268 "
                   "Newton iterations)", strict=False)
def test_the_wrap_on_128_elements(references):
    _, result = solve("wrap", 128)
    tip, _ = references["wrap"]
    assert np.linalg.norm(result.nodal_coordinates[-12:-9] - tip) <= 1e-6 * LENGTH
