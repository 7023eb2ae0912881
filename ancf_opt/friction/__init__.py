"""Tendon friction at the guides (issue 37): cables as chains of pieces with their own
tensions (:mod:`.chain`), one quasi-static step with the stick/slip state of the last
(:mod:`.step`), and paths of commands that carry it (:mod:`.path`)."""
from .chain import Chain, chain_of
from .step import STATES, ChainResult, ChainState, FrictionStep, FrictionSteps

__all__ = ["Chain", "ChainResult", "ChainState", "FrictionStep", "FrictionSteps", "STATES",
           "chain_of"]
