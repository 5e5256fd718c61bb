"""Command-line analyses: ``hydronet eig | sweep | bode CIRCUIT ...``.

Registered into :mod:`hydronet.cli` on import (the CLI imports this module when it exists):

* ``hydronet eig CIRCUIT [--set path=value]... [--input path=value]... [--option key=value]...``
  -- operating point (:func:`hydronet.steady_state`) and the modes of the linearization
  (:func:`hydronet.analysis.linearize`), least stable first, the dominant one named by its states;
* ``hydronet sweep CIRCUIT --param path=start:stop:n[:log] [--param ...] [--plot map.png]
  [--csv map.csv] [--dask ADDRESS] [--workers N]`` -- stability map over one or two parameters
  (:func:`hydronet.analysis.stability_map`), with a progress bar for long sweeps;
* ``hydronet sweep CIRCUIT --transient --param path=start:stop:n [...] --metric KIND:PATH[:X] [--t-end T]
  [--csv cases.csv] [--plot fan.png --output PATH]`` -- one simulation per grid point
  (:func:`hydronet.simulate_many`; paths may be parameters, inputs or starts), a table of the
  metrics per case (``max:clutch.p_K``, ``time_above:clutch.p_K:5e5``, ..., parsed, never evaluated);
* ``hydronet bode CIRCUIT --input PATH[=VALUE] --output PATH [--fmin F] [--fmax F] [--n N]
  [--plot file] [--csv file]`` -- frequency response of the linearization (:func:`hydronet.analysis.bode`).

``--option key=value`` goes to the circuit factory (``geometry=circular``, ``solenoid=input``,
``leakage=false``, or a numeric default such as ``V=1e-4``). Every bad input exits with status 2
and one line naming what is wrong.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import _assignments, build_circuit, command, parse_options, register
from ..util import atomic_write

__all__ = ["parse_range"]

#: sweeps with at least this many grid points show a progress bar on stderr
PROGRESS_POINTS = 50


# --------------------------------------------------------------------------------------------
# argument parsing helpers


def parse_range(item: str) -> tuple[str, np.ndarray]:
    """``path=start:stop:n`` (linear) or ``path=start:stop:n:log`` (geometric) of ``--param``."""
    if "=" not in item:
        raise ValueError(f"--param '{item}' must look like path=start:stop:n")
    path, spec = (s.strip() for s in item.split("=", 1))
    parts = spec.split(":")
    log = len(parts) == 4 and parts[3].strip().lower() == "log"
    if len(parts) != 3 and not log:
        raise ValueError(f"--param '{item}' must look like path=start:stop:n (or path=start:stop:n:log)")
    try:
        start, stop = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise ValueError(f"--param '{item}': start and stop must be numbers and n an integer") from None
    if n < 1:
        raise ValueError(f"--param '{item}': n must be >= 1, got {n}")
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"--param '{item}': start and stop must be finite")
    if log:
        if start <= 0 or stop <= 0:
            raise ValueError(f"--param '{item}': a log range needs start > 0 and stop > 0")
        return path, np.geomspace(start, stop, n)
    return path, np.linspace(start, stop, n)


def _build(args: argparse.Namespace):
    """Circuit (with ``--option``) and its compiled system."""
    import hydronet as hn
    circuit = build_circuit(args.circuit, parse_options(args.option))
    return circuit, hn.compile(circuit)


def _unit(system: Any, path: str) -> str:
    return system.units.get(path, "")


def _print_point(system: Any, op: Any) -> None:
    print("operating point:")
    for i, s in enumerate(system.states):
        print(f"  {s:38s} {op.x[i]: .8g} [{_unit(system, s)}]")
    for path, val in zip(system.inputs, op.u):
        print(f"  {path + ' (input)':38s} {val: .8g} [{_unit(system, path)}]")
    if op.rank_deficiency:
        print(f"  note: {op.rank_deficiency} neutral direction(s) (a family of equilibria) along: " +
              "; ".join(", ".join(d) for d in op.free_directions))


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("circuit", help="registered circuit name (hydronet list)")
    p.add_argument("--option", action="append", metavar="KEY=VALUE",
                   help="constructor option of the circuit factory, e.g. geometry=circular (repeatable)")
    p.add_argument("--set", action="append", metavar="PATH=VALUE", help="parameter override (repeatable)")
    p.add_argument("--start", action="append", metavar="PATH=VALUE", help="start guess of the steady state")


# --------------------------------------------------------------------------------------------
# eig


@command("eig")
def _eig(args: argparse.Namespace) -> int:
    import hydronet as hn
    from .linearize import linearize
    _, system = _build(args)
    op = hn.steady_state(system, params=_assignments(args.set, "--set"), inputs=_assignments(args.input, "--input"),
                         start=_assignments(args.start, "--start"))
    modes = linearize(system, op, inputs=[], outputs=[]).eig()
    _print_point(system, op)
    print(f"modes of the linearization ({system.nx} states), least stable first:")
    print(modes.table())
    dom = modes.dominant
    if dom is not None:
        print(f"dominant mode: {dom}")
    verdict = "asymptotically stable" if modes.stable else ("not asymptotically stable (neutral)"
                                                             if modes.max_real == 0 else "UNSTABLE")
    print(f"max Re(lambda) = {modes.max_real:.6g} 1/s: {verdict}")
    return 0


# --------------------------------------------------------------------------------------------
# sweep


def _connect_dask(address: str):
    try:
        from distributed import Client
    except ModuleNotFoundError:
        raise ValueError("--dask needs the 'distributed' package (pip install distributed)") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ValueError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None


def _write_map_csv(file: Path, smap: Any) -> None:
    import csv
    grids = np.meshgrid(*[v for _, v in smap.axes], indexing="ij")
    with atomic_write(file, "the stability map CSV") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([p for p, _ in smap.axes] + ["max_real", "frequency", "damping", "stable", "dominant_state"]
                   + smap.state_names)
        for idx in np.ndindex(smap.shape):
            w.writerow([f"{g[idx]:.10g}" for g in grids]
                       + [f"{smap.max_real[idx]:.10g}", f"{smap.frequency[idx]:.10g}", f"{smap.damping[idx]:.10g}",
                          int(smap.stable[idx]), smap.dominant_state[idx]]
                       + [f"{v:.10g}" for v in smap.states[idx]])


def _write_ensemble_csv(file: Path, names: list[str], grid: list[dict[str, float]], metric_names: list[str],
                        values: np.ndarray, ens: Any) -> None:
    import csv
    with atomic_write(file, "the ensemble CSV") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case"] + names + metric_names + ["ok", "error"])
        for i, case in enumerate(grid):
            err = ens.errors[i]
            w.writerow([i] + [f"{case[n]:.10g}" for n in names] + [f"{v:.10g}" for v in values[i]]
                       + [int(err is None), "" if err is None else f"{err.type}: {err.message.splitlines()[0]}"])


def _sweep_transient(args: argparse.Namespace) -> int:
    """``sweep --transient``: one simulation per point of the --param grid, metrics per case."""
    import itertools

    import hydronet as hn
    from ..ensemble import parse_metric
    if args.refine:
        raise ValueError("--refine applies to stability maps, not to --transient ensembles")
    axes = [parse_range(p) for p in args.param]
    names = [p for p, _ in axes]
    if len(set(names)) != len(names):
        raise ValueError("a --param path is given twice")
    metrics = [parse_metric(m) for m in (args.metric or [])]
    circuit, system = _build(args)
    for m in metrics:
        if m.path not in system.outputs:
            from ..util import suggest
            raise ValueError(f"--metric '{m.name}': no variable '{m.path}' in {system.name}"
                             f"{suggest(m.path, system.outputs)}")
    meta = circuit.metadata
    t_end = args.t_end if args.t_end is not None else float(meta.get("t_end", 1.0))
    grid = [dict(zip(names, map(float, vals))) for vals in itertools.product(*[v for _, v in axes])]
    keep = sorted({m.path for m in metrics} | ({args.output} if args.output else set())) or None
    client = _connect_dask(args.dask) if args.dask else None
    try:
        ens = hn.simulate_many(system, grid, t_end, workers=args.workers, client=client, progress=True,
                               params=_assignments(args.set, "--set"), inputs=_assignments(args.input, "--input"),
                               start=_assignments(args.start, "--start"), keep=keep,
                               n_points=int(meta.get("n_points", 501)), solver=meta.get("solver", "cvodes"))
    finally:
        if client is not None:
            client.close()
    values = np.column_stack([ens.metric(m, on_error="nan") for m in metrics]) if metrics else np.zeros((len(grid), 0))
    print(f"transient ensemble of {system.name}: {len(grid)} runs to t = {t_end:g} s, {int(ens.ok.sum())} ok, "
          f"{len(grid) - int(ens.ok.sum())} failed ({ens.backend}, {ens.wall_time:.3g} s)")
    cols = names + [m.name for m in metrics]
    widths = [max(12, len(c)) for c in cols]
    print(f"{'case':>5}  " + "  ".join(f"{c:>{w}}" for c, w in zip(cols, widths)) + "  status")
    for i, case in enumerate(grid):
        err = ens.errors[i]
        cells = [f"{v:>{w}.6g}" for v, w in zip([case[n] for n in names] + list(values[i]), widths)]
        status = "ok" if err is None else f"{err.type}: {err.message.splitlines()[0][:80] if err.message else ''}"
        print(f"{i:>5}  " + "  ".join(cells) + f"  {status}")
    if args.csv:
        _write_ensemble_csv(args.csv, names, grid, [m.name for m in metrics], values, ens)
        print(f"wrote {args.csv}")
    if args.plot:
        if not args.output:
            raise ValueError("--plot with --transient needs --output PATH (the variable drawn as a fan)")
        ens.plot(args.output, file=args.plot)
        print(f"wrote {args.plot}")
    return 0


@command("sweep")
def _sweep(args: argparse.Namespace) -> int:
    from .sweep import stability_map
    if not args.param:
        raise ValueError("give at least one --param path=start:stop:n")
    if args.workers is not None and args.workers < 0:
        raise ValueError(f"--workers must be >= 0, got {args.workers}")
    if args.transient:
        return _sweep_transient(args)
    for flag, given in (("--metric", args.metric), ("--t-end", args.t_end), ("--output", args.output)):
        if given:
            raise ValueError(f"{flag} needs --transient (a stability map has no trajectories)")
    if len(args.param) > 2:
        raise ValueError(f"at most two --param axes, got {len(args.param)}")
    axes = [parse_range(p) for p in args.param]
    _, system = _build(args)
    for path, _ in axes:
        if path not in system.parameters:
            from ..util import suggest
            raise ValueError(f"--param '{path}' is not a parameter of {system.name}{suggest(path, system.parameters)}")
    client = _connect_dask(args.dask) if args.dask else None
    n_points = int(np.prod([len(v) for _, v in axes]))
    try:
        smap = stability_map(system, {axes[0][0]: axes[0][1]}, {axes[1][0]: axes[1][1]} if len(axes) > 1 else None,
                             params=_assignments(args.set, "--set"), inputs=_assignments(args.input, "--input"),
                             start=_assignments(args.start, "--start"), refine=args.refine, workers=args.workers,
                             client=client, progress=True if n_points >= PROGRESS_POINTS else None)
    finally:
        if client is not None:
            client.close()
    print(smap.summary())
    ok = smap.ok
    print(f"stable share: {100.0 * smap.stable.sum() / max(ok.sum(), 1):.1f} % of the {int(ok.sum())} operating "
          f"points found")
    if len(axes) == 1:
        print(f"{axes[0][0]:>24}  {'max Re [1/s]':>14}  {'f [Hz]':>10}  {'zeta':>8}  stable")
        for j, val in enumerate(axes[0][1]):
            print(f"{val:>24.6g}  {smap.max_real[j]:>14.6g}  {smap.frequency[j]:>10.4g}  {smap.damping[j]:>8.3g}  "
                  f"{'yes' if smap.stable[j] else 'no'}")
    for line in smap.boundary if len(axes) == 1 else []:
        if len(line):
            print("boundary (max Re = 0) at " + ", ".join(f"{b:.6g}" for b in line))
    for idx, msg in list(smap.failures.items())[:5]:
        print(f"no operating point at {idx}: {msg.splitlines()[0] if msg else ''}")
    if args.csv:
        _write_map_csv(args.csv, smap)
        print(f"wrote {args.csv}")
    if args.plot:
        smap.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0


# --------------------------------------------------------------------------------------------
# bode


@command("bode")
def _bode(args: argparse.Namespace) -> int:
    import hydronet as hn
    from .frequency import bode
    from .linearize import linearize
    if not args.input:
        raise ValueError("give the input path: --input PATH (or PATH=VALUE for its operating value)")
    if not args.output:
        raise ValueError("give the output path: --output PATH")
    if not (args.fmin > 0 and args.fmax > args.fmin):
        raise ValueError(f"need 0 < --fmin < --fmax, got fmin = {args.fmin:g}, fmax = {args.fmax:g}")
    if args.n < 2:
        raise ValueError(f"--n must be >= 2, got {args.n}")
    in_path, _, in_value = args.input.partition("=")
    in_path = in_path.strip()
    values = _assignments(args.value, "--value")
    if in_value.strip():
        values.update(_assignments([args.input], "--input"))
    _, system = _build(args)
    if in_path not in system.inputs and in_path not in system.parameters:
        raise ValueError(f"--input '{in_path}' is neither an external input nor a parameter of {system.name}; "
                         f"inputs: {', '.join(system.inputs) or 'none'}")
    params = _assignments(args.set, "--set")
    inputs = {k: v for k, v in values.items() if k in system.inputs}
    params.update({k: v for k, v in values.items() if k not in system.inputs})
    op = hn.steady_state(system, params=params, inputs=inputs, start=_assignments(args.start, "--start"))
    model = linearize(system, op, inputs=[in_path], outputs=[args.output])
    freqs = np.geomspace(args.fmin, args.fmax, args.n)
    b = bode(model, in_path, args.output, freqs)
    _print_point(system, op)
    modes = model.eig()
    unit_in, unit_out = _unit(system, in_path), _unit(system, args.output)
    gain_unit = f"{unit_out}/{unit_in}" if unit_in or unit_out else ""
    k = int(np.argmax(b.magnitude))
    print(f"frequency response {args.output} / {in_path} [{gain_unit}], {args.fmin:g} .. {args.fmax:g} Hz, "
          f"{args.n} points")
    if not modes.stable:
        print(f"warning: the operating point is not asymptotically stable (max Re = {modes.max_real:.4g} 1/s); "
              "the response is that of the linearization, not a measurable steady oscillation")
    print(f"  at {freqs[0]:.4g} Hz: |G| = {b.magnitude[0]:.6g}, phase {b.phase_deg[0]:.2f} deg")
    print(f"  peak: |G| = {b.magnitude[k]:.6g} at {freqs[k]:.4g} Hz, phase {b.phase_deg[k]:.2f} deg")
    print(f"  at {freqs[-1]:.4g} Hz: |G| = {b.magnitude[-1]:.6g}, phase {b.phase_deg[-1]:.2f} deg")
    if args.csv:
        data = np.column_stack([freqs, b.magnitude, b.magnitude_db, b.phase_deg, b.response.real, b.response.imag])
        with atomic_write(args.csv, "the frequency response CSV") as tmp:
            np.savetxt(tmp, data, delimiter=",", header="f_Hz,magnitude,magnitude_dB,phase_deg,real,imag",
                       comments="", fmt="%.10g")
        print(f"wrote {args.csv}")
    if args.plot:
        b.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0


# --------------------------------------------------------------------------------------------
# parsers


def _add_parsers(sub: Any) -> None:
    ep = sub.add_parser("eig", help="operating point and eigenvalues (modes) of the linearization")
    _common(ep)
    ep.add_argument("--input", action="append", metavar="PATH=VALUE", help="external input value (repeatable)")

    sw = sub.add_parser("sweep", help="stability map over one or two parameters")
    _common(sw)
    sw.add_argument("--param", action="append", metavar="PATH=START:STOP:N[:log]",
                    help="swept parameter (one or two); ':log' for geometric spacing")
    sw.add_argument("--input", action="append", metavar="PATH=VALUE", help="external input value (repeatable)")
    sw.add_argument("--plot", type=Path, default=None, help="write the map (PNG)")
    sw.add_argument("--csv", type=Path, default=None, help="write every grid point as CSV")
    sw.add_argument("--dask", default=None, metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:port)")
    sw.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores; 0: serial)")
    sw.add_argument("--refine", action="store_true", help="locate the boundary between grid points by root finding")
    sw.add_argument("--transient", action="store_true",
                    help="simulate every grid point (parameters, inputs or starts) instead of a stability map")
    sw.add_argument("--t-end", type=float, default=None, help="--transient: end time [s] (circuit default)")
    sw.add_argument("--metric", action="append", metavar="KIND:PATH[:NUMBER]",
                    help="--transient: max|min|final|initial|mean:PATH, at:PATH:T, time_above|time_below:PATH:LEVEL, "
                         "first_above|first_below:PATH:LEVEL (repeatable)")
    sw.add_argument("--output", default=None, metavar="PATH", help="--transient: variable drawn as a fan by --plot")

    bp = sub.add_parser("bode", help="frequency response of the linearization")
    _common(bp)
    bp.add_argument("--input", default=None, metavar="PATH[=VALUE]",
                    help="input: external input or parameter path, optionally with its operating value")
    bp.add_argument("--output", default=None, metavar="PATH", help="output: state or output path")
    bp.add_argument("--value", action="append", metavar="PATH=VALUE",
                    help="value of another input at the operating point")
    bp.add_argument("--fmin", type=float, default=1.0, help="lowest frequency [Hz] (1)")
    bp.add_argument("--fmax", type=float, default=1e4, help="highest frequency [Hz] (1e4)")
    bp.add_argument("--n", type=int, default=200, help="number of frequencies, log-spaced (200)")
    bp.add_argument("--plot", type=Path, default=None, help="write the Bode plot (PNG)")
    bp.add_argument("--csv", type=Path, default=None, help="write the response as CSV")


register(_add_parsers, {})
