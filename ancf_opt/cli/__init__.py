"""The command line (``ancf-opt``), the top floor: argument parsing and the commands
(:mod:`.commands`) and running one scene into its result document (:mod:`.solve`). May
import every layer; nothing imports it.
"""
from .commands import console, main

__all__ = ["console", "main"]
