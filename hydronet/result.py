"""``Result``: the trajectories of a simulation, indexed by dotted path."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .errors import FileError, UnknownPathError
from .util import atomic_write, save_figure, suggest
from .units import display

__all__ = ["Result"]


class Result:
    """Simulation output.

    ``res["vol.port.p"]`` is the trajectory of any variable or alias (port variables included);
    ``res.t`` the time grid [s]. ``res.stats`` holds solver counters; ``res.events`` the state
    events found (scipy solvers).

    The outputs are computed when first asked for: a simulation stores its states (and what the
    outputs depend on) in ``source``; reading a state (or an alias of one) takes it straight from
    there, reading anything else, or ``values``, evaluates every output at every point once.
    A pickled Result carries the evaluated values.

    Parameters
    ----------
    t : numpy.ndarray
        Output times [s], shape (n,).
    paths : list of str
        Output paths, the columns of ``values``.
    values : numpy.ndarray or None
        Shape (n, len(paths)); None when ``source`` computes them.
    units, states, solver, stats, events, params, name
        Units by path, state paths, solver name, solver counters, state events found
        ``(path, t)``, parameter values by path and the system's name.
    source : object, optional
        Has ``outputs() -> ndarray`` (all values) and ``state_column(path) -> ndarray | None``.
    """

    def __init__(self, t: np.ndarray, paths: list[str], values: np.ndarray | None, units: dict[str, str],
                 states: list[str], solver: str, stats: dict[str, float] | None = None,
                 events: list[tuple[str, float]] | None = None, params: dict[str, float] | None = None,
                 name: str = "", *, source: Any = None) -> None:
        if values is None and source is None:
            raise ValueError(f"Result of {name}: give the values or a source computing them")
        self.t, self.paths, self.units, self.states, self.solver = t, paths, units, states, solver
        self.stats = dict(stats or {})
        self.events = list(events or [])
        self.params = dict(params or {})
        self.name = name
        self._values, self._source = values, source
        self._index = {p: i for i, p in enumerate(self.paths)}

    @property
    def values(self) -> np.ndarray:
        """Every output at every output time, shape (len(t), len(paths)), evaluated once."""
        if self._values is None:
            self._values = np.asarray(self._source.outputs(), dtype=float)
            self._source = None
        return self._values

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_values"], state["_source"] = self.values, None
        return state

    def __repr__(self) -> str:
        return (f"<Result {self.name}: {len(self.paths)} paths at {len(self.t)} times "
                f"{self.t[0]:g} .. {self.t[-1]:g} s, solver {self.solver}>" if len(self.t) else
                f"<Result {self.name}: empty>")

    def __getitem__(self, path: str) -> np.ndarray:
        """Trajectory of ``path``; an unknown path raises :class:`~hydronet.errors.UnknownPathError`
        (a ``KeyError``) with close names suggested."""
        try:
            col = self._index[path]
        except (KeyError, TypeError):
            if not isinstance(path, str):
                raise UnknownPathError(f"result of {self.name}: paths are dotted strings such as "
                                       f"'{self.paths[0] if self.paths else 'vol.port.p'}', got {path!r}") from None
            raise UnknownPathError(f"result of {self.name}: no variable '{path}'"
                                   f"{suggest(path, self.paths)}") from None
        if self._values is None:
            direct = self._source.state_column(path)
            if direct is not None:
                return direct
        return self.values[:, col]

    def _repr_html_(self) -> str:
        """Jupyter display: summary, the states' start/end/min/max and their plot
        (:func:`hydronet.notebook.result_html`)."""
        from .notebook import result_html
        return result_html(self)

    def __contains__(self, path: str) -> bool:
        return path in self._index

    def final(self, path: str) -> float:
        """Value of ``path`` at the end time."""
        return float(self[path][-1])

    def at(self, path: str, t: float) -> float:
        """Value of ``path`` at time ``t`` by linear interpolation on the output grid."""
        return float(np.interp(t, self.t, self[path]))

    def to_pandas(self, paths: list[str] | None = None):
        """DataFrame indexed by time, one column per path (all by default)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pandas is optional
            raise ImportError("Result.to_pandas() needs pandas: pip install pandas") from exc
        cols = paths or self.paths
        df = pd.DataFrame({p: self[p] for p in cols}, index=pd.Index(self.t, name="time"))
        df.attrs["units"] = {p: self.units.get(p, "") for p in cols}
        return df

    def to_csv(self, path: str | Path, paths: list[str] | None = None) -> Path:
        """Write ``time`` and the chosen paths (default all) as CSV with units in the header."""
        cols = paths or self.paths
        header = ["time [s]"] + [f"{p} [{self.units.get(p, '')}]" for p in cols]
        data = np.column_stack([self.t] + [self[p] for p in cols])
        path = Path(path)
        with atomic_write(path, "the CSV") as tmp:      # results of one system: the path says which
            np.savetxt(tmp, data, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        return path

    def plot(self, *paths: str, ax: Any = None, file: str | Path | None = None, scale: dict | None = None):
        """Plot paths over time; paths with the same unit share an axis, shown in the units an engineer
        reads (:data:`hydronet.units.DISPLAY`: pressures in bar, flows in l/min, positions in mm).

        Parameters
        ----------
        *paths : str
            Variables to plot (default: the states).
        ax : matplotlib axis, optional
            Draw into this axis instead of a new figure.
        file : str or Path, optional
            Save the figure there (PNG).
        scale : dict, optional
            Extra factor per path, applied on top of the display unit.
        """
        import matplotlib
        if file is not None:
            if Path(file).is_dir():      # refuse before drawing
                raise FileError(f"cannot write the plot of result {self.name} to {file}: it is a directory; give a "
                                "file name such as plot.png")
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        paths = paths or tuple(self.states)
        for p in paths:
            self[p]  # raises with suggestions on a bad path
        units = sorted({self.units.get(p, "") for p in paths}, key=lambda u: [self.units.get(p, "") for p in paths].index(u))
        if ax is None:
            fig, axes = plt.subplots(len(units), 1, sharex=True, figsize=(8, 2.6 * len(units)), squeeze=False)
            axes = axes[:, 0]
        else:
            fig, axes = ax.figure, [ax] * len(units)
        for a, unit in zip(axes, units):
            # hydraulics reads pressures in bar, flows in l/min, strokes in mm; the data (CSV, pandas) stay SI
            shown, factor = display(unit)
            for p in paths:
                if self.units.get(p, "") == unit:
                    k = (scale or {}).get(p, 1.0) * factor
                    a.plot(self.t, self[p] * k, label=p)
            a.set_ylabel(f"[{shown}]")
            a.grid(True, alpha=0.3)
            a.legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(self.name)
        fig.tight_layout()
        if file is not None:
            save_figure(fig, file, f"the plot of result {self.name}")
        return fig
