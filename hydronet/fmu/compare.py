"""``compare``: simulate a model natively and as an FMU, report per-variable errors, plot an overlay."""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .check import read_model_description_xml, require_binary
from .errors import FMUError, VariableNameError
from .model import resolve_system
from .reference import simulate_reference

__all__ = ["compare", "Comparison", "VariableError"]


@dataclass
class VariableError:
    """Difference of one variable between the native and the FMU simulation.

    Attributes
    ----------
    name, fmu_name : str
        Native path and FMU variable name.
    max_abs : float
        ``max |native - fmu|`` over the common time grid.
    max_rel : float
        ``max_abs / max |native|`` (the error relative to the trajectory's magnitude; a pointwise
        relative error is meaningless where a variable crosses zero). ``max_abs`` itself when the
        native trajectory is identically zero.
    unit : str
        Unit of the variable.
    """

    name: str
    fmu_name: str
    max_abs: float
    max_rel: float
    unit: str = ""


@dataclass
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    variables : list of VariableError
        One entry per compared variable, worst (largest ``max_rel``) first.
    time : numpy.ndarray
        The common time grid.
    native, fmu : dict of str to numpy.ndarray
        Trajectories on ``time`` by native path.
    fmi_type : str
        The FMU interface that was simulated.
    plot : Path or None
        The overlay plot, when one was written.
    """

    variables: list[VariableError]
    time: np.ndarray
    native: dict[str, np.ndarray] = field(repr=False)
    fmu: dict[str, np.ndarray] = field(repr=False)
    fmi_type: str = ""
    plot: Path | None = None

    @property
    def max_rel(self) -> float:
        """The largest relative error over every variable."""
        return max((v.max_rel for v in self.variables), default=0.0)

    def __getitem__(self, name: str) -> VariableError:
        for v in self.variables:
            if v.name == name:
                return v
        raise VariableNameError(f"'{name}' was not compared")

    def __str__(self) -> str:
        width = max([len(v.name) for v in self.variables] + [8])
        lines = [f"{'variable':<{width}}  {'max abs':>11}  {'max rel':>9}  unit",
                 f"{'-' * width}  {'-' * 11}  {'-' * 9}  ----"]
        for v in self.variables:
            lines.append(f"{v.name:<{width}}  {v.max_abs:11.4e}  {v.max_rel:9.2e}  {v.unit}")
        return "\n".join(lines)


def _fmu_interfaces(path: Path) -> tuple[set[str], dict[str, str]]:
    import xml.etree.ElementTree as ET
    root = ET.fromstring(read_model_description_xml(path))
    kinds = {k for k in ("ModelExchange", "CoSimulation") if root.find(k) is not None}
    fmi3 = root.get("fmiVersion", "").startswith("3")
    names: dict[str, str] = {}
    mv = root.find("ModelVariables")
    for el in (list(mv) if mv is not None else []):
        if fmi3 or el.tag == "ScalarVariable":
            names[el.get("name", "")] = el.get("causality", "local")
    return kinds, names


def _native_simulation(system: Any, t_end: float, rtol: float, times: np.ndarray,
                       params: Mapping[str, float] | None, inputs: Mapping[str, float] | None,
                       native: str | Callable) -> dict[str, np.ndarray]:
    if callable(native):
        return native(system, t_end=t_end, rtol=rtol, times=times, params=params, inputs=inputs)
    if native not in ("auto", "hydronet", "reference"):
        raise ValueError(f"native must be 'auto', 'hydronet', 'reference' or a callable, got {native!r}")
    if native in ("auto", "hydronet"):
        import hydronet
        res = hydronet.simulate(system, t_end, rtol=rtol, atol=rtol, params=dict(params) if params else None,
                                inputs=dict(inputs) if inputs else None, t_eval=times)
        t = np.asarray(res.t, dtype=float)
        out = {"time": times}
        for path in list(system.states) + list(system.outputs):
            if path in res:
                out[path] = np.interp(times, t, np.asarray(res[path], dtype=float))
        return out
    return simulate_reference(system, t_end, rtol=rtol, times=times, params=params, inputs=inputs)


def _plot(path: Path, time: np.ndarray, native: dict[str, np.ndarray], fmu: dict[str, np.ndarray],
          rows: list[VariableError], max_panels: int) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    shown = rows[:max_panels]
    ncol = 1 if len(shown) <= 3 else 2
    nrow = math.ceil(len(shown) / ncol)
    fig = Figure(figsize=(6.5 * ncol, 2.3 * nrow + 0.6))
    FigureCanvasAgg(fig)
    for k, row in enumerate(shown):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        ax.plot(time, native[row.name], label="native", lw=2.0, color="0.6")
        ax.plot(time, fmu[row.name], "--", label="FMU", lw=1.2, color="C3")
        ax.set_title(f"{row.name}  (max rel {row.max_rel:.1e})", fontsize=9)
        ax.set_ylabel(row.unit, fontsize=8)
        ax.tick_params(labelsize=7)
        if k == 0:
            ax.legend(fontsize=7)
    fig.supxlabel("time [s]", fontsize=9)
    fig.tight_layout()
    from ..util import save_figure
    from .errors import FMUFileError
    return save_figure(fig, path, "the comparison plot", dpi=110, error=FMUFileError)


def compare(circuit_or_system: Any, fmu_path: str | PathLike, *, t_end: float, rtol: float = 1e-6,
            name_map: Mapping[str, str] | None = None, plot: str | PathLike | None = None,
            variables: Sequence[str] | None = None, params: Mapping[str, float] | None = None,
            inputs: Mapping[str, float] | None = None, fmi_type: str | None = None, n_points: int = 501,
            step_size: float | None = None, native: str | Callable = "auto", max_panels: int = 12) -> Comparison:
    """Simulate a model natively and as an FMU, and report the per-variable differences.

    Parameters
    ----------
    circuit_or_system : Circuit or System
        The native model (a circuit is compiled with ``hydronet.compile``).
    fmu_path : str or path-like
        Any FMU (FMI 2 or 3) whose variable names match the native paths, or are mapped by ``name_map``.
    t_end : float
        End time [s].
    rtol : float
        Relative tolerance of both simulations (for CS: the FMU's own integrator tolerance).
    name_map : mapping of str to str, optional
        Native path -> FMU variable name, for variables whose names differ.
    plot : str or path-like, optional
        Write an overlay plot (PNG) of the worst ``max_panels`` variables there.
    variables : sequence of str, optional
        Native paths to compare; default every native state and output found in the FMU.
    params, inputs : mapping of str to float, optional
        Parameter values and constant input values (native paths), applied to both simulations.
    fmi_type : {"ModelExchange", "CoSimulation"}, optional
        FMU interface to simulate; default Model Exchange when the FMU has it.
    n_points : int
        Number of points of the common time grid.
    step_size : float, optional
        Communication step for Co-Simulation (default ``t_end / (n_points - 1)``).
    native : {"auto", "hydronet", "reference"} or callable
        Native simulator: ``hydronet.simulate`` ("auto" and "hydronet" alike), the CasADi SUNDIALS
        reference (:func:`hydronet.fmu.reference.simulate_reference`), or a callable with that signature.
    max_panels : int
        Number of variables in the plot.

    Returns
    -------
    Comparison

    Raises
    ------
    NotAnFMUError
        ``fmu_path`` is not an FMU.
    VariableNameError
        A name in ``name_map``, ``variables``, ``params`` or ``inputs`` that does not exist, or no
        common variable at all.
    """
    import fmpy

    fmu_path = Path(fmu_path)
    kinds, fmu_vars = _fmu_interfaces(fmu_path)
    require_binary(fmu_path)
    system = resolve_system(circuit_or_system)
    name_map = dict(name_map or {})
    native_paths = list(dict.fromkeys(list(system.states) + list(system.outputs)))
    for key, target in name_map.items():
        if key not in native_paths:
            close = difflib.get_close_matches(key, native_paths, n=3)
            raise VariableNameError(f"name_map: '{key}' is not a variable of {system.name}"
                                    + (f" (did you mean {', '.join(close)}?)" if close else ""))
        if target not in fmu_vars:
            close = difflib.get_close_matches(target, list(fmu_vars), n=3)
            raise VariableNameError(f"name_map: '{target}' is not a variable of {fmu_path.name}"
                                    + (f" (did you mean {', '.join(close)}?)" if close else ""))
    chosen = list(variables) if variables is not None else native_paths
    pairs: list[tuple[str, str]] = []
    for path in chosen:
        if path not in native_paths:
            close = difflib.get_close_matches(path, native_paths, n=3)
            raise VariableNameError(f"'{path}' is not a variable of {system.name}"
                                    + (f" (did you mean {', '.join(close)}?)" if close else ""))
        target = name_map.get(path, path)
        if target in fmu_vars:
            pairs.append((path, target))
        elif variables is not None:
            close = difflib.get_close_matches(target, list(fmu_vars), n=3)
            raise VariableNameError(f"'{target}' is not a variable of {fmu_path.name}"
                                    + (f" (did you mean {', '.join(close)}?)" if close else ""))
    if not pairs:
        raise VariableNameError(f"{fmu_path.name} has no variable named like a path of {system.name}; "
                                "pass name_map")
    start_values: dict[str, float] = {}
    for label, mapping, known in (("parameter", params, system.parameters), ("input", inputs, system.inputs)):
        for path, value in (mapping or {}).items():
            if path not in known:
                close = difflib.get_close_matches(path, list(known), n=3)
                raise VariableNameError(f"'{path}' is not a {label} of {system.name}"
                                        + (f" (did you mean {', '.join(close)}?)" if close else ""))
            target = name_map.get(path, path)
            if target not in fmu_vars:
                raise VariableNameError(f"{label} '{target}' is not a variable of {fmu_path.name}")
            start_values[target] = float(value)
    if fmi_type is None:
        fmi_type = "ModelExchange" if "ModelExchange" in kinds else "CoSimulation"
    if fmi_type not in kinds:
        raise FMUError(f"{fmu_path.name} has no {fmi_type} interface (it has {sorted(kinds)})")

    interval = step_size if (fmi_type == "CoSimulation" and step_size) else float(t_end) / (int(n_points) - 1)
    if fmi_type == "CoSimulation":
        # compare at the communication points: a CS result is not interpolable between them
        n_steps = max(1, int(round(float(t_end) / interval)))
        times = np.linspace(0.0, n_steps * interval, n_steps + 1)
    else:
        times = np.linspace(0.0, float(t_end), int(n_points))
    ref = _native_simulation(system, float(times[-1]), rtol, times, params, inputs, native)
    res = fmpy.simulate_fmu(str(fmu_path), fmi_type=fmi_type, start_time=0.0, stop_time=float(times[-1]),
                            relative_tolerance=rtol, output_interval=interval,
                            output=[t for _, t in pairs], start_values=start_values)
    t_fmu = np.asarray(res["time"], dtype=float)
    keep = np.concatenate([np.diff(t_fmu) > 0, [True]])   # drop the first of duplicated (event) times
    units = dict(system.units)
    rows: list[VariableError] = []
    native_traj: dict[str, np.ndarray] = {}
    fmu_traj: dict[str, np.ndarray] = {}
    for path, target in pairs:
        if path not in ref:
            continue
        a = np.asarray(ref[path], dtype=float)
        b = np.interp(times, t_fmu[keep], np.asarray(res[target], dtype=float)[keep])
        err = float(np.max(np.abs(a - b)))
        scale = float(np.max(np.abs(a)))
        rows.append(VariableError(path, target, err, err / scale if scale > 0 else err, units.get(path, "")))
        native_traj[path], fmu_traj[path] = a, b
    rows.sort(key=lambda r: (-r.max_rel, r.name))
    plot_path = _plot(Path(plot), times, native_traj, fmu_traj, rows, max_panels) if plot is not None else None
    return Comparison(rows, times, native_traj, fmu_traj, fmi_type, plot_path)
