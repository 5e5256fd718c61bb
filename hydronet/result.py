"""``Result``: the trajectories of a simulation, indexed by dotted path."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .util import suggest

__all__ = ["Result"]


@dataclass
class Result:
    """Simulation output.

    ``res["vol.port.p"]`` is the trajectory of any variable or alias (port variables included);
    ``res.t`` the time grid [s]. ``res.stats`` holds solver counters; ``res.events`` the state
    events found (scipy solvers).
    """

    t: np.ndarray
    paths: list[str]
    values: np.ndarray                        # shape (len(t), len(paths))
    units: dict[str, str]
    states: list[str]
    solver: str
    stats: dict[str, float] = field(default_factory=dict)
    events: list[tuple[str, float]] = field(default_factory=list)
    params: dict[str, float] = field(default_factory=dict)
    name: str = ""

    def __post_init__(self) -> None:
        self._index = {p: i for i, p in enumerate(self.paths)}

    def __getitem__(self, path: str) -> np.ndarray:
        try:
            return self.values[:, self._index[path]]
        except KeyError:
            raise KeyError(f"result of {self.name}: no variable '{path}'{suggest(path, self.paths)}") from None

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
        np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        return path

    def plot(self, *paths: str, ax: Any = None, file: str | Path | None = None, scale: dict | None = None):
        """Plot paths over time; paths with the same unit share an axis (pressures shown in bar).

        Parameters
        ----------
        *paths : str
            Variables to plot (default: the states).
        ax : matplotlib axis, optional
            Draw into this axis instead of a new figure.
        file : str or Path, optional
            Save the figure there (PNG).
        scale : dict, optional
            Extra factor per path (e.g. ``{"clutch.x_K": 1e3}``).
        """
        import matplotlib
        if file is not None:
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
            # hydraulics reads pressures in bar; the data (CSV, pandas) stay SI
            shown, factor = ("bar", 1e-5) if unit == "Pa" else (unit, 1.0)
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
            fig.savefig(file, dpi=120)
        return fig
