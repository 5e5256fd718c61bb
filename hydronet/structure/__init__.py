"""Structural analysis: alias elimination, matching, BLT ordering, tearing."""
from .aliases import AliasResult, eliminate_aliases
from .blt import SolvedSystem, solve_blocks
from .matching import Incidence, match

__all__ = ["AliasResult", "eliminate_aliases", "SolvedSystem", "solve_blocks", "Incidence", "match"]
