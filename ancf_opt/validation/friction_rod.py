"""The rod of :mod:`.friction_subsegment`: the subsegment Cosserat rod of :mod:`.subsegment`
loaded by tendons whose every span carries its own tension, with the equations of one step
(the rod's consistency at the holes, each tendon's command and the capstan or stick
equation of each intermediate hole) and their solvers: the Anderson fixed point of the
holes for given tensions, and the damped Newton method with continuation in the
commands. The model and the method are described in :mod:`.friction_subsegment`.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import lu_factor, lu_solve


class FrictionSolveError(RuntimeError):
    """The equations of a step, or its stick/slip states, could not be solved."""


_HOLE_SCALE = 1e-3
"""The hole equations in mm (the tendon equations are in N)."""


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


class FrictionRod:
    """The robot's data and its batched residual and Jacobian: x rows of unknowns (holes
    of every tendon at stations 1 .. t_i, then its span tensions)."""

    def __init__(self, tendons, discs, axial_stiffness, bending_stiffness,
                 torsional_stiffness):
        self.discs = np.asarray(discs, dtype=float)
        if self.discs.ndim != 1 or len(self.discs) == 0 or np.any(np.diff(self.discs) <= 0) \
                or self.discs[0] <= 0:
            raise ValueError("discs: increasing positive arc positions expected")
        self.stations = np.concatenate([[0.0], self.discs])
        self.axial = float(axial_stiffness)
        self.stiffness = np.array([torsional_stiffness, bending_stiffness, bending_stiffness],
                                  dtype=float)
        self.local, self.ends, self.mu, self.ea = [], [], [], []
        for i, tendon in enumerate(tendons):
            y, z = tendon["hole"]
            matches = np.flatnonzero(np.abs(self.discs - tendon["termination"]) <= 1e-12)
            if len(matches) != 1:
                raise ValueError(f"tendons[{i}].termination: {tendon['termination']} is no "
                                 "disc's arc position")
            if not tendon["stiffness"] > 0 or not np.isfinite(tendon["stiffness"]):
                raise ValueError(f"tendons[{i}].stiffness: positive and finite expected")
            if tendon["mu"] < 0:
                raise ValueError(f"tendons[{i}].mu: non-negative expected")
            self.local.append(np.array([0.0, float(y), float(z)]))
            self.ends.append(int(matches[0]) + 1)
            self.mu.append(float(tendon["mu"]))
            self.ea.append(float(tendon["stiffness"]))
        self.reference = [self.stations[t] for t in self.ends]   # l_ref = s_{t_i}
        offset, self.hole_slices = 0, []
        for t in self.ends:
            self.hole_slices.append(slice(offset, offset + 3 * t))
            offset += 3 * t
        self.tension_slices = []
        for t in self.ends:
            self.tension_slices.append(slice(offset, offset + t))
            offset += t
        self.size = offset

    # --- unknowns -------------------------------------------------------------------
    def unpack(self, x: np.ndarray):
        """holes[i] (nb, t_i + 1, 3) with the base hole, tensions[i] (nb, t_i)."""
        nb = x.shape[0]
        holes = [np.concatenate([np.broadcast_to(p, (nb, 1, 3)),
                                 x[:, s].reshape(nb, -1, 3)], axis=1)
                 for p, s in zip(self.local, self.hole_slices)]
        return holes, [x[:, s] for s in self.tension_slices]

    def pack(self, holes, tensions) -> np.ndarray:
        x = np.empty(self.size)
        for i, (s, ts) in enumerate(zip(self.hole_slices, self.tension_slices)):
            x[s] = np.asarray(holes[i])[1:].ravel()
            x[ts] = tensions[i]
        return x

    # --- the rod ----------------------------------------------------------------------
    def poses(self, holes, tensions):
        """Positions (nb, N + 1, 3) and rotations (nb, N + 1, 3, 3) at every station of
        the rod loaded by the spans of the given holes and tensions."""
        nb = holes[0].shape[0] if holes else 1
        y = np.zeros((nb, 12))
        y[:, 3:] = np.eye(3).ravel()
        states = [y]
        for j in range(len(self.discs)):
            force, couple = np.zeros((nb, 3)), np.zeros((nb, 3))
            for i, end in enumerate(self.ends):
                if end >= j + 1:
                    a, b = holes[i][:, j], holes[i][:, j + 1]
                    d = b - a
                    e = d / np.linalg.norm(d, axis=1)[:, None]
                    pull = tensions[i][:, j][:, None] * e
                    force += pull
                    couple += _cross(b, pull)
            length = self.stations[j + 1] - self.stations[j]
            if not force.any() and not couple.any():      # unloaded: straight, unstretched
                y = y.copy()
                y[:, :3] += length * y[:, 3:].reshape(nb, 3, 3)[:, :, 0]
                states.append(y)
                continue
            stiffness, axial = self.stiffness, self.axial

            def rhs(s, flat, force=force, couple=couple):
                state = flat.reshape(nb, 12)
                r, rot = state[:, :3], state[:, 3:].reshape(nb, 3, 3)
                d1 = rot[:, :, 0]
                moment = _cross(r, force) - couple            # m = -sum T (P - r) x e
                u = np.einsum("bji,bj->bi", rot, moment) / stiffness
                eps = -np.einsum("bi,bi->b", d1, force) / axial   # n = -sum T e
                hat = np.zeros((nb, 3, 3))
                hat[:, 0, 1], hat[:, 0, 2], hat[:, 1, 2] = -u[:, 2], u[:, 1], -u[:, 0]
                hat[:, 1, 0], hat[:, 2, 0], hat[:, 2, 1] = u[:, 2], -u[:, 1], u[:, 0]
                out = np.empty((nb, 12))
                out[:, :3] = (1.0 + eps)[:, None] * d1
                out[:, 3:] = (rot @ hat).reshape(nb, 9)
                return out.ravel()

            solution = solve_ivp(rhs, (self.stations[j], self.stations[j + 1]), y.ravel(),
                                 method="DOP853", rtol=1e-12, atol=1e-15)
            if not solution.success:
                raise FrictionSolveError(f"rod IVP: {solution.message}")
            y = solution.y[:, -1].reshape(nb, 12)
            states.append(y)
        states = np.stack(states, axis=1)
        return states[:, :, :3], states[:, :, 3:].reshape(nb, -1, 3, 3)

    def placed(self, positions, rotations):
        """The holes the rod puts there: [(nb, t_i + 1, 3)] per tendon."""
        return [positions[:, :t + 1] + np.einsum("bkij,j->bki", rotations[:, :t + 1], p)
                for p, t in zip(self.local, self.ends)]

    # --- the tendons ------------------------------------------------------------------
    def tendon(self, i: int, holes: np.ndarray, tensions: np.ndarray) -> dict:
        """Span lengths, unstretched lengths, m_k (k = 0 .. t - 1), wrap angles (k = 1 ..
        t - 1) of tendon i, batched."""
        d = holes[:, 1:] - holes[:, :-1]
        lengths = np.linalg.norm(d, axis=2)
        e = d / lengths[:, :, None]
        unstretched = lengths / (1.0 + tensions / self.ea[i])
        behind = np.cumsum(unstretched[:, ::-1], axis=1)[:, ::-1]
        c = _cross(e[:, :-1], e[:, 1:])
        wraps = np.arctan2(np.linalg.norm(c, axis=2), np.einsum("bki,bki->bk", e[:, :-1],
                                                                 e[:, 1:]))
        return {"lengths": lengths, "unstretched": unstretched, "behind": behind,
                "wraps": wraps}

    def residual(self, x: np.ndarray, spec: dict) -> np.ndarray:
        """The equations (nb, size) at rows x (nb, size) for ``spec``: states[i] (list of
        "stick" / "in" / "out", k = 1 .. t_i - 1), commands[i] = (kind, value), previous[i]
        (m_k of the previous step, k = 0 .. t_i - 1)."""
        holes, tensions = self.unpack(x)
        positions, rotations = self.poses(holes, tensions)
        placed = self.placed(positions, rotations)
        nb = x.shape[0]
        rows = [(placed[i][:, 1:] - holes[i][:, 1:]).reshape(nb, -1) / _HOLE_SCALE
                for i in range(len(self.ends))]
        for i in range(len(self.ends)):
            rows.append(self._tendon_rows(i, holes[i], tensions[i], spec))
        return np.concatenate(rows, axis=1)

    def _tendon_rows(self, i, holes, tensions, spec):
        g = self.tendon(i, holes, tensions)
        kind, value = spec["commands"][i]
        scale = self.ea[i] / self.reference[i]   # N per m of tendon
        out = np.empty_like(tensions)
        if kind == "tension":
            out[:, 0] = tensions[:, 0] - value
        else:
            out[:, 0] = (g["behind"][:, 0] - (self.reference[i] - value)) * scale
        for k, state in enumerate(spec["states"][i], start=1):
            if state == "stick":
                out[:, k] = (g["behind"][:, k] - spec["previous"][i][k]) * scale
            else:
                sign = 1.0 if state == "in" else -1.0
                out[:, k] = tensions[:, k - 1] - tensions[:, k] * np.exp(
                    sign * self.mu[i] * g["wraps"][:, k - 1])
        return out

    def jacobian(self, x: np.ndarray, spec: dict):
        """(residual (size,), forward-difference Jacobian (size, size)) at x."""
        steps = np.empty(self.size)
        for s in self.hole_slices:
            steps[s] = 1e-8
        for s in self.tension_slices:
            steps[s] = 1e-8 * np.maximum(1.0, np.abs(x[s]))
        rows = np.vstack([x, x + np.diag(steps)])
        values = self.residual(rows, spec)
        return values[0], ((values[1:] - values[0]) / steps[:, None]).T


# --- the solvers --------------------------------------------------------------------
def anderson_holes(rod: FrictionRod, tensions, tolerance=1e-13, max_iterations=300):
    """Holes (the fixed point of :mod:`.subsegment`, Anderson-mixed) for fixed span
    tensions [(t_i,)]: the unknowns x (size,)."""
    straight = [np.array([p + s * np.array([1.0, 0.0, 0.0])
                          for s in rod.stations[:t + 1]])
                for p, t in zip(rod.local, rod.ends)]
    x = rod.pack(straight, tensions)
    holes_part = np.zeros(rod.size, dtype=bool)
    for s in rod.hole_slices:
        holes_part[s] = True
    history = []
    for _ in range(max_iterations):
        holes, ts = rod.unpack(x[None])
        placed = rod.placed(*rod.poses(holes, ts))
        new = x.copy()
        for i, s in enumerate(rod.hole_slices):
            new[s] = placed[i][0, 1:].ravel()
        residual = (new - x)[holes_part]
        if np.max(np.abs(residual)) <= tolerance:
            return new
        history.append((x[holes_part].copy(), residual))
        history = history[-8:]
        if len(history) > 1:
            xs = np.array([h for h, _ in history])
            fs = np.array([f for _, f in history])
            gamma = np.linalg.lstsq(np.diff(fs, axis=0).T, fs[-1], rcond=None)[0]
            step = xs[-1] + fs[-1] - (np.diff(xs, axis=0) + np.diff(fs, axis=0)).T @ gamma
        else:
            step = new[holes_part]
        x = x.copy()
        x[holes_part] = step
    raise FrictionSolveError("the hole positions did not converge (fixed point)")


def newton(rod: FrictionRod, x: np.ndarray, spec: dict,
           max_iterations: int = 40) -> np.ndarray:
    """The solution of rod.residual(x) = 0 from x: Newton's method, damped by the natural
    monotonicity test (a step is taken when the simplified Newton correction at the
    new point, with the old Jacobian, is shorter than the step; else it is halved)."""
    values, jacobian = rod.jacobian(x, spec)
    for _ in range(max_iterations):
        if not np.all(np.isfinite(jacobian)) or not np.all(np.isfinite(values)):
            raise FrictionSolveError("Newton: a non-finite residual or Jacobian")
        factors = lu_factor(jacobian)
        step = -lu_solve(factors, values)
        if _small(rod, step):
            return x + step
        size = _norm(rod, step)
        scale = 1.0
        while True:
            trial = x + scale * step
            try:
                trial_values = rod.residual(trial[None], spec)[0]
                simplified = _norm(rod, lu_solve(factors, trial_values))
            except (FrictionSolveError, FloatingPointError):
                simplified = np.nan
            if np.isfinite(simplified) and simplified < (1.0 - scale / 4) * size \
                    or np.isfinite(simplified) and simplified <= 1e-13:
                break
            scale /= 2
            if scale < 1e-4:
                raise FrictionSolveError("Newton: the damping failed")
        x = trial
        values, jacobian = rod.jacobian(x, spec)
    raise FrictionSolveError("Newton: no convergence")


def _norm(rod: FrictionRod, step):
    """Max norm of an update, holes in mm and tensions in N."""
    holes = max(np.max(np.abs(step[s])) for s in rod.hole_slices) / _HOLE_SCALE
    return max(holes, max(np.max(np.abs(step[s])) for s in rod.tension_slices))


def _small(rod: FrictionRod, step):
    holes = max(np.max(np.abs(step[s])) for s in rod.hole_slices)
    tensions = max(np.max(np.abs(step[s])) for s in rod.tension_slices)
    return holes <= 1e-13 and tensions <= 1e-11


def solve(rod: FrictionRod, x, spec, start_commands, depth=0):
    """Newton on ``spec`` from x; on failure the commands are reached by continuation
    from ``start_commands`` (those x nearly solves)."""
    try:
        return newton(rod, x, spec)
    except FrictionSolveError:
        if depth >= 8:
            raise
    middle = [(kind, 0.5 * (a + b)) for (kind, a), (_, b) in
              zip(spec["commands"], start_commands)]
    x = solve(rod, x, {**spec, "commands": middle}, start_commands, depth + 1)
    return solve(rod, x, spec, middle, depth + 1)
