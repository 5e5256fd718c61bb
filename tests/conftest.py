"""Shared builders for the engine tests."""
from __future__ import annotations

import os

import pytest

import hydronet as hn
from hydronet.components import ControlledFlowSource, FixedDisplacementPump, Fluid, LaminarResistance, Orifice, PressureSource, Tank, Volume


def constant_e_fluid(E: float = 1.5e9) -> Fluid:
    """A fluid with constant bulk modulus (no gas release below atmospheric), for closed-form comparisons."""
    return Fluid(E0=E, Kp=0.0, air_release=0.0)


def observer_relative_errors(res, states) -> dict:
    """|x_hat - x| per state over its largest magnitude along the run (velocities ``*.v``: at least
    0.01 m/s), for an observer block named ``observer`` (outputs ``x_hat_<state>``)."""
    import numpy as np
    out = {}
    for path in states:
        x = np.asarray(res[path])
        xh = np.asarray(res["observer.x_hat_" + path.replace(".", "_")])
        scale = max(np.abs(x).max(), 1e-2) if path.endswith(".v") else np.abs(x).max()
        out[path] = np.abs(xh - x) / scale
    return out


def stiff_two_volumes() -> hn.Circuit:
    """Supply 80 bar -> orifice -> tiny volume -> orifice -> large volume -> laminar leak -> tank:
    eigenvalues ~1e5 and ~1 1/s, one unique stable root."""
    c = hn.Circuit("stiff")
    sup = c.add("sup", PressureSource(p=80e5))
    o1 = c.add("o1", Orifice(A=2e-6))
    small = c.add("small", Volume(V=1e-7))
    o2 = c.add("o2", Orifice(A=1e-6))
    big = c.add("big", Volume(V=2e-3))
    leak = c.add("leak", LaminarResistance(G=2e-12))
    tank = c.add("tank", Tank())
    c.connect(sup.port, o1.a)
    c.connect(o1.b, small.port, o2.a)
    c.connect(o2.b, big.port, leak.a)
    c.connect(leak.b, tank.port)
    return c


def drain(**volume) -> hn.Circuit:
    """Volume (keyword arguments ``volume``) -> default orifice -> tank."""
    c = hn.Circuit("drain")
    v = c.add("v", Volume(**volume))
    o = c.add("o", Orifice())
    t = c.add("t", Tank())
    c.connect(v.port, o.a)
    c.connect(o.b, t.port)
    return c


class BlowUp(hn.Component):
    """x' = x^2 from x(0) = 1 reaches infinity at t = 1."""

    x = hn.Variable(1.0, fixed=True)

    def equations(self):
        return [hn.Eq(hn.der(self.x), self.x ** 2)]


def blow_up() -> hn.Circuit:
    """One BlowUp at ``b``: a solve past t = 1 s must fail there."""
    c = hn.Circuit("blowup")
    c.add("b", BlowUp())
    return c


def pump_into_closed_volume() -> hn.Circuit:
    """A leak-free fixed pump from a tank into a closed 10 cm^3 volume: no equilibrium."""
    c = hn.Circuit("pump_closed")
    t = c.add("t", Tank())
    p = c.add("pump", FixedDisplacementPump(C_leak=0.0))
    v = c.add("vol", Volume(V=1e-5))
    c.connect(t.port, p.inlet)
    c.connect(p.outlet, v.port)
    return c


def fed_series_orifices(E: float = 1.5e9) -> hn.Circuit:
    """Controlled flow into a volume drained through two orifices in series (a torn node), constant E."""
    c = hn.Circuit("series", fluid=constant_e_fluid(E))
    src = c.add("src", ControlledFlowSource())
    vol = c.add("vol", Volume(V=1e-4, p0=50e5))
    o1, o2 = c.add("o1", Orifice(A=1e-6)), c.add("o2", Orifice(A=2e-6))
    tank = c.add("tank", Tank(p=1e5))
    c.connect(src.port, vol.port, o1.a)
    c.connect(o1.b, o2.a)
    c.connect(o2.b, tank.port)
    return c


def series_orifices() -> hn.Circuit:
    """Supply 60 bar -> o1 -> o2 -> volume -> o3 -> tank: no volume between o1 and o2 (one tear)."""
    c = hn.Circuit("series")
    sup = c.add("sup", PressureSource(p=60e5))
    o1 = c.add("o1", Orifice(A=1e-6))
    o2 = c.add("o2", Orifice(A=2e-6))
    vol = c.add("vol", Volume(V=1e-5))
    o3 = c.add("o3", Orifice(A=1.5e-6))
    tank = c.add("tank", Tank(p=1e5))
    c.connect(sup.port, o1.a)
    c.connect(o1.b, o2.a)
    c.connect(o2.b, vol.port, o3.a)
    c.connect(o3.b, tank.port)
    return c


@pytest.fixture
def laminar_discharge():
    """Volume (p0 = 100 bar) drained through a laminar resistance to a 2 bar tank, constant E."""
    c = hn.Circuit("laminar_discharge", fluid=constant_e_fluid())
    vol = c.add("vol", Volume(V=2e-4, p0=100e5))
    res = c.add("res", LaminarResistance(G=3e-12))
    tank = c.add("tank", Tank(p=2e5))
    c.connect(vol.port, res.a)
    c.connect(res.b, tank.port)
    return c


@pytest.fixture
def orifice_drain():
    """Volume (p0 = 100 bar) drained through an orifice to a tank at 0 Pa, constant E."""
    c = hn.Circuit("orifice_drain", fluid=constant_e_fluid())
    vol = c.add("vol", Volume(V=1e-3, p0=100e5))
    ori = c.add("ori", Orifice(A=1e-6))
    tank = c.add("tank", Tank(p=0.0))
    c.connect(vol.port, ori.a)
    c.connect(ori.b, tank.port)
    return c


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory):
    """One FMU binary cache for the whole session (subprocesses of the CLI tests inherit it), so the
    tests never write to the user's ~/.cache and each generated model is compiled once."""
    path = tmp_path_factory.getbasetemp() / "hydronet_fmu_cache"
    old = os.environ.get("HYDRONET_FMU_CACHE")
    os.environ["HYDRONET_FMU_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("HYDRONET_FMU_CACHE", None)
    else:
        os.environ["HYDRONET_FMU_CACHE"] = old
