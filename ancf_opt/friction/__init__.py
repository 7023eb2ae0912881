"""Tendon friction at the guides (issue 37): cables as chains of pieces with their own
tensions (:mod:`.chain`), the law at a hole (:mod:`.laws`: the Coulomb cone, and a smooth
law to measure it against), one quasi-static step from the stick/slip state of the last
(:mod:`.step`, started by :mod:`.start`, its records in :mod:`.results`) and the inverse
from a present state (:mod:`.inverse`). It may import the loads, the model and the
forward statics below it; the scene, the outputs and the commands import it."""
from .chain import Chain, chain_of
from .laws import CoulombLaw, FrictionLaw, SmoothLaw
from .results import STATES, ChainResult, ChainState, FrictionStep
from .step import FrictionSteps

__all__ = ["Chain", "ChainResult", "ChainState", "CoulombLaw", "FrictionLaw", "FrictionStep",
           "FrictionSteps", "STATES", "SmoothLaw", "chain_of"]
