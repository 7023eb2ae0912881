"""Tendon friction at the guides (issue 37): cables as chains of pieces with their own
tensions (:mod:`.chain`), the law at a hole (:mod:`.laws`: the Coulomb cone, and a smooth
law to measure it against), one quasi-static step from the stick/slip state of the last
(:mod:`.step`, started by :mod:`.start`). It may import the loads, the model and the
forward statics below it; the scene, the outputs and the commands import it."""
from .chain import Chain, chain_of
from .laws import CoulombLaw, FrictionLaw, SmoothLaw
from .step import STATES, ChainResult, ChainState, FrictionStep, FrictionSteps

__all__ = ["Chain", "ChainResult", "ChainState", "CoulombLaw", "FrictionLaw", "FrictionStep",
           "FrictionSteps", "STATES", "SmoothLaw", "chain_of"]
