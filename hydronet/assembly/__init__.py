"""Circuit -> flat equation system (flattening and connection equations)."""
from .flatten import FlatModel, flatten

__all__ = ["FlatModel", "flatten"]
