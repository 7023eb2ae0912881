"""Where a friction step's Newton iteration starts: the direction each cable is pulled
(which way a straight cable's holes slide), a start on that sliding branch with the
pieces at their lengths, and the commands halfway (a step halved). A start inside the cone (every hole sticking) would lock the pieces at
their last lengths and send the first Newton step far off (measured: the semismooth
residual then grows along every halving)."""
from __future__ import annotations

import dataclasses

import numpy as np

from .chain import Chain


def pull_direction(chain: Chain, state, u: np.ndarray, by_length: dict) -> str:
    """"in" when the command pulls harder than the last step's (``state``, a
    :class:`.results.ChainState`), else "out"; ``by_length`` the length commands by cable."""
    command = by_length.get(chain.cable)
    if command is not None:
        return "in" if command.free_length < np.sum(state.unstretched) else "out"
    return "in" if u[chain.slots[0]] >= state.tensions[0] else "out"


def start_tensions(chain: Chain, state, u: np.ndarray, by_length: dict) -> np.ndarray:
    """A by-length chain starts from its last tensions; a by-tension one from its last
    distribution scaled to the new command (uniform from none)."""
    if chain.cable in by_length:
        return state.tensions.copy()
    command = u[chain.slots[0]]
    if state.tensions[0] > 0:
        return state.tensions * (command / state.tensions[0])
    return np.full(chain.n_pieces, command)


def sliding_start(steps, z: np.ndarray, ties: list[str], forward) -> np.ndarray:
    """z (2 n_T,) of ``steps`` (a :class:`.step.FrictionSteps`) with each chain's tensions
    by the capstan law from its first piece's in the direction ``ties`` gives, at the
    wraps of ``forward``, and its unstretched lengths such that every piece is at its
    length (by tension) or the commanded free length shared in proportion (by length)."""
    z = z.copy()
    n_t = steps.n_tensions
    for chain, start, tie, ea, mu in zip(steps.chains, steps.offsets, ties, steps.stiffness,
                                         steps.friction):
        idx = np.arange(start, start + chain.n_pieces)
        lengths, wraps, _ = chain.evaluate(forward.nodal_coordinates, False)
        sign = -1.0 if tie == "in" else 1.0
        z[idx[1:]] = z[idx[0]] * np.exp(sign * mu * np.cumsum(wraps))
        command = steps.by_length.get(chain.cable)
        if command is None:
            z[n_t + idx] = lengths / (1 + z[idx] / ea)
        else:   # the new free length shared in proportion: every hole slides the same way
            z[n_t + idx] *= command.free_length / np.sum(z[n_t + idx])
    return z


def halfway(chains, by_length: dict, u: np.ndarray, previous) -> tuple[np.ndarray, dict]:
    """u and the length commands halfway between the ``chains``' last commands (T_0, the
    free length of ``previous``) and these (every other load as given)."""
    half, commands = u.copy(), {}
    for chain, state in zip(chains, previous):
        command = by_length.get(chain.cable)
        if command is None:
            half[chain.slots[0]] = 0.5 * (u[chain.slots[0]] + state.tensions[0])
        else:
            free = 0.5 * (command.free_length + float(np.sum(state.unstretched)))
            commands[chain.cable] = dataclasses.replace(
                command, displacement=command.rest_length - free)
    return half, commands
