"""Transient ensembles: one compiled System simulated for many cases (Monte Carlo, grids).

:func:`simulate_many` runs :func:`hydronet.simulate` once per case. A case is a ``{path: value}``
mapping; each path is classified once for the whole ensemble:

* a parameter (``system.parameters``)       -> ``params``
* an external input (``system.inputs``)     -> ``inputs`` (constant over the run)
* a state or an alias of one                -> ``start``

An unknown path is a usage error and raises :class:`~hydronet.errors.ParameterError` (with close
names suggested) before any simulation starts. A case whose *values* are bad (out of range, not a
number, violating a component constraint) or whose run fails (``SolverError``, ...) does not stop
the ensemble: ``Ensemble.results[i]`` is then ``None`` and ``Ensemble.errors[i]`` a
:class:`CaseError` saying why. Every other case is still computed.

Backends (results are bit-identical on all of them; each case is one deterministic integration):

* in process: a thread pool (``simulate`` is thread-safe; SUNDIALS runs with the GIL released),
  one thread per core -- 1.6x on 2 cores for the pressure control valve, see
  ``benchmarks/bench_ensemble.py``; ``threads=1`` runs them one after the other;
* ``workers=N``: N worker processes (:func:`hydronet.parallel.run_tasks`; the pickled System is
  sent once per worker);
* ``client=``: a Dask cluster, the System scattered once per worker.

``workers=None`` (default) runs the first case in process and extrapolates: when the whole
ensemble would take less than :data:`PROCESS_MIN_SECONDS` serially (worker start-up costs about a
second per process) it stays in process, else it uses one worker process per core.
"""
from __future__ import annotations

import concurrent.futures as cf
import inspect
import math
import os
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .errors import ParameterError
from .result import Result
from .util import save_figure, suggest

__all__ = ["simulate_many", "Ensemble", "CaseError", "Metric", "parse_metric", "PROCESS_MIN_SECONDS"]

#: workers=None: estimated serial seconds below which an ensemble stays in this process
PROCESS_MIN_SECONDS = 8.0
#: ensembles with at least this many cases show a progress bar (progress=True)
PROGRESS_MIN_CASES = 10
#: keywords consumed by simulate_many itself (not passed to simulate)
_OWN_KEYWORDS = ("threads", "keep")


# --------------------------------------------------------------------------------------------
# failures


@dataclass(frozen=True)
class CaseError:
    """Why one case of an ensemble has no result.

    Attributes
    ----------
    case : int
        Index of the case.
    type : str
        Class name of the exception (``"SolverError"``, ``"ParameterError"``, ...).
    message : str
        Its message.
    t : float or None
        Time reached [s] for a ``SolverError``.
    """

    case: int
    type: str
    message: str
    t: float | None = None

    @classmethod
    def from_exception(cls, case: int, exc: BaseException) -> "CaseError":
        t = getattr(exc, "t", None)
        return cls(case, type(exc).__name__, str(exc), None if t is None else float(t))

    def exception(self) -> Exception:
        """A raisable exception of the same hydronet class when there is one (else RuntimeError)."""
        from . import errors
        kind = getattr(errors, self.type, None)
        if isinstance(kind, type) and issubclass(kind, errors.HydronetError):
            if kind is errors.SolverError:
                return errors.SolverError(self.message, self.t if self.t is not None else math.nan, {})
            return kind(self.message)
        return RuntimeError(f"{self.type}: {self.message}")

    def __str__(self) -> str:
        return f"case {self.case}: {self.type}: {self.message.strip().splitlines()[0] if self.message else ''}"


# --------------------------------------------------------------------------------------------
# metrics with a small, safe grammar


_trapezoid = getattr(np, "trapezoid", None) or np.trapz

_METRIC_KINDS = {"max": 0, "min": 0, "final": 0, "initial": 0, "mean": 0, "at": 1, "time_above": 1,
                 "time_below": 1, "first_above": 1, "first_below": 1}


@dataclass(frozen=True)
class Metric:
    """A scalar of one trajectory: ``kind:PATH[:ARG]`` (see :func:`parse_metric`)."""

    kind: str
    path: str
    arg: float | None = None

    @property
    def name(self) -> str:
        return f"{self.kind}:{self.path}" + ("" if self.arg is None else f":{self.arg:g}")

    def __call__(self, res: Result) -> float:
        y, t = res[self.path], res.t
        k, a = self.kind, self.arg
        if k == "max":
            return float(np.max(y))
        if k == "min":
            return float(np.min(y))
        if k == "final":
            return float(y[-1])
        if k == "initial":
            return float(y[0])
        if k == "mean":
            span = float(t[-1] - t[0])
            return float(_trapezoid(y, t) / span) if span > 0 else float(y[0])
        if k == "at":
            return float(np.interp(a, t, y))
        if k in ("time_above", "time_below"):
            inside = (y > a) if k == "time_above" else (y < a)
            dt = np.diff(t)
            return float(np.sum(dt * 0.5 * (inside[1:].astype(float) + inside[:-1])))
        hit = np.flatnonzero(y >= a if k == "first_above" else y <= a)
        if not len(hit):
            return math.nan
        j = int(hit[0])
        if j == 0:
            return float(t[0])
        y0, y1 = float(y[j - 1]), float(y[j])
        return float(t[j - 1] + (a - y0) * (t[j] - t[j - 1]) / (y1 - y0)) if y1 != y0 else float(t[j])


def parse_metric(spec: str) -> Metric:
    """Parse ``kind:PATH[:NUMBER]`` without evaluating any code.

    Kinds: ``max``, ``min``, ``final``, ``initial``, ``mean`` (time average) of PATH;
    ``at:PATH:T`` (value at time T [s]); ``time_above:PATH:LEVEL`` / ``time_below`` (time [s]
    spent above / below LEVEL, in PATH's unit); ``first_above:PATH:LEVEL`` / ``first_below``
    (first crossing time [s], nan if never).

    Raises
    ------
    ValueError
        The text does not follow the grammar (the message names it).
    """
    parts = [s.strip() for s in str(spec).split(":")]
    kind = parts[0].lower()
    if kind not in _METRIC_KINDS:
        raise ValueError(f"metric '{spec}': unknown kind '{parts[0]}'{suggest(kind, _METRIC_KINDS)}; "
                         f"kinds: {', '.join(_METRIC_KINDS)}")
    n_arg = _METRIC_KINDS[kind]
    if len(parts) != 2 + n_arg or not parts[1]:
        form = f"{kind}:PATH" + (":NUMBER" if n_arg else "")
        raise ValueError(f"metric '{spec}' must look like {form}")
    arg = None
    if n_arg:
        try:
            arg = float(parts[2])
        except ValueError:
            raise ValueError(f"metric '{spec}': '{parts[2]}' is not a number") from None
        if not math.isfinite(arg):
            raise ValueError(f"metric '{spec}': the number must be finite")
    return Metric(kind, parts[1], arg)


# --------------------------------------------------------------------------------------------
# the ensemble


class Ensemble:
    """Results of :func:`simulate_many`, one entry per case in the order given.

    Attributes
    ----------
    cases : list of dict
        The cases as given (path -> value).
    results : list of Result or None
        ``None`` where the case failed.
    errors : list of CaseError or None
        ``None`` where the case succeeded.
    backend : str
        ``"serial"``, ``"threads"``, ``"processes"`` or ``"dask"``.
    n_workers : int
        Threads or processes used (0 for serial).
    wall_time : float
        Seconds for the whole ensemble.
    """

    def __init__(self, name: str, t_end: float, cases: list[dict[str, float]], results: list[Result | None],
                 errors: list[CaseError | None], backend: str, n_workers: int, wall_time: float) -> None:
        self.name, self.t_end = name, float(t_end)
        self.cases, self.results, self.errors = cases, results, errors
        self.backend, self.n_workers, self.wall_time = backend, int(n_workers), float(wall_time)

    def __len__(self) -> int:
        return len(self.results)

    @property
    def ok(self) -> np.ndarray:
        """True where the case has a result."""
        return np.array([r is not None for r in self.results], dtype=bool)

    @property
    def failures(self) -> list[CaseError]:
        """The errors of the failed cases."""
        return [e for e in self.errors if e is not None]

    def __repr__(self) -> str:
        return (f"<Ensemble {self.name}: {len(self)} cases, {len(self.failures)} failed, {self.backend} "
                f"({self.n_workers} workers), {self.wall_time:.3g} s>")

    def metric(self, fn: Callable[[Result], float] | str, *, on_error: str = "raise") -> np.ndarray:
        """``fn(result)`` per case as a float array, nan where the case failed.

        Parameters
        ----------
        fn : callable or str
            A function of a :class:`Result` returning a number, or a metric text such as
            ``"max:clutch.p_K"`` (:func:`parse_metric`).
        on_error : {"raise", "nan"}
            What to do when ``fn`` raises on a result: raise (naming the case), or give nan.
        """
        if on_error not in ("raise", "nan"):
            raise ValueError(f"on_error must be 'raise' or 'nan', got {on_error!r}")
        f = parse_metric(fn) if isinstance(fn, str) else fn
        out = np.full(len(self), np.nan)
        for i, r in enumerate(self.results):
            if r is None:
                continue
            try:
                out[i] = float(f(r))
            except Exception as exc:
                if on_error == "nan":
                    continue
                raise type(exc)(f"metric {getattr(f, 'name', getattr(f, '__name__', repr(f)))} on case {i} "
                                f"{self.cases[i]}: {exc}") from exc
        return out

    def cases_frame(self):
        """One row per case: the case's values, ``ok`` and ``error`` (pandas DataFrame indexed by case)."""
        import pandas as pd
        rows = [{**c, "ok": r is not None, "error": "" if e is None else f"{e.type}: {e.message}"}
                for c, r, e in zip(self.cases, self.results, self.errors)]
        return pd.DataFrame(rows, index=pd.RangeIndex(len(rows), name="case"))

    def to_pandas(self, paths: Sequence[str] | None = None):
        """Long-format DataFrame with columns ``case, t, path, value`` (successful cases only).

        Parameters
        ----------
        paths : list of str, optional
            Variables to include (default: those of the first result that are states, or all of its
            paths when it keeps no state). Join :meth:`cases_frame` on ``case`` for the case values.
        """
        import pandas as pd
        good = [(i, r) for i, r in enumerate(self.results) if r is not None]
        if not good:
            return pd.DataFrame({"case": pd.Series(dtype=int), "t": pd.Series(dtype=float),
                                 "path": pd.Series(dtype=str), "value": pd.Series(dtype=float)})
        first = good[0][1]
        paths = list(paths) if paths else ([s for s in first.states if s in first] or list(first.paths))
        parts = []
        for i, r in good:
            for p in paths:
                y = r[p]
                parts.append(pd.DataFrame({"case": np.full(len(y), i), "t": r.t, "path": p, "value": y}))
        df = pd.concat(parts, ignore_index=True)
        df["path"] = df["path"].astype("category")
        df.attrs["units"] = {p: first.units.get(p, "") for p in paths}
        return df

    def plot(self, path: str, *, file: str | Path | None = None, ax: Any = None, band: bool = True,
             max_lines: int = 200):
        """Fan of the trajectories of ``path`` over time (pressures in bar).

        Parameters
        ----------
        path : str
            Variable to draw.
        file : str or Path, optional
            Write the figure there (PNG) with the Agg backend.
        ax : matplotlib axis, optional
            Draw into it.
        band : bool
            Shade the 5..95 % range and draw the median when all cases share one time grid.
        max_lines : int
            Draw at most this many trajectories (evenly chosen); the band uses all.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib
        if file is not None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        good = [r for r in self.results if r is not None]
        if not good:
            raise ValueError(f"ensemble of {self.name}: no successful case to plot")
        good[0][path]   # raises with suggestions
        unit = good[0].units.get(path, "")
        shown, k = ("bar", 1e-5) if unit == "Pa" else (unit, 1.0)
        if ax is None:
            fig, ax = plt.subplots(figsize=(8, 4))
        else:
            fig = ax.figure
        pick = np.unique(np.linspace(0, len(good) - 1, min(max_lines, len(good))).astype(int))
        alpha = max(0.05, min(0.6, 8.0 / len(pick)))
        for j in pick:
            ax.plot(good[j].t, good[j][path] * k, color="tab:blue", lw=0.7, alpha=alpha)
        if band and len(good) > 2 and all(len(r.t) == len(good[0].t) and np.array_equal(r.t, good[0].t) for r in good):
            ys = np.vstack([r[path] * k for r in good])
            lo, med, hi = np.percentile(ys, [5, 50, 95], axis=0)
            ax.fill_between(good[0].t, lo, hi, color="tab:orange", alpha=0.25, label="5..95 %")
            ax.plot(good[0].t, med, color="tab:red", lw=1.5, label="median")
            ax.legend(loc="best", fontsize=8)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{path} [{shown}]")
        ax.grid(True, alpha=0.3)
        n_bad = len(self) - len(good)
        ax.set_title(f"{self.name}: {len(good)} runs" + (f" ({n_bad} failed)" if n_bad else ""))
        fig.tight_layout()
        if file is not None:
            save_figure(fig, file, f"the fan plot of {self.name}")
        return fig


# --------------------------------------------------------------------------------------------
# the work of one case (module level: it pickles by name for worker processes and Dask)


def _run_case(system: Any, task: tuple) -> tuple[Result | None, CaseError | None]:
    index, t_end, params, start, inputs, kwargs, keep = task
    from .solvers import simulate
    try:
        kw = dict(kwargs)
        res = simulate(system, t_end, params=params or None, start=start or None, inputs=inputs or None, **kw)
    except Exception as exc:            # one failing case never loses the others
        return None, CaseError.from_exception(index, exc)
    if keep:
        res = _trim(res, keep)
    return res, None


def _trim(res: Result, keep: Sequence[str]) -> Result:
    cols = [res.paths.index(p) for p in keep]
    return Result(res.t, list(keep), np.ascontiguousarray(res.values[:, cols]), {p: res.units.get(p, "") for p in keep},
                  [s for s in res.states if s in keep], res.solver, res.stats, res.events, res.params, res.name)


# --------------------------------------------------------------------------------------------
# simulate_many


def _normalize_cases(cases: Any) -> list[dict[str, float]]:
    if hasattr(cases, "columns") and hasattr(cases, "to_dict"):        # a pandas DataFrame
        return [{str(k): v for k, v in row.items()} for row in cases.to_dict("records")]
    if isinstance(cases, Mapping):
        raise ParameterError("simulate_many: cases must be a list of {path: value} dicts or a DataFrame, "
                             "not one dict (wrap it in a list)")
    out = []
    for i, c in enumerate(cases):
        if not isinstance(c, Mapping):
            raise ParameterError(f"simulate_many: case {i} is a {type(c).__name__}, expected a {{path: value}} dict")
        out.append({str(k): v for k, v in c.items()})
    return out


def _classify(system: Any, paths: Iterable[str]) -> dict[str, str]:
    kinds: dict[str, str] = {}
    params, inputs = set(system.parameters), set(system.inputs)
    for path in paths:
        if path in params:
            kinds[path] = "params"
        elif path in inputs:
            kinds[path] = "inputs"
        elif system.state_of(path) is not None:
            kinds[path] = "start"
        else:
            known = list(system.parameters) + list(system.inputs) + list(system.states) + list(system.outputs)
            what = ("is a computed variable, neither a parameter, an input nor a state"
                    if path in system.outputs else "is neither a parameter, an external input nor a state")
            raise ParameterError(f"simulate_many: '{path}' {what} of {system.name}{suggest(path, known)}")
    return kinds


def _check_kwargs(system: Any, t_end: float, kwargs: dict[str, Any]) -> None:
    from .solvers.simulate import SOLVERS, simulate
    allowed = set(inspect.signature(simulate).parameters) - {"system", "t_end"}
    for k in kwargs:
        if k not in allowed:
            raise ParameterError(f"simulate_many: unknown keyword '{k}'{suggest(k, allowed | set(_OWN_KEYWORDS))}")
    if kwargs.get("progress"):
        raise ParameterError("simulate_many: progress=... is the ensemble's bar; per-run bars are not shown")
    solver = kwargs.get("solver", "cvodes")
    if solver not in SOLVERS:
        raise ParameterError(f"simulate_many: unknown solver '{solver}'{suggest(solver, SOLVERS)}")
    t0 = kwargs.get("t_start", 0.0)
    try:
        bad = not (math.isfinite(float(t_end)) and float(t_end) > float(t0))
    except (TypeError, ValueError):
        bad = True
    if bad:
        raise ParameterError(f"simulate_many: t_end must be a finite time after t_start={t0}, got {t_end!r}")


class _Bar:
    """tqdm bar on stderr (only for ensembles of PROGRESS_MIN_CASES or more); display only."""

    def __init__(self, enabled: bool, total: int, name: str) -> None:
        self.bar = None
        if enabled and total >= PROGRESS_MIN_CASES:
            try:
                from tqdm.auto import tqdm
            except ImportError:       # tqdm missing: no bar, same results
                return
            self.bar = tqdm(total=total, desc=f"{name} ensemble", unit="run", leave=False)

    def step(self, n: int = 1) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def simulate_many(system: Any, cases: Any, t_end: float, *, workers: int | None = None, client: Any = None,
                  progress: bool = True, **simulate_kwargs: Any) -> Ensemble:
    """Simulate ``system`` once per case; failures are recorded per case, never raised.

    Parameters
    ----------
    system : System
        From :func:`hydronet.compile` (without co-simulated blocks when sent to workers).
    cases : list of dict or pandas.DataFrame
        ``{path: value}`` per case (a DataFrame: one column per path, one row per case). Paths
        are parameters, external inputs or states (aliases included), in their SI units.
    t_end : float
        End time of every run [s].
    workers : int or None
        None: in process or one process per core, by the extrapolated run time (module
        docstring); 0: in process; N > 0: N worker processes.
    client : distributed.Client, optional
        Run on this Dask cluster (``workers`` is then ignored).
    progress : bool
        A tqdm bar on stderr for ensembles of 10 cases or more; it never changes the results.
    **simulate_kwargs
        Passed to every :func:`hydronet.simulate` call (``solver``, ``rtol``, ``n_points``,
        ``params``/``start``/``inputs`` shared by all cases -- a case's own values win, ...),
        except two keywords of the ensemble itself:
        ``threads`` (int, in-process threads; default one per core, 1 = one after the other) and
        ``keep`` (list of paths: each Result keeps only these, which saves memory and transfer
        in large ensembles).

    Returns
    -------
    Ensemble

    Raises
    ------
    ParameterError
        An unknown path in the cases or in ``keep``, an unknown keyword, solver or a bad
        ``t_end`` -- usage errors, found before any run starts. Bad *values* of a case are not
        raised: that case gets a :class:`CaseError` in ``Ensemble.errors``.
    """
    wall = _time.perf_counter()
    threads = simulate_kwargs.pop("threads", None)
    keep = simulate_kwargs.pop("keep", None)
    _check_kwargs(system, t_end, simulate_kwargs)
    if threads is not None and (int(threads) != threads or threads < 1):
        raise ParameterError(f"simulate_many: threads must be an integer >= 1, got {threads!r}")
    if workers is not None and (int(workers) != workers or workers < 0):
        raise ParameterError(f"simulate_many: workers must be None or an integer >= 0, got {workers!r}")
    if keep is not None:
        keep = [keep] if isinstance(keep, str) else list(keep)
        for p in keep:
            if p not in system.outputs:
                raise ParameterError(f"simulate_many: keep: no variable '{p}' in {system.name}"
                                     f"{suggest(p, system.outputs)}")
    case_list = _normalize_cases(cases)
    kinds = _classify(system, sorted({p for c in case_list for p in c}))
    base = {k: dict(simulate_kwargs.pop(k, None) or {}) for k in ("params", "start", "inputs")}
    n = len(case_list)
    results: list[Result | None] = [None] * n
    errors: list[CaseError | None] = [None] * n
    tasks: list[tuple] = []
    for i, case in enumerate(case_list):
        split = {k: dict(v) for k, v in base.items()}
        try:
            for path, value in case.items():
                try:
                    value = float(value)
                except (TypeError, ValueError):
                    raise ParameterError(f"{path}: expected a number, got {value!r}") from None
                if not math.isfinite(value):
                    raise ParameterError(f"{path}: expected a finite number, got {value!r}")
                split[kinds[path]][path] = value
            system.param_vector(split["params"])      # range and component constraints
            system.input_vector(split["inputs"])
        except Exception as exc:
            errors[i] = CaseError.from_exception(i, exc)
            continue
        tasks.append((i, float(t_end), split["params"], split["start"], split["inputs"], simulate_kwargs, keep))

    bar = _Bar(progress, n, system.name)
    bar.step(n - len(tasks))

    def store(out: tuple[Result | None, CaseError | None], task: tuple) -> None:
        results[task[0]], errors[task[0]] = out
        bar.step()

    backend, n_workers = "serial", 0
    try:
        if tasks and client is None and workers is None:
            t0 = _time.perf_counter()
            store(_run_case(system, tasks[0]), tasks[0])
            per_case = _time.perf_counter() - t0
            tasks = tasks[1:]
            cores = os.cpu_count() or 1
            if cores > 1 and per_case * len(tasks) > PROCESS_MIN_SECONDS:
                workers = cores
            else:
                workers = 0
        if not tasks:
            pass
        elif client is not None or workers:
            from .parallel import run_tasks
            outs, backend, n_workers = run_tasks(system, _run_case, tasks, workers=workers, client=client,
                                                 on_result=lambda j, r: bar.step())
            for task, out in zip(tasks, outs):
                results[task[0]], errors[task[0]] = out
        else:
            n_threads = int(threads) if threads is not None else (os.cpu_count() or 1)
            n_threads = max(1, min(n_threads, len(tasks)))
            if n_threads == 1:
                for task in tasks:
                    store(_run_case(system, task), task)
            else:
                backend, n_workers = "threads", n_threads
                with cf.ThreadPoolExecutor(max_workers=n_threads, thread_name_prefix="hydronet-ensemble") as ex:
                    futs = {ex.submit(_run_case, system, task): task for task in tasks}
                    for fut in cf.as_completed(futs):
                        store(fut.result(), futs[fut])
    finally:
        bar.close()
    return Ensemble(system.name, t_end, case_list, results, errors, backend, n_workers, _time.perf_counter() - wall)
