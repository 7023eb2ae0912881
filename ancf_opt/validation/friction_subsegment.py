"""An independent reference for tendons with Coulomb (capstan) friction at the disc holes:
the subsegment Cosserat rod of :mod:`.subsegment`, every tendon span with its own tension,
solved quasi-statically along a path of commands. No ANCF code is used.

The model
---------
The backbone is the clamped, initially straight, unshearable, extensible Kirchhoff rod of
:mod:`.subsegment` (body x along it, m = R diag(GJ, EI, EI) u, n . R e1 = EA eps). Rigid
discs sit at arc positions s_1 < ... < s_N (station 0 is the base). Tendon i has its hole
at (0, y_i, z_i) in every section; its hole points are P_k = r(s_k) + R(s_k) (0, y_i, z_i),
k = 0 .. t_i (t_i: its termination disc), and its span k (P_k -> P_{k+1}, length l_k,
direction e_k) carries its own tension T_k. Cut at s in span j's interval, the distal free
body carries per running tendon the pull of that tendon's span j only:
n(s) = -sum T_j e_j, m(s) = -sum T_j (P_{j+1} - r(s)) x e_j (the discs then receive the
differences of the span pulls, friction included). The tendon is elastic: the unstretched
length of span k is lambda_k = l_k / (1 + T_k / EA_c), and m_k = sum_{j >= k} lambda_j is
the unstretched tendon between hole k and the termination. At the intermediate holes
k = 1 .. t_i - 1 Coulomb friction acts with the capstan law over the wrap angle
theta_k = atan2(|e_{k-1} x e_k|, e_{k-1} . e_k): with Dm_k the change of m_k over the step,
"in" (Dm_k < 0, tendon drawn towards the base): T_{k-1} = T_k exp(+mu theta_k);
"out" (Dm_k > 0): T_{k-1} = T_k exp(-mu theta_k); "stick" (Dm_k = 0): T_{k-1} / T_k within
[exp(-mu theta_k), exp(+mu theta_k)]. No friction at the base hole nor at the termination.
A tendon is commanded per step either by its tension T_0 ("tension") or by its motor's
displacement D ("length": m_0 = s_{t_i} - D, D > 0 reeled in). Before the first step the
robot is straight, every tendon unloaded and snug (lambda_k = s_{k+1} - s_k).

The method (an active set, no semismooth Newton)
------------------------------------------------
Per step, for a guessed state of every intermediate hole (stick / in / out; those of the
previous step, all "in" on the first), the smooth equations are solved by Newton's method
on one system whose unknowns are all the hole positions P_{i,k} (k >= 1) and all span
tensions T_{i,k}; the unstretched lengths follow from l_k and T_k. Its equations are the
rod's consistency (the holes must be where the rod, integrated with these holes and
tensions, puts them: P = r(s_k) + R(s_k) p, the fixed point of :mod:`.subsegment` written
as equations) and, per tendon, its command and one equation per intermediate hole: the
capstan equality of its sliding direction, or m_k = m_k(previous step) when it sticks.
The rod is integrated span by span with scipy's DOP853 (rtol 1e-12, atol 1e-15) as in
:mod:`.subsegment`; the Jacobian is by forward differences (steps 1e-8 m, 1e-8 N), all its
columns integrated together as one batched initial-value problem (one step sequence for
all, so the differences carry no step-size noise). Newton is damped by the natural
monotonicity test (a step is halved until the simplified correction at the new point, with
the old Jacobian, is shorter) and stops when its update is below 1e-13 m and 1e-11 N. On
the first step a tension command's guess is that tension on every span with the holes of
the :mod:`.subsegment` Anderson fixed point (a length command's: the straight, unloaded
robot); should Newton fail, the commands are reached by continuation from the previous
step's (the same equations, so it does not change the result). The rod, these equations
and their solvers are in :mod:`.friction_rod`; this module holds the stick/slip states
and the path.

The solution is then checked: a sticking hole whose T_{k-1} left the cone
[exp(-mu theta_k) T_k, exp(mu theta_k) T_k] (by more than CONE_TOLERANCE T_k) becomes "in"
or "out" by the side it left; a sliding hole whose Dm_k has the wrong sign (by more than
DM_TOLERANCE) becomes "stick"; all of them flip together, a sticking hole that starts to
slide taking the unflagged sticking holes distal to it along (a slip front runs from the
base); the step is solved again from the last solution. Should a set of states repeat,
the flips are made without the run, then only the most violated one. With mu = 0 the cone
is a point and "in" and "out" are one equation: every hole slides and is named by the
sign of Dm_k. Only a consistent solution with a span at T <= 0 raises
:class:`SlackTendonError` (a trial set may pass through one). At the example's
tension reversal (step 5) the other places of B's slip front were checked to be
inconsistent, but uniqueness of the quasi-static solution is not proven.

The reported state of a hole is "stick" when |Dm_k| <= DM_TOLERANCE and T_{k-1} lies
strictly inside the cone (by CONE_TOLERANCE), otherwise the sign of Dm_k names it ("in"
for Dm_k < 0); a hole with |Dm_k| <= DM_TOLERANCE on the cone's boundary keeps its solved
state (this happens: holes distal to a sticking one keep their previous tensions, so they
stay on the boundary they slid along, to about 1e-13, with Dm_k ~ 1e-17 m). DM_TOLERANCE =
1e-12 m is well above the solver's accuracy on m (about 1e-16 m) and far below the slides
of the example (a micrometre and more); CONE_TOLERANCE = 1e-9 well above the ~1e-13 to
which a frozen hole's ratio is reproduced and far below the example's violations (1e-3
and more).
"""
from __future__ import annotations

import numpy as np

from .friction_rod import FrictionRod, FrictionSolveError, anderson_holes, newton, solve
from .subsegment import RAO_ROBOT, rao_stiffness

DM_TOLERANCE = 1e-12
"""|Dm_k| [m] up to which a hole counts as not having moved."""
CONE_TOLERANCE = 1e-9
"""How far (relative to T_k) a sticking hole's T_{k-1} may lie outside its cone."""


class SlackTendonError(RuntimeError):
    """A solution needs a tendon span at zero or negative tension (no slack handling)."""


def _classify(robot: FrictionRod, x: np.ndarray, spec: dict):
    """Per tendon: the geometry of the solution, its Dm_k and the holes that break the
    guessed states: (info, [(i, k, new state, violation)])."""
    holes, tensions = robot.unpack(x[None])
    info, bad = [], []
    for i in range(len(robot.ends)):
        g = {key: value[0] for key, value in robot.tendon(i, holes[i], tensions[i]).items()}
        t = tensions[i][0]
        g["tensions"] = t.copy()
        g["moved"] = g["behind"] - spec["previous"][i]
        info.append(g)
        for k, state in enumerate(spec["states"][i], start=1):
            limit = robot.mu[i] * g["wraps"][k - 1]
            moved = g["moved"][k]
            if robot.mu[i] == 0.0:
                continue                     # one equation for both directions
            if state == "stick":
                # T_{k-1} against the cone's ends, written for any signs (a trial set of
                # states may put a span at T <= 0; only a consistent one is refused)
                scale = max(abs(t[k]), 1e-300)
                above = (t[k - 1] - t[k] * np.exp(limit)) / scale
                below = (t[k] * np.exp(-limit) - t[k - 1]) / scale
                if above > CONE_TOLERANCE:
                    bad.append((i, k, "in", above))
                elif below > CONE_TOLERANCE:
                    bad.append((i, k, "out", below))
            elif state == "in" and moved > DM_TOLERANCE:
                bad.append((i, k, "stick", moved / 1e-6))
            elif state == "out" and moved < -DM_TOLERANCE:
                bad.append((i, k, "stick", -moved / 1e-6))
    if not bad:
        for i, g in enumerate(info):
            if np.any(g["tensions"] <= 0):
                raise SlackTendonError(
                    f"tendon {i}: span {int(np.argmin(g['tensions']))} at tension "
                    f"{g['tensions'].min():.6g} N (slack); the model needs every tendon taut")
    return info, bad


def _report_states(robot: FrictionRod, info, states):
    """The reported state of every intermediate hole (see the module's docstring)."""
    out = []
    for i, g in enumerate(info):
        names = []
        for k, solved in enumerate(states[i], start=1):
            moved = g["moved"][k]
            limit = robot.mu[i] * g["wraps"][k - 1]
            t = g["tensions"]
            inside = t[k] * np.exp(-limit) + CONE_TOLERANCE * t[k] < t[k - 1] \
                < t[k] * np.exp(limit) - CONE_TOLERANCE * t[k]
            if abs(moved) <= DM_TOLERANCE:
                names.append("stick" if inside else solved)
            else:
                names.append("in" if moved < 0 else "out")
        out.append(names)
    return out


def friction_subsegment_path(tendons, discs, axial_stiffness: float, bending_stiffness: float,
                             torsional_stiffness: float, path, command: str = "tension",
                             max_state_iterations: int = 30) -> list[dict]:
    """The robot with friction at the disc holes along ``path`` (see the module's
    docstring). ``tendons``: dicts {"hole": (y, z) [m], "termination": a disc's arc
    position [m], "mu": friction coefficient, "stiffness": EA_c [N]}; ``discs``: increasing
    arc positions [m], the last the tip; ``path``: steps, each one command per tendon
    (tension [N] for ``command="tension"``, motor displacement [m], positive reeled in,
    for ``"length"``). Returns per step {"tip": (3,) [m], "tensions": [(t_i,) [N] proximal
    to distal], "states": [["stick" / "in" / "out"] per hole k = 1 .. t_i - 1],
    "wraps": [(t_i - 1,) [rad]], "unstretched": [(t_i,) [m]], "holes": [(t_i + 1, 3) [m]],
    "reeled": [l_ref - m_0 [m]] (the motor's displacement), "state_iterations": int}."""
    if command not in ("tension", "length"):
        raise ValueError(f"command: 'tension' or 'length', not {command!r}")
    robot = FrictionRod(tendons, discs, axial_stiffness, bending_stiffness,
                        torsional_stiffness)
    count = len(robot.ends)
    previous = [robot.reference[i] - robot.stations[:t] for i, t in enumerate(robot.ends)]
    previous_commands = [(command, 0.0)] * count
    states = [["in"] * (t - 1) for t in robot.ends]
    x = None
    results = []
    for number, step in enumerate(path):
        values = [float(v) for v in step]
        if len(values) != count:
            raise ValueError(f"path[{number}]: {count} commands expected, not {len(values)}")
        commands = [(command, v) for v in values]
        if x is None:
            if command == "tension":
                if min(values) <= 0:
                    raise SlackTendonError(f"path[{number}]: a tension <= 0 (slack)")
                x = anderson_holes(robot, [np.full(t, v) for v, t in zip(values, robot.ends)])
            else:
                straight = [np.array([p + s * np.array([1.0, 0.0, 0.0])
                                      for s in robot.stations[:t + 1]])
                            for p, t in zip(robot.local, robot.ends)]
                x = robot.pack(straight, [np.zeros(t) for t in robot.ends])
        step_start, seen = x, set()
        for iteration in range(1, max_state_iterations + 1):
            spec = {"states": states, "commands": commands, "previous": previous}
            if iteration == 1:
                x = solve(robot, step_start, spec, previous_commands)
            else:     # from the last trial's solution, else again from the step's start
                try:
                    x = newton(robot, x, spec)
                except FrictionSolveError:
                    x = solve(robot, step_start, spec, previous_commands)
            info, bad = _classify(robot, x, spec)
            if not bad:
                break
            seen.add(_key(states))
            for flipped in (_flipped(states, bad, run=True), _flipped(states, bad),
                            _flipped(states, [max(bad, key=lambda b: b[3])])):
                if _key(flipped) not in seen:
                    break
            else:
                raise FrictionSolveError(f"path[{number}]: the stick/slip states cycle")
            states = flipped
        else:
            raise FrictionSolveError(f"path[{number}]: no consistent stick/slip states in "
                                     f"{max_state_iterations} solves")
        if any(mu == 0.0 for mu in robot.mu):     # mu = 0: named by the direction only
            states = [[("in" if m < 0 else "out") if m != 0 else state
                       for m, state in zip(g["moved"][1:], s)] if robot.mu[i] == 0 else s
                      for i, (g, s) in enumerate(zip(info, states))]
        holes, tensions = robot.unpack(x[None])
        positions, rotations = robot.poses(holes, tensions)
        results.append({
            "tip": positions[0, -1].copy(),
            "tensions": [g["tensions"] for g in info],
            "states": _report_states(robot, info, states),
            "wraps": [g["wraps"].copy() for g in info],
            "unstretched": [g["unstretched"].copy() for g in info],
            "holes": [h[0].copy() for h in holes],
            "reeled": [robot.reference[i] - g["behind"][0] for i, g in enumerate(info)],
            "state_iterations": iteration})
        previous = [g["behind"].copy() for g in info]
        previous_commands = commands
    return results


def _key(states):
    return tuple(tuple(s) for s in states)


def _flipped(states, bad, run=False):
    """The states with the inconsistent holes flipped; ``run``: a sticking hole that
    starts to slide takes the sticking holes distal to it along (a slip front runs from
    the base), unless they are inconsistent themselves."""
    out = [list(s) for s in states]
    named = {(i, k) for i, k, _, _ in bad}
    for i, k, new, _ in bad:
        out[i][k - 1] = new
        if run and states[i][k - 1] == "stick":
            for j in range(k + 1, len(states[i]) + 1):
                if states[i][j - 1] != "stick" or (i, j) in named:
                    break
                out[i][j - 1] = new
    return out


def _example() -> dict:
    length, count = RAO_ROBOT["length"], RAO_ROBOT["discs"]
    offset = RAO_ROBOT["tendon_offset"]
    discs = [round(length * k / count, 12) for k in range(1, count + 1)]
    tendons = [{"hole": (round(offset * np.cos(np.radians(a)), 15),
                         round(offset * np.sin(np.radians(a)), 15)),
                "termination": end, "mu": 0.2, "stiffness": 2000.0, "angle": a}
               for end, a in ((0.2, 90.0), (0.4, -30.0))]
    tension_fractions = [0.25, 0.5, 0.75, 1.0, 0.75, 0.5, 0.25]
    length_fractions = [0.25, 0.5, 0.75, 1.0, 0.75, 0.5]
    peak_tensions, peak_displacements = (4.0, 2.0), (6e-3, 3e-3)
    return {"tendons": tendons, "discs": discs, "stiffness": rao_stiffness(),
            "peak_tensions": peak_tensions, "tension_fractions": tension_fractions,
            "tension_path": [[f * t for t in peak_tensions] for f in tension_fractions],
            "peak_displacements": peak_displacements, "length_fractions": length_fractions,
            "length_path": [[f * d for d in peak_displacements] for f in length_fractions]}


FRICTION_EXAMPLE = _example()
"""The Rao benchmark robot (:data:`.subsegment.RAO_ROBOT`) with two tendons 10 mm out, A
at 90 deg ending at 0.2 m and B at -30 deg ending at the tip, mu = 0.2, EA_c = 2000 N:
"tendons" (for :func:`friction_subsegment_path`; "angle" [deg] is informative), "discs",
"stiffness" (EA, EI, GJ), "tension_path" (fractions "tension_fractions" of
"peak_tensions" [N]) and "length_path" (fractions "length_fractions" of
"peak_displacements" [m], both tendons staying taut)."""
