"""Command line: ``hydronet list | report | simulate | steady ...`` on registered circuits.

Every failure of the user's making (a hydronet error, a bad value, an unknown path, a file that
cannot be read or written) exits with status 2 and one line ``hydronet CMD: error: MESSAGE`` on
stderr, no traceback; argparse's own usage errors also exit with 2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from .errors import ParameterError
from .units import display

__all__ = ["main"]

_COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {}


def command(name: str):
    def deco(fn):
        _COMMANDS[name] = fn
        return fn
    return deco


def _assignments(items: Sequence[str] | None, what: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"{what} '{item}' must look like path=value")
        key, value = item.split("=", 1)
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise ValueError(f"{what} '{item}': '{value}' is not a number") from None
    return out


def parse_value(text: str) -> Any:
    """Value of a ``key=value`` option: ``true/false/yes/no/on/off`` -> bool, a number -> float, else text."""
    low = text.strip().lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    try:
        return float(text)
    except ValueError:
        return text.strip()


def parse_options(items: Sequence[str] | None, flag: str = "--option") -> dict[str, Any]:
    """``key=value`` items (circuit settings such as ``geometry=circular``) as a dict."""
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"{flag} '{item}' must look like key=value")
        key, text = (part.strip() for part in item.split("=", 1))
        if not key:
            raise ValueError(f"{flag} '{item}' has an empty key")
        if key in out:
            raise ValueError(f"{flag} '{key}' is given twice")
        out[key] = parse_value(text)
    return out


def build_circuit(name: str, options: dict[str, Any] | None = None):
    """The registered circuit ``name`` built with the factory settings ``options``."""
    import hydronet as hn
    options = options or {}
    if name not in hn.circuits.names():
        hn.circuits.get(name)          # raises the registry's one-line error with suggestions
    try:
        return hn.circuits.get(name, **options)
    except TypeError as exc:           # a factory keyword that does not exist
        raise ValueError(f"circuit {name} does not take the options {', '.join(options)}: {exc}") from None


def register(add_parsers: Callable, commands: dict[str, Callable[[argparse.Namespace], int]]) -> None:
    """Add sub-commands from another package (``hydronet.analysis.cli``, ``hydronet.fmu.cli``)."""
    if add_parsers not in _EXTRA_PARSERS:
        _EXTRA_PARSERS.append(add_parsers)
    _COMMANDS.update(commands)


def _system(args: argparse.Namespace):
    import hydronet as hn
    circuit = build_circuit(args.circuit, parse_options(getattr(args, "option", None)))
    return circuit, hn.compile(circuit)


@command("list")
def _list(args: argparse.Namespace) -> int:
    from . import circuits
    for n in circuits.names():
        print(f"{n:28s} {circuits.describe(n)}")
    return 0


@command("report")
def _report(args: argparse.Namespace) -> int:
    _, system = _system(args)
    print(system.report)
    return 0


@command("simulate")
def _simulate(args: argparse.Namespace) -> int:
    import hydronet as hn
    circuit, system = _system(args)
    meta = circuit.metadata
    t_end = args.t_end if args.t_end is not None else meta.get("t_end", 1.0)
    n_points = args.n_points if args.n_points is not None else meta.get("n_points", 501)
    if n_points < 2:
        raise ParameterError(f"--n-points must be >= 2 (the output grid includes both ends), got {n_points}")
    res = hn.simulate(system, t_end, solver=args.solver or meta.get("solver", "cvodes"),
                      rtol=args.rtol, atol=args.atol, params=_assignments(args.set, "--set"),
                      start=_assignments(args.start, "--start"), n_points=n_points,
                      init=args.init, progress=True)
    paths = args.output or meta.get("csv") or system.states
    if args.csv:
        res.to_csv(args.csv, paths=paths)
        print(f"wrote {args.csv}")
    if args.plot:
        res.plot(*(args.output or meta.get("plot") or system.states), file=args.plot)
        print(f"wrote {args.plot}")
    for p in paths:
        unit = res.units.get(p, "")
        shown, factor = display(unit)
        reading = f" = {res.final(p) * factor: .6g} [{shown}]" if shown != unit else ""
        print(f"{p:40s} final {res.final(p): .6g} [{unit}]{reading}")
    for line in (meta.get("summary") or (lambda r: []))(res):
        print(line)
    st = res.stats
    print(f"solver {res.solver}: {st.get('wall_time', 0):.3g} s" +
          "".join(f", {k} {int(v)}" for k, v in st.items() if k not in ("wall_time",)))
    return 0


@command("steady")
def _steady(args: argparse.Namespace) -> int:
    import hydronet as hn
    _, system = _system(args)
    op = hn.steady_state(system, params=_assignments(args.set, "--set"))
    for i, s in enumerate(system.states):
        print(f"{s:40s} {op.x[i]: .8g} [{system.units.get(s, '')}]")
    for p in args.output or []:
        print(f"{p:40s} {op[p]: .8g} [{system.units.get(p, '')}]")
    if op.rank_deficiency:
        print(f"note: {op.rank_deficiency} neutral direction(s) (a family of equilibria) along: " +
              "; ".join(", ".join(d) for d in op.free_directions))
    return 0


@command("draw")
def _draw(args: argparse.Namespace) -> int:
    circuit = build_circuit(args.circuit, parse_options(getattr(args, "option", None)))
    circuit.draw(args.output)
    print(f"wrote {args.output}")
    return 0


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="hydronet", description="Simulate and analyse hydraulic circuits.")
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="registered circuits")
    rp = sub.add_parser("report", help="structure of a circuit's equations")
    rp.add_argument("circuit")
    rp.add_argument("--option", action="append", metavar="KEY=VALUE", help="a setting of the circuit (repeatable)")
    sp = sub.add_parser("simulate", help="simulate a circuit's default scenario")
    sp.add_argument("circuit")
    sp.add_argument("--option", action="append", metavar="KEY=VALUE", help="a setting of the circuit (repeatable)")
    sp.add_argument("--t-end", type=float, default=None, help="end time [s]")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE", help="parameter override (repeatable)")
    sp.add_argument("--start", action="append", metavar="PATH=VALUE", help="start value override")
    sp.add_argument("--solver", default=None, help="cvodes (default), idas, bdf, radau, lsoda")
    sp.add_argument("--rtol", type=float, default=1e-6)
    sp.add_argument("--atol", type=float, default=1e-8)
    sp.add_argument("--n-points", type=int, default=None)
    sp.add_argument("--init", default="start", choices=["start", "steady"])
    sp.add_argument("--output", action="append", metavar="PATH", help="variables for CSV/plot (repeatable)")
    sp.add_argument("--csv", type=Path, default=None, help="write the trajectories as CSV")
    sp.add_argument("--plot", type=Path, default=None, help="write a plot (PNG)")
    st = sub.add_parser("steady", help="steady-state operating point")
    st.add_argument("circuit")
    st.add_argument("--option", action="append", metavar="KEY=VALUE", help="a setting of the circuit (repeatable)")
    st.add_argument("--set", action="append", metavar="PATH=VALUE")
    st.add_argument("--output", action="append", metavar="PATH")
    dp = sub.add_parser("draw", help="diagram of a circuit's components and connections (SVG, PNG, PDF)")
    dp.add_argument("circuit")
    dp.add_argument("--option", action="append", metavar="KEY=VALUE", help="a setting of the circuit (repeatable)")
    dp.add_argument("-o", "--output", type=Path, default=Path("circuit.svg"),
                    help="file to write; the suffix picks the format (default circuit.svg)")
    for extra in _EXTRA_PARSERS:
        extra(sub)
    return ap


#: hooks that add sub-commands from other packages (analysis, fmu)
_EXTRA_PARSERS: list[Callable] = []


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hydronet`` console script."""
    from .errors import HydronetError
    _load_extensions()
    args = _parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except (HydronetError, ValueError, KeyError, OSError) as exc:
        print(f"hydronet {args.command}: error: {error_line(exc)}", file=sys.stderr)
        return 2


def error_line(exc: BaseException) -> str:
    """One line describing ``exc`` for the command line (the first line of its message; for a
    plain OS error its reason and file name, without the errno)."""
    from .errors import HydronetError
    if isinstance(exc, OSError) and not isinstance(exc, HydronetError) and exc.strerror:
        text = f"{exc.strerror}: {exc.filename}" if exc.filename else exc.strerror
    else:
        text = str(exc).strip()
    if isinstance(exc, KeyError) and not isinstance(exc, HydronetError) and len(text) > 1 \
            and text[0] == text[-1] and text[0] in "'\"":
        text = text[1:-1]              # KeyError quotes its message
    text = text.splitlines()[0].strip() if text else ""
    return text or type(exc).__name__


def _load_extensions() -> None:
    import importlib
    for mod in ("hydronet.analysis.cli", "hydronet.fmu.cli", "hydronet.estimation.cli"):
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if not (exc.name and mod.startswith(exc.name)):
                raise


if __name__ == "__main__":
    # run the importable module's main, so that extensions registering into hydronet.cli are seen
    from hydronet.cli import main as _main
    sys.exit(_main())
