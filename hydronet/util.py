"""Small helpers shared by several stages."""
from __future__ import annotations

import difflib
from typing import Iterable

__all__ = ["suggest"]


def suggest(name: str, known: Iterable[str], n: int = 3) -> str:
    """Text ' (did you mean: a, b?)' listing close matches of ``name`` among ``known``, or ''."""
    close = difflib.get_close_matches(name, list(known), n=n, cutoff=0.5)
    return f" (did you mean: {', '.join(close)}?)" if close else ""
