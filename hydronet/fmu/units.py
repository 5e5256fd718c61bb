"""Unit strings to FMI ``<Unit>`` definitions (SI base-unit exponents and a factor).

Accepted syntax: factors joined by ``.``, ``*`` or spaces, divided by ``/``, powers with ``^`` or
``**`` (integers, optionally signed), parentheses, and the numeral ``1``; e.g. ``"m^3/s"``,
``"N.s/m"``, ``"kg/(m.s^2)"``, ``"1/s"``. A symbol that is not known gives a unit without a
``<BaseUnit>`` (still valid FMI).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

__all__ = ["BaseUnit", "parse_unit"]

_BASES = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _b(factor: float = 1.0, **exps: int) -> tuple[float, dict[str, int]]:
    return factor, exps


_SYMBOLS: dict[str, tuple[float, dict[str, int]]] = {
    "kg": _b(kg=1), "g": _b(1e-3, kg=1), "t": _b(1e3, kg=1),
    "m": _b(m=1), "mm": _b(1e-3, m=1), "cm": _b(1e-2, m=1), "km": _b(1e3, m=1), "um": _b(1e-6, m=1),
    "s": _b(s=1), "ms": _b(1e-3, s=1), "min": _b(60.0, s=1), "h": _b(3600.0, s=1),
    "A": _b(A=1), "K": _b(K=1), "mol": _b(mol=1), "cd": _b(cd=1), "rad": _b(rad=1),
    "deg": _b(math.pi / 180.0, rad=1), "rev": _b(2 * math.pi, rad=1),
    "N": _b(kg=1, m=1, s=-2), "Pa": _b(kg=1, m=-1, s=-2), "kPa": _b(1e3, kg=1, m=-1, s=-2),
    "MPa": _b(1e6, kg=1, m=-1, s=-2), "bar": _b(1e5, kg=1, m=-1, s=-2), "J": _b(kg=1, m=2, s=-2),
    "W": _b(kg=1, m=2, s=-3), "kW": _b(1e3, kg=1, m=2, s=-3), "Hz": _b(s=-1),
    "rpm": _b(2 * math.pi / 60.0, rad=1, s=-1), "l": _b(1e-3, m=3), "L": _b(1e-3, m=3),
    "V": _b(kg=1, m=2, s=-3, A=-1), "Ohm": _b(kg=1, m=2, s=-3, A=-2), "%": _b(0.01), "1": _b(),
}


@dataclass(frozen=True)
class BaseUnit:
    """SI exponents and ``factor`` such that value_SI = factor * value."""

    exponents: tuple[tuple[str, int], ...]
    factor: float = 1.0

    def attributes(self) -> dict[str, str]:
        """Attributes of the FMI ``<BaseUnit>`` element (zero exponents and a unit factor omitted)."""
        attrs = {k: str(v) for k, v in self.exponents if v}
        if self.factor != 1.0:
            attrs["factor"] = repr(self.factor)
        return attrs


_TOKEN = re.compile(r"\s*(\*\*|[A-Za-z%]+|[0-9]+(?:\.[0-9]+)?|[-+]?[0-9]+|[()^/.*]|\s+)")


class _Parser:
    def __init__(self, text: str):
        self.tokens = [t.strip() or " " for t in _TOKEN.findall(text)]
        if "".join(self.tokens).replace(" ", "") != text.replace(" ", ""):
            raise ValueError(text)
        self.tokens = [t for t in self.tokens if t != " "]
        self.i = 0

    def peek(self) -> str | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self) -> str:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def expression(self) -> tuple[float, dict[str, int]]:
        factor, exps = self.power()
        while self.peek() in (".", "*", "/") or (self.peek() not in (None, ")")):
            op = self.peek()
            if op in (".", "*", "/"):
                self.take()
            f2, e2 = self.power()
            sign = -1 if op == "/" else 1
            factor *= f2 ** sign
            for k, v in e2.items():
                exps[k] = exps.get(k, 0) + sign * v
        return factor, exps

    def power(self) -> tuple[float, dict[str, int]]:
        factor, exps = self.atom()
        if self.peek() in ("^", "**"):
            self.take()
            tok = self.take()
            if tok in ("-", "+"):
                tok = tok + self.take()
            n = int(tok)
            factor = factor ** n
            exps = {k: v * n for k, v in exps.items()}
        elif self.peek() is not None and re.fullmatch(r"-?[0-9]+", self.peek() or "") and self.i > 0:
            # "m3" style power directly after a symbol
            n = int(self.take())
            factor = factor ** n
            exps = {k: v * n for k, v in exps.items()}
        return factor, exps

    def atom(self) -> tuple[float, dict[str, int]]:
        tok = self.take()
        if tok == "(":
            value = self.expression()
            if self.take() != ")":
                raise ValueError("unbalanced parenthesis")
            return value
        if re.fullmatch(r"[0-9]+(\.[0-9]+)?", tok):
            return float(tok), {}
        if tok in _SYMBOLS:
            f, e = _SYMBOLS[tok]
            return f, dict(e)
        raise KeyError(tok)


def parse_unit(text: str) -> BaseUnit | None:
    """SI decomposition of a unit string, or None when it cannot be decomposed.

    Examples
    --------
    >>> parse_unit("m^3/s").attributes()
    {'m': '3', 's': '-1'}
    """
    if not text or not text.strip():
        return None
    try:
        parser = _Parser(text.strip())
        factor, exps = parser.expression()
        if parser.peek() is not None:
            return None
    except (KeyError, ValueError, IndexError, ZeroDivisionError):
        return None
    return BaseUnit(tuple((k, exps.get(k, 0)) for k in _BASES), float(factor))
