"""``hydronet identify NAME data.csv --param PATH[=GUESS] ... [--output PATH]``: a batch fit on measured data.

The CSV has a header row; its first column (or the column named ``t`` / ``time``) holds the sample
times [s], the others measured outputs named by their paths (``clutch.p_K``). Cells are parsed as
numbers by the ``csv`` module and ``float`` (never evaluated); an empty cell or ``nan`` is a
missing sample. ``--param PATH`` fits the parameter from its default value, ``--param PATH=GUESS``
from ``GUESS``; ``--output PATH`` (repeatable) picks the columns to fit (default: every column
that is an output of the circuit). ``--sigma PATH=VALUE`` gives an output's noise sigma (the
weights 1/sigma; the standard errors are then absolute). Prints the estimates, their standard
errors and the correlation matrix; ``--csv FILE`` writes the fitted outputs and residuals.
"""
from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import FileError, ParameterError, UnknownPathError
from ..util import atomic_write, suggest

__all__ = ["add_parser", "identify", "read_measurements", "parse_params"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``identify`` sub-command to an ``argparse`` sub-parser set; returns its parser."""
    ip = subparsers.add_parser("identify", help="fit parameters of a circuit to measured data (CSV)")
    ip.add_argument("circuit")
    ip.add_argument("data", type=Path, help="CSV: a time column [s] and one column per measured output path")
    ip.add_argument("--param", action="append", metavar="PATH[=GUESS]", required=True,
                    help="parameter to fit, from its default or GUESS (repeatable)")
    ip.add_argument("--output", action="append", metavar="PATH", help="measured column to fit (repeatable)")
    ip.add_argument("--sigma", action="append", metavar="PATH=VALUE", help="noise sigma of an output [its unit]")
    ip.add_argument("--set", action="append", metavar="PATH=VALUE", help="fixed parameter override (repeatable)")
    ip.add_argument("--option", action="append", metavar="KEY=VALUE", help="a setting of the circuit (repeatable)")
    ip.add_argument("--max-nfev", type=int, default=50, help="most simulations of the record (50)")
    ip.add_argument("--csv", type=Path, default=None, help="write the fitted outputs and residuals")
    ip.set_defaults(handler=identify)
    return ip


def parse_params(items: Sequence[str], system: Any) -> dict[str, float]:
    """``PATH`` or ``PATH=GUESS`` items of ``--param`` as ``{path: guess}`` (default: the parameter's value)."""
    out: dict[str, float] = {}
    defaults = dict(zip(system.parameters, system.p_default))
    for item in items:
        path, _, text = (s.strip() for s in item.partition("="))
        if path not in defaults:
            raise UnknownPathError(f"--param: unknown parameter '{path}'{suggest(path, system.parameters)}")
        if path in out:
            raise ParameterError(f"--param '{path}' is given twice")
        if text:
            try:
                out[path] = float(text)
            except ValueError:
                raise ParameterError(f"--param '{item}': '{text}' is not a number") from None
        else:
            out[path] = float(defaults[path])
    return out


def read_measurements(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Times and columns of a measurement CSV (see the module docstring).

    Raises
    ------
    FileError
        The file cannot be read.
    ParameterError
        No header, fewer than two columns or rows, a cell that is not a number (row and column named).
    """
    try:
        with open(path, newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except OSError as exc:
        raise FileError(f"identify: cannot read '{path}': {exc.strerror or exc}") from None
    if len(rows) < 3:
        raise ParameterError(f"identify: {path} needs a header row and at least two samples")
    header = [h.strip() for h in rows[0]]
    if len(header) < 2:
        raise ParameterError(f"identify: {path} needs a time column and at least one measured column")
    lower = [h.lower() for h in header]
    it = lower.index("t") if "t" in lower else lower.index("time") if "time" in lower else 0
    data = np.full((len(rows) - 1, len(header)), np.nan)
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ParameterError(f"identify: {path} line {i} has {len(row)} cells, the header {len(header)}")
        for j, cell in enumerate(row):
            cell = cell.strip()
            if not cell:
                continue
            try:
                data[i - 2, j] = float(cell)
            except ValueError:
                raise ParameterError(f"identify: {path} line {i}, column '{header[j]}': '{cell}' is not a number") from None
            if math.isinf(data[i - 2, j]):
                raise ParameterError(f"identify: {path} line {i}, column '{header[j]}': infinite value")
    t = data[:, it]
    if np.any(np.isnan(t)):
        raise ParameterError(f"identify: {path}: the time column '{header[it]}' has an empty cell")
    return t, {h: data[:, j] for j, h in enumerate(header) if j != it}


def identify(args: argparse.Namespace) -> int:
    """Handler of ``hydronet identify``: fit, print the table, optionally write the CSV. Returns 0."""
    import hydronet as hn
    from ..cli import _assignments, build_circuit, parse_options
    from .batch import fit_parameters

    circuit = build_circuit(args.circuit, parse_options(getattr(args, "option", None)))
    system = hn.compile(circuit)
    t, columns = read_measurements(args.data)
    outputs = list(args.output or [c for c in columns if c in system._output_index])
    if not outputs:
        raise ParameterError(f"identify: no column of {args.data} is an output of {args.circuit} "
                             f"(columns: {', '.join(columns)}); name the measured outputs in the header")
    for p in outputs:
        if p not in columns:
            raise UnknownPathError(f"identify: --output '{p}' is not a column of {args.data}{suggest(p, columns)}")
    guesses = parse_params(args.param, system)
    fixed = _assignments(getattr(args, "set", None), "--set")
    overlap = set(fixed) & set(guesses)
    if overlap:
        raise ParameterError(f"identify: {sorted(overlap)[0]} is both fitted (--param) and fixed (--set)")
    sigmas = _assignments(getattr(args, "sigma", None), "--sigma")
    weights = {p: 1.0 / s for p, s in sigmas.items() if s > 0}
    if len(weights) != len(sigmas):
        raise ParameterError("identify: every --sigma must be > 0")
    res = fit_parameters(system, t, {p: columns[p] for p in outputs}, guesses, outputs=outputs,
                         weights=weights or None, absolute_sigma=bool(sigmas) and set(sigmas) >= set(outputs),
                         fixed=fixed, max_nfev=args.max_nfev)
    print(f"{args.circuit}: fitted {len(guesses)} parameter(s) to {', '.join(outputs)} "
          f"({len(t)} samples, t = {t[0]:.6g} .. {t[-1]:.6g} s)")
    print(res.table())
    if not res.success:
        print(f"note: the optimizer stopped without convergence: {res.message}")
    if args.csv:
        with atomic_write(args.csv, "identify CSV") as tmp:
            with open(tmp, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["t"] + [f"fit({p})" for p in outputs] + [f"residual({p})" for p in outputs])
                for k in range(len(t)):
                    w.writerow([repr(float(t[k]))] + [repr(float(res.fitted[p][k])) for p in outputs]
                               + [repr(float(res.residuals[p][k])) for p in outputs])
        print(f"wrote {args.csv}")
    return 0


def _register() -> None:
    from ..cli import register
    register(add_parser, {"identify": identify})


_register()
