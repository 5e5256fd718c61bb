"""Physical range of an operating point: absolute pressures, bulk modulus, finite values.

A root of the steady-state equations is only an operating point when it is physical. The checks:

* every value (state, tear variable, output) is finite;
* every absolute pressure -- an ``across`` variable in Pa (a hydraulic port pressure) or a state
  in Pa (a volume's pressure) -- is at or above the lowest pressure its fluid can carry: the
  fluid's vapour pressure ``<fluid>.p_vap`` [Pa] where the fluid model declares one (a root
  below it is an error; the default ``Fluid`` declares one and floors volumes there by gas
  release), else 0 Pa absolute. A fluid without ``p_vap`` (or with ``air_release = 0``, whose
  pressure may fall below vacuum) gets a :class:`CavitationWarning` naming the variable and
  component for a root below vacuum, not a refusal (``warnings.simplefilter("error",
  CavitationWarning)`` refuses it);
* the bulk modulus of the oil, ``E0 + Kp*p`` [Pa], is positive at every such pressure. A root
  where it vanishes is spurious: ``V/E(p) * p' = q`` is satisfied there by ``E = 0``, not by a
  balance of flows.

Pressure differences (``dp`` of an orifice, in Pa, kind ``internal``) may be negative and are
not checked.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import HydronetWarning
from ..system import System

__all__ = ["PressureCheck", "pressure_checks", "RangeViolation", "first_violation", "batch_physical",
           "CavitationWarning", "trajectory_violations", "trajectory_in_range"]


class CavitationWarning(HydronetWarning):
    """An absolute pressure below vacuum where the fluid has no cavitation model (no ``p_vap``), or
    below the vapour pressure where it has one but ``air_release = 0`` turned it off."""

#: relative allowance below the limit (rounding of a root near vacuum) [-] of the nominal pressure
_SLACK = 1e-9
#: a bulk modulus at or below this fraction of E0 counts as zero (a root of E0 + Kp*p = 0 to rounding) [-]
_SLACK_E = 1e-6


@dataclass(frozen=True)
class PressureCheck:
    """One absolute pressure to check: where it is read, its component and its fluid's parameters."""

    path: str                 # output path (or state path) of the pressure
    owner: str                # component that declares it
    state: int | None         # index in x when it is a state, else None
    output: int | None        # index in y when it is an output, else None
    fluid: str                # fluid prefix ("fluid", "line.fluid")
    i_E0: int | None          # parameter index of <fluid>.E0
    i_Kp: int | None          # parameter index of <fluid>.Kp
    i_pvap: int | None        # parameter index of <fluid>.p_vap, None: limit 0 Pa absolute
    nominal: float            # nominal value [Pa] (for the rounding allowance)
    i_air: int | None = None  # parameter index of <fluid>.air_release (0 there: no floor, limit 0 Pa)


def _owner(system: System, path: str) -> str:
    info = system.variables.get(path)
    owner = getattr(info, "owner", None) or system.owners.get(path)
    return owner or path.rsplit(".", 1)[0]


def pressure_checks(system: System) -> list[PressureCheck]:
    """The absolute pressures of ``system`` (cached in ``system.cache``)."""
    def build() -> list[PressureCheck]:
        pidx = {name: i for i, name in enumerate(system.parameters)}
        oidx = {name: i for i, name in enumerate(system.outputs)}
        sidx = {name: i for i, name in enumerate(system.states)}
        paths: list[str] = []
        for path in system.states:
            if system.units.get(path) == "Pa":
                paths.append(path)
        for path, info in system.variables.items():
            if getattr(info, "kind", None) == "across" and getattr(info, "unit", None) == "Pa" \
                    and path in oidx and path not in sidx:
                paths.append(path)
        out = []
        for path in paths:
            owner = _owner(system, path)
            fluid = system.fluid_of.get(owner, "fluid")
            info = system.variables.get(path)
            nominal = float(getattr(info, "nominal", 1e5) or 1e5)
            out.append(PressureCheck(path, owner, sidx.get(path), oidx.get(path), fluid, pidx.get(f"{fluid}.E0"),
                                     pidx.get(f"{fluid}.Kp"), pidx.get(f"{fluid}.p_vap"), abs(nominal),
                                     pidx.get(f"{fluid}.air_release")))
        return out
    return system.cache.get("pressure_checks", build)


@dataclass(frozen=True)
class RangeViolation:
    """The first value of an operating point outside the physical range."""

    kind: str                 # "nonfinite", "bulk_modulus", "pressure" or "vacuum" (no p_vap: a warning)
    path: str
    owner: str
    value: float
    limit: float              # the limit crossed [Pa] (NaN for "nonfinite")
    state: int | None = None  # state index when the variable is a state

    def describe(self) -> str:
        """One phrase naming the variable, its component and the limit."""
        if self.kind == "nonfinite":
            return f"{self.path} (component {self.owner}) is {self.value}"
        if self.kind == "bulk_modulus":
            return (f"{self.path} = {self.value:.6g} Pa (component {self.owner}), where the oil's bulk modulus "
                    f"E0 + Kp*p = {self.limit:.3g} Pa is zero or negative (to rounding)")
        if self.kind == "vacuum":
            return (f"{self.path} = {self.value:.6g} Pa (component {self.owner}) is below vacuum (0 Pa absolute); "
                    "its fluid has no cavitation model (no vapour pressure p_vap, or air_release = 0), so the value is "
                    "not physical")
        return (f"{self.path} = {self.value:.6g} Pa (component {self.owner}) is below the vapour pressure of its "
                f"fluid, {self.limit:.6g} Pa")


def first_violation(system: System, x: np.ndarray, z: np.ndarray, p: np.ndarray,
                    y: np.ndarray) -> RangeViolation | None:
    """The first value outside the physical range at ``(x, z, p)`` with outputs ``y``, or None.

    Order: non-finite values (states, tear variables, outputs), then a vanishing bulk modulus,
    then pressures below the fluid's limit.
    """
    for names, vals in ((system.states, x), (system.algebraics, z), (system.outputs, y)):
        bad = np.flatnonzero(~np.isfinite(vals))
        if bad.size:
            path = names[int(bad[0])]
            hit = system.state_of(path) if names is not system.states else (int(bad[0]), 1.0)
            return RangeViolation("nonfinite", path, _owner(system, path), float(vals[bad[0]]), float("nan"),
                                  hit[0] if hit else None)
    checks = pressure_checks(system)
    values = [float(x[c.state]) if c.state is not None else float(y[c.output]) for c in checks]
    for c, val in zip(checks, values):
        if c.i_E0 is None:
            continue
        e0 = float(p[c.i_E0])
        e = e0 + (float(p[c.i_Kp]) if c.i_Kp is not None else 0.0) * val
        if e <= _SLACK_E * abs(e0):
            return RangeViolation("bulk_modulus", c.path, c.owner, val, e, c.state)
    for c, val in zip(checks, values):
        floor = _has_floor(c, p)
        limit = float(p[c.i_pvap]) if floor else 0.0
        if val < limit - _SLACK * c.nominal:
            return RangeViolation("pressure" if floor else "vacuum", c.path, c.owner, val, limit, c.state)
    return None


def batch_physical(system: System, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Per row of ``x`` (shape ``(N, nx)``) with parameters ``p`` (``(N, n_p)``): True where every
    state is finite and every pressure *state* has a positive bulk modulus and is at or above its
    fluid's vapour pressure where the fluid declares one (the cheap check of batched solves; below
    vacuum without ``p_vap`` passes, as in :func:`hydronet.steady_state` where it only warns)."""
    x = np.atleast_2d(x)
    p = np.atleast_2d(p)
    ok = np.isfinite(x).all(axis=1)
    for c in pressure_checks(system):
        if c.state is None:
            continue
        val = x[:, c.state]
        if c.i_E0 is not None:
            e = p[:, c.i_E0] + (p[:, c.i_Kp] if c.i_Kp is not None else 0.0) * val
            ok &= e > _SLACK_E * np.abs(p[:, c.i_E0])
        if c.i_pvap is not None:
            off = p[:, c.i_air] == 0.0 if c.i_air is not None else False
            ok &= (val >= p[:, c.i_pvap] - _SLACK * c.nominal) | off
    return ok


def _gas_release_off(air: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Per check: True where its fluid's ``air_release`` (parameter index ``air``, -1: none) is 0."""
    off = np.zeros(air.shape, dtype=bool)
    has = air >= 0
    off[has] = np.asarray(p)[air[has]] == 0.0
    return off


def _has_floor(c: PressureCheck, p: np.ndarray) -> bool:
    """True where the check's fluid floors its pressure at ``p_vap`` (declared and gas release on)."""
    return c.i_pvap is not None and (c.i_air is None or float(p[c.i_air]) != 0.0)


def _state_check_arrays(system: System) -> tuple:
    """Index arrays of the pressure checks on states (cached): the checks, state indices, E0/Kp/p_vap
    parameter indices (-1: none)."""
    def build() -> tuple:
        cs = [c for c in pressure_checks(system) if c.state is not None]
        col = np.array([c.state for c in cs], dtype=int)
        e0 = np.array([-1 if c.i_E0 is None else c.i_E0 for c in cs], dtype=int)
        kp = np.array([-1 if c.i_Kp is None else c.i_Kp for c in cs], dtype=int)
        pv = np.array([-1 if c.i_pvap is None else c.i_pvap for c in cs], dtype=int)
        air = np.array([-1 if c.i_air is None else c.i_air for c in cs], dtype=int)
        nom = np.array([c.nominal for c in cs], dtype=float)
        return cs, col, e0, kp, pv, air, nom
    return system.cache.get("pressure_state_checks", build)


def _first_hit(mask: np.ndarray) -> tuple[int, int] | None:
    """(row, column) of the first True of a 2-D mask in row order, or None."""
    rows = np.flatnonzero(mask.any(axis=1))
    if not rows.size:
        return None
    r = int(rows[0])
    return r, int(np.flatnonzero(mask[r])[0])


def trajectory_violations(system: System, x: np.ndarray, p: np.ndarray) -> tuple:
    """The first range violations along a state trajectory ``x`` (shape ``(N, nx)``, SI units).

    Vectorized over the rows and the pressure states (a few array operations per run).

    Returns
    -------
    error : tuple (row, RangeViolation) or None
        The earliest row with a non-finite state, a pressure state where the bulk modulus
        ``E0 + Kp*p`` [Pa] is at or below zero, or one below its fluid's vapour pressure ``p_vap``.
    vacuum : tuple (row, RangeViolation) or None
        The earliest row with a pressure state below 0 Pa absolute whose fluid has no ``p_vap``
        (a :class:`CavitationWarning`, not an error).
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    found: list[tuple[int, RangeViolation]] = []
    hit = _first_hit(~np.isfinite(x))
    if hit is not None:
        path = system.states[hit[1]]
        found.append((hit[0], RangeViolation("nonfinite", path, _owner(system, path), float(x[hit]), float("nan"),
                                             hit[1])))
    cs, col, e0, kp, pv, air, nom = _state_check_arrays(system)
    pv = np.where(_gas_release_off(air, p), -1, pv)   # gas release off: no floor
    vacuum = None
    if cs:
        with np.errstate(invalid="ignore", over="ignore"):
            xp = x[:, col]
            has_e = e0 >= 0
            E0 = np.where(has_e, p[np.maximum(e0, 0)], 1.0)
            Kp = np.where(kp >= 0, p[np.maximum(kp, 0)], 0.0)
            E = E0 + Kp * xp
            hit = _first_hit(has_e & (E <= _SLACK_E * np.abs(E0)))
            if hit is not None:
                c = cs[hit[1]]
                found.append((hit[0], RangeViolation("bulk_modulus", c.path, c.owner, float(xp[hit]), float(E[hit]),
                                                     c.state)))
            limit = np.where(pv >= 0, p[np.maximum(pv, 0)], 0.0)
            below = xp < limit - _SLACK * nom
            hit = _first_hit(below & (pv >= 0))
            if hit is not None:
                c = cs[hit[1]]
                found.append((hit[0], RangeViolation("pressure", c.path, c.owner, float(xp[hit]), float(limit[hit[1]]),
                                                     c.state)))
            hit = _first_hit(below & (pv < 0))
            if hit is not None:
                c = cs[hit[1]]
                vacuum = (hit[0], RangeViolation("vacuum", c.path, c.owner, float(xp[hit]), 0.0, c.state))
    error = min(found, key=lambda rv: rv[0]) if found else None
    return error, vacuum


def trajectory_in_range(system: System, xs: np.ndarray, xn: np.ndarray, p: np.ndarray) -> bool:
    """Quick pass of :func:`trajectory_violations` on scaled states ``xs`` (``x = xs*xn``): True
    when every state is finite and every pressure state stays above its bulk-modulus root and its
    fluid's limit (vapour pressure or vacuum). One min/max reduction over the trajectory; False
    means "look closer", not necessarily a violation."""
    if not xs.size:
        return True
    lo, hi = xs.min(axis=0), xs.max(axis=0)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return False
    cs, col, e0, kp, pv, air, nom = _state_check_arrays(system)
    pv = np.where(_gas_release_off(air, p), -1, pv)   # gas release off: no floor
    if not cs:
        return True
    has_e = e0 >= 0
    E0 = np.where(has_e, p[np.maximum(e0, 0)], 1.0)
    Kp = np.where(kp >= 0, p[np.maximum(kp, 0)], 0.0)
    if np.any(has_e & (Kp < 0)):
        return False
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.where(Kp > 0, (_SLACK_E * np.abs(E0) - E0) / Kp, np.where(E0 > _SLACK_E * np.abs(E0), -np.inf, np.inf))
    root = np.where(has_e, root, -np.inf)
    limit = np.where(pv >= 0, p[np.maximum(pv, 0)], 0.0) - _SLACK * nom
    low = lo[col] * xn[col]
    return bool(np.all(low > root) and np.all(low >= limit))
