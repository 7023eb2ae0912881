"""The same rolling-up solved by Exudyn's planar ANCF cable element (ANCFCable2D, C++),
for ``ancf-opt bench forward``'s side-by-side timing (optional extra ``compare``).

Exudyn is another project's solver, used as a yardstick of speed at equal error, not as
an accuracy reference: both are checked against the exact circular arc.
"""
from __future__ import annotations

import importlib.util
import statistics
import time

import numpy as np

from ..validation.references import circular_arc_tip
from .common import DIAMETER, EI, LENGTH, YOUNG


def available() -> bool:
    """Whether Exudyn is installed (``pip install -e ".[compare]"``)."""
    return importlib.util.find_spec("exudyn") is not None


def rolling_up(elements: int, lam: float, repeats: int) -> dict:
    """Cold static solve of the tip moment lambda pi EI / L on ``elements`` ANCFCable2D
    elements (one load step, Exudyn's Newton to relative tolerance 1e-10): median wall
    time [ms] of ``repeats`` builds and solves' solve part, and the tip error / L."""
    import exudyn as exu
    from exudyn.beams import GenerateStraightLineANCFCable2D
    from exudyn.itemInterface import Cable2D, MarkerBodyRigid, Torque

    area = np.pi * DIAMETER**2 / 4
    times, error = [], None
    for _ in range(repeats):
        system = exu.SystemContainer()
        mbs = system.AddSystem()
        template = Cable2D(physicsMassPerLength=1200.0 * area, physicsBendingStiffness=EI,
                           physicsAxialStiffness=YOUNG * area, useReducedOrderIntegration=0)
        nodes, bodies = GenerateStraightLineANCFCable2D(
            mbs, [0, 0, 0], [LENGTH, 0, 0], elements, template,
            fixedConstraintsNode0=[1, 1, 0, 1], fixedConstraintsNode1=[0, 0, 0, 0])[:2]
        tip = mbs.AddMarker(MarkerBodyRigid(bodyNumber=bodies[-1],
                                            localPosition=[LENGTH / elements, 0, 0]))
        mbs.AddLoad(Torque(markerNumber=tip, loadVector=[0, 0, lam * np.pi * EI / LENGTH]))
        mbs.Assemble()
        settings = exu.SimulationSettings()
        settings.staticSolver.numberOfLoadSteps = 1
        settings.staticSolver.newton.relativeTolerance = 1e-10
        settings.staticSolver.verboseMode = 0
        settings.solutionSettings.writeSolutionToFile = False
        settings.linearSolverType = exu.LinearSolverType.EigenSparse
        start = time.perf_counter()
        converged = exu.SolveStatic(mbs, settings)
        times.append(time.perf_counter() - start)
        q = mbs.systemData.GetODE2Coordinates()
        exact = circular_arc_tip(lam * np.pi / LENGTH, LENGTH)
        # Exudyn bends in x-y towards +y, the reference in x-z towards -z.
        error = float(np.linalg.norm([LENGTH + q[-4] - exact[0], q[-3] + exact[2]]))
    return {"elements": elements, "converged": bool(converged),
            "solve_ms": 1e3 * statistics.median(times),
            "tip_error_L": error / LENGTH if converged else None}
