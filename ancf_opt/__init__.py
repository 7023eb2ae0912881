"""ancf-opt: ANCF continuum-robot statics with CasADi.

Forward and inverse statics of cantilevered robots meshed with fully parameterized 3D
ANCF beam elements (circular, solid or tubular sections), validated against exact
solutions; B-spline target shapes; cable moments by a reduced-space trust region or IPOPT.
Data flows one way: scene -> model -> symbolic functions -> solvers -> results.

The names below are imported on first use, so that ``import ancf_opt`` (and the
command line's start, ``--help`` and ``--version``) does not load CasADi.
"""
from importlib import import_module

__version__ = "0.19.0"

_EXPORTS = {
    "CircularSection": "element.cross_section", "ContinuumModel": "element.elastic",
    "StructuralModel": "element.elastic", "ForwardResult": "statics.forward",
    "ForwardSettings": "statics.settings", "ForwardSolver": "statics.forward",
    "ActuatorBounds": "inverse", "Actuation": "inverse", "InverseProblem": "inverse",
    "InverseResult": "inverse", "InverseSettings": "inverse", "InverseSolver": "inverse",
    "Material": "element.material", "BeamModel": "model", "Load": "model",
    "Scene": "scene", "SceneError": "scene", "build_model": "scene",
    "inverse_problem": "scene", "load_cases": "scene", "load_scene": "scene",
    "target_shapes": "scene", "Stability": "contact.stability",
    "equilibrium_stability": "contact.stability", "TargetShape": "targets.shape",
    "TipTarget": "targets.shape", "target_shape": "targets.shape", "parse_scene": "scene",
    "LengthCommand": "statics.length_control", "LengthSolve": "statics.length_control",
    "solve_by_length": "statics.length_control", "SecondStart": "inverse",
    "Marker": "model.markers", "marker_point": "model.markers",
    "marker_positions": "model.markers"}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'ancf_opt' has no attribute {name!r}")
