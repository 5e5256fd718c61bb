"""Command-line sub-commands of the FMU layer (loaded by :mod:`hydronet.cli` when present).

``hydronet export-fmu CIRCUIT -o file.fmu [--fmi 2.0|3.0] [--option key=value]...``
    Compile a registered circuit and export it. ``--option`` keys that are keywords of
    :func:`hydronet.fmu.export` (``kinds``, ``outputs``, ``model_name``, ``rtol``, ``stop_time``,
    ``description``; lists comma-separated) go to the exporter, every other key is a setting of the
    circuit's factory (``solenoid=input``, ``geometry=circular``, ``p_S=40e5``).

``hydronet compare CIRCUIT file.fmu [--t-end T] [--plot file.png] [--option key=value]...``
    Simulate the circuit natively and the FMU, print the per-variable differences; with ``--tol``
    exit 1 when the largest relative difference exceeds it.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Sequence

from ..cli import build_circuit, parse_value, register

__all__ = ["EXPORT_OPTIONS", "parse_options"]

#: ``--option`` keys that go to :func:`hydronet.fmu.export` (value type)
EXPORT_OPTIONS = {"kinds": list, "outputs": list, "model_name": str, "rtol": float, "stop_time": float,
                  "description": str}
_KIND_ALIASES = {"me": "ModelExchange", "modelexchange": "ModelExchange", "cs": "CoSimulation",
                 "cosimulation": "CoSimulation"}


def parse_options(items: Sequence[str] | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split ``key=value`` items into (export keywords, circuit settings).

    Raises
    ------
    ValueError
        An item without ``=``, an empty key, a repeated key, or an export option of the wrong type.
    """
    export: dict[str, Any] = {}
    circuit: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--option '{item}' must look like key=value")
        key, text = (s.strip() for s in item.split("=", 1))
        if not key:
            raise ValueError(f"--option '{item}' has an empty key")
        if key in export or key in circuit:
            raise ValueError(f"--option '{key}' is given twice")
        kind = EXPORT_OPTIONS.get(key)
        if kind is None:
            circuit[key] = parse_value(text)
        elif kind is list:
            parts = [p.strip() for p in text.split(",") if p.strip()]
            if not parts:
                raise ValueError(f"--option {key}: give a comma-separated list")
            if key == "kinds":
                parts = [_KIND_ALIASES.get(p.lower(), p) for p in parts]
            export[key] = parts
        elif kind is float:
            try:
                export[key] = float(text)
            except ValueError:
                raise ValueError(f"--option {key}: '{text}' is not a number") from None
        else:
            export[key] = text
    return export, circuit


def _export(args: argparse.Namespace) -> int:
    import hydronet as hn
    from . import export, last_export_info
    options, settings = parse_options(args.option)
    circuit = build_circuit(args.circuit, settings)
    system = hn.compile(circuit)
    out = Path(args.output)
    if out.suffix.lower() != ".fmu":
        raise ValueError(f"-o {out}: the output file must end in .fmu")
    if "stop_time" not in options and "t_end" in circuit.metadata:
        options["stop_time"] = float(circuit.metadata["t_end"])
    path = export(system, out, fmi_version=args.fmi, **options)
    info = last_export_info()
    cached = " (cached binary)" if info and info.cached_binary else ""
    took = f" in {info.seconds_total:.2f} s" if info else ""
    print(f"wrote {path}: FMI {args.fmi}, {len(system.states)} states, {len(system.inputs)} inputs, "
          f"{len(system.parameters)} parameters{took}{cached}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from . import compare
    options, settings = parse_options(args.option)
    if options:
        raise ValueError(f"--option {sorted(options)[0]} is an export option; compare takes circuit settings only")
    fmu = Path(args.fmu)
    if not fmu.exists():
        raise FileNotFoundError(f"{fmu}: no such file")
    circuit = build_circuit(args.circuit, settings)
    t_end = args.t_end if args.t_end is not None else float(circuit.metadata.get("t_end", 1.0))
    res = compare(circuit, fmu, t_end=t_end, rtol=args.rtol, plot=args.plot, fmi_type=args.fmi_type,
                  n_points=args.n_points, step_size=args.step_size)
    print(res)
    print(f"{res.fmi_type}, t_end {t_end:g} s, {len(res.variables)} variables, largest relative difference "
          f"{res.max_rel:.3e}")
    if res.plot is not None:
        print(f"wrote {res.plot}")
    if args.tol is not None and res.max_rel > args.tol:
        print(f"hydronet compare: largest relative difference {res.max_rel:.3e} exceeds --tol {args.tol:g} "
              f"({res.variables[0].name})", file=sys.stderr)
        return 1
    return 0


def _add_parsers(sub: argparse._SubParsersAction) -> None:
    ep = sub.add_parser("export-fmu", help="export a circuit as an FMU (FMI 2.0 / 3.0, ME + CS)")
    ep.add_argument("circuit")
    ep.add_argument("-o", "--output", required=True, metavar="FILE.fmu", help="the FMU to write")
    ep.add_argument("--fmi", default="2.0", choices=["2.0", "3.0"], help="FMI version (default 2.0)")
    ep.add_argument("--option", action="append", metavar="KEY=VALUE",
                    help="export option (kinds, outputs, model_name, rtol, stop_time, description) or a "
                         "setting of the circuit (repeatable)")
    cp = sub.add_parser("compare", help="simulate a circuit natively and as an FMU, report the differences")
    cp.add_argument("circuit")
    cp.add_argument("fmu", metavar="FILE.fmu")
    cp.add_argument("--t-end", type=float, default=None, help="end time [s] (default: the circuit's scenario)")
    cp.add_argument("--plot", type=Path, default=None, help="write an overlay plot (PNG)")
    cp.add_argument("--rtol", type=float, default=1e-6)
    cp.add_argument("--fmi-type", default=None, choices=["ModelExchange", "CoSimulation"])
    cp.add_argument("--n-points", type=int, default=501)
    cp.add_argument("--step-size", type=float, default=None, help="Co-Simulation communication step [s]")
    cp.add_argument("--tol", type=float, default=None, help="exit 1 when the largest relative difference exceeds it")
    cp.add_argument("--option", action="append", metavar="KEY=VALUE", help="a setting of the circuit (repeatable)")


register(_add_parsers, {"export-fmu": _export, "compare": _compare})
