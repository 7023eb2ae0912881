"""ancf-opt: ANCF continuum-robot statics with CasADi.

Forward statics of cantilevered robots meshed with fully parameterized 3D ANCF beam
elements (circular, solid or tubular sections), validated against exact solutions.
Data flows one way: scene -> model -> symbolic functions -> solvers -> results.
"""
__version__ = "0.1.0"

from .cross_section import CircularSection
from .elastic import ContinuumModel, StructuralModel
from .forward import ForwardResult, ForwardSettings, ForwardSolver
from .material import Material
from .model import BeamModel, Load
from .scene import Scene, SceneError, build_model, load_cases, load_scene

__all__ = ["BeamModel", "CircularSection", "ContinuumModel", "ForwardResult",
           "ForwardSettings", "ForwardSolver", "Load", "Material", "Scene", "SceneError",
           "StructuralModel", "build_model", "load_cases", "load_scene", "__version__"]
