"""ancf-opt: ANCF continuum-robot statics with CasADi.

Forward and inverse statics of cantilevered robots meshed with fully parameterized 3D
ANCF beam elements (circular, solid or tubular sections), validated against exact
solutions; B-spline target shapes; cable moments by a reduced-space trust region or IPOPT.
Data flows one way: scene -> model -> symbolic functions -> solvers -> results.
"""
__version__ = "0.1.0"

from .cross_section import CircularSection
from .elastic import ContinuumModel, StructuralModel
from .forward import ForwardResult, ForwardSettings, ForwardSolver
from .inverse import (ActuatorBounds, Actuation, InverseProblem, InverseResult, InverseSettings,
                      InverseSolver)
from .material import Material
from .model import BeamModel, Load
from .scene import Scene, SceneError, build_model, inverse_problem, load_cases, load_scene, \
    target_shapes
from .target import TargetShape, TipTarget, target_shape

__all__ = ["ActuatorBounds", "Actuation", "BeamModel", "CircularSection", "ContinuumModel", "ForwardResult",
           "ForwardSettings", "ForwardSolver", "InverseProblem", "InverseResult",
           "InverseSettings", "InverseSolver", "Load", "Material", "Scene", "SceneError",
           "StructuralModel", "TargetShape", "TipTarget", "build_model", "inverse_problem",
           "load_cases", "load_scene", "target_shape", "target_shapes", "__version__"]
