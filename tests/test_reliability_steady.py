"""Operating points: Newton, then pseudo-transient continuation; non-physical roots refused.

Every registered circuit has an operating point from its defaults (and the CLI's ``steady`` and
``eig`` pass on all of them); a flow into a closed volume is named as having no equilibrium;
pseudo-transient continuation lands on Newton's root where both work; a root below the vapour
pressure is refused by ``steady_state`` and ``simulate(init="steady")`` (below vacuum where the
fluid has no cavitation model: a warning); a root where the bulk modulus vanishes is refused by
the batched Newton solve too.
"""
from __future__ import annotations

import functools
import re

import numpy as np
import pytest

import hydronet as hn
from conftest import stiff_two_volumes as two_volumes
from hydronet import Parameter
from hydronet.cli import main
from hydronet.components import FlowSource, Fluid, Orifice, Tank, Volume
from hydronet.errors import HydronetError, InitializationError
from hydronet.solvers.initialization import _scales, newton_batch, pseudo_transient
from hydronet.solvers.operating_range import CavitationWarning, first_violation, pressure_checks

CIRCUITS = hn.circuits.names()


@functools.lru_cache(maxsize=None)
def compiled(name: str) -> hn.System:
    return hn.compile(hn.circuits.get(name))


def scaled_xdot(system: hn.System, op: hn.OperatingPoint) -> np.ndarray:
    """State derivatives at ``op`` divided by the nominal values [1/s]."""
    xdot = np.array(system.f_ode(op.t, op.x, op.z, op.p, op.u)).ravel()
    return xdot / _scales(system)[:system.nx]


def pressures(system: hn.System, op: hn.OperatingPoint) -> dict[str, float]:
    """Every absolute pressure (ports and pressure states) at ``op`` [Pa]."""
    return {c.path: (op.x[c.state] if c.state is not None else op.values[c.path]) for c in pressure_checks(system)}


def closed_volume(kp: float | None = None) -> hn.Circuit:
    """A constant flow source into a closed volume: no steady state exists."""
    c = hn.Circuit("closed", fluid=Fluid(Kp=kp) if kp is not None else None)
    src = c.add("src", FlowSource(q=1e-4))
    vol = c.add("vol", Volume(V=1e-3))
    c.connect(src.port, vol.port)
    return c


class VapourFluid(Fluid):
    """The default oil with a vapour pressure (a fluid model that declares one)."""

    p_vap = Parameter(2e3, "Pa", bounds=(0.0, None), description="vapour pressure")


def suction(fluid: Fluid | None = None) -> hn.Circuit:
    """A flow source drawing 0.1 l/s out of a volume through a small orifice from the tank:
    the only root has the volume at -1.2e7 Pa absolute (the suction side cavitates)."""
    c = hn.Circuit("suction", fluid=fluid)
    tank = c.add("tank", Tank(p=1e5))
    inlet = c.add("inlet", Orifice(A=1e-6))
    vol = c.add("suction_vol", Volume(V=1e-4))
    draw = c.add("draw", FlowSource(q=-1e-4))
    c.connect(tank.port, inlet.a)
    c.connect(inlet.b, vol.port, draw.port)
    return c


# --------------------------------------------------------------------------------------------
# every registered circuit


@pytest.mark.parametrize("name", CIRCUITS)
def test_every_registered_circuit_has_a_physical_operating_point(name):
    system = compiled(name)
    op = hn.steady_state(system)
    assert op.residual <= 1e-9
    free = ~system.fixed_mask()            # states declared fixed=True are held at their start
    assert np.max(np.abs(scaled_xdot(system, op)[free]), initial=0.0) < 1e-6, name
    assert all(np.isfinite(v) for v in op.values.values())
    p = pressures(system, op)
    assert all(v >= 0.0 for v in p.values()), {k: v for k, v in p.items() if v < 0}
    assert first_violation(system, op.x, op.z, op.p, np.array(list(op.values.values()))) is None


@pytest.mark.parametrize("name", ["clutch_actuation", "vane_pump_system"])
def test_operating_point_at_the_end_of_the_scenario_is_where_the_simulation_settles(name):
    """Both failed from the defaults before (Newton alone); the inputs are evaluated at ``t``."""
    system = compiled(name)
    t_end = hn.circuits.get(name).metadata["t_end"]
    res = hn.simulate(system, t_end)
    op = hn.steady_state(system, t=t_end)
    x_sim = np.array([res.final(s) for s in system.states])
    scale = _scales(system)[:system.nx]
    for path, a, b, n in zip(system.states, op.x, x_sim, scale):
        if system.units.get(path) == "m/s":
            continue                       # velocities settle to ~0 either way
        assert a == pytest.approx(b, rel=1e-3, abs=1e-3 * n), path


def test_clutch_operating_point_at_t0_is_the_filled_clutch_under_the_idle_demand():
    """At t = 0 the demand is the valve's preload (20 N): the valve leaks the clutch full to its
    kiss point over seconds; the operating point has the piston there, at rest and stable."""
    system = compiled("clutch_actuation")
    op = hn.steady_state(system)
    assert op["clutch.x_K"] == pytest.approx(2e-3, rel=2e-3)           # x_fill
    assert op["clutch.v_K"] == pytest.approx(0.0, abs=1e-9)
    assert 1e5 < op["clutch.p_K"] < 3e5                                 # barely above tank
    assert 14e5 < op["line.port.p"] < 18e5                              # the main regulator's set pressure


# --------------------------------------------------------------------------------------------
# no equilibrium, non-physical roots


def test_flow_into_closed_volume_has_no_equilibrium_and_names_the_volume():
    system = hn.compile(closed_volume())
    with pytest.raises(InitializationError) as err:
        hn.steady_state(system)
    msg = str(err.value)
    assert "'vol'" in msg and "vol.port.p" in msg
    assert "no equilibrium" in msg and "closed volume" in msg
    assert "bulk modulus" in msg and "q = 0.0001 m^3/s" in msg
    assert isinstance(err.value, HydronetError) and isinstance(err.value, RuntimeError)


def test_flow_into_closed_volume_with_constant_bulk_modulus_diverges_and_names_the_volume():
    """Kp = 0: no root at all; the continuation sees the pressure grow without bound."""
    system = hn.compile(closed_volume(kp=0.0))
    with pytest.raises(InitializationError) as err:
        hn.steady_state(system)
    msg = str(err.value)
    assert "'vol'" in msg and "closed volume" in msg and "no equilibrium" in msg
    assert "grows without bound" in msg


def test_init_steady_refuses_the_closed_volume_root():
    system = hn.compile(closed_volume())
    with pytest.raises(InitializationError, match=r"closed volume.*'vol'"):
        hn.simulate(system, 0.01, init="steady")


def test_root_below_vacuum_warns_naming_volume_where_the_fluid_has_no_cavitation_model():
    with pytest.raises(InitializationError, match=r"suction_vol\.port\.p.*below the vapour pressure.*1000 Pa"):
        hn.steady_state(hn.compile(suction()))          # the default fluid floors pressures at p_vap
    system = hn.compile(suction(Fluid(air_release=0.0)))
    with pytest.warns(CavitationWarning) as rec:
        op = hn.steady_state(system)
    msg = str(rec[0].message)
    assert "suction_vol.port.p" in msg and "component suction_vol" in msg and "below vacuum" in msg
    assert "t = 0 s" in msg
    dp = 850 / 2 * (1e-4 / (0.6 * 1e-6)) ** 2                    # the turbulent orifice law
    assert op["suction_vol.port.p"] == pytest.approx(1e5 - dp, rel=1e-3)


def test_root_below_the_vapour_pressure_is_refused_naming_volume_and_limit():
    system = hn.compile(suction(VapourFluid()))
    assert "fluid.p_vap" in system.parameters
    with pytest.raises(InitializationError) as err:
        hn.steady_state(system)
    msg = str(err.value)
    assert "suction_vol.port.p" in msg and "component suction_vol" in msg
    assert "not physical" in msg and "vapour pressure" in msg and "2000 Pa" in msg
    # raising the vapour pressure parameter moves the limit with it
    with pytest.raises(InitializationError, match="5000 Pa"):
        hn.steady_state(system, params={"fluid.p_vap": 5e3})


def test_init_steady_refuses_a_root_below_the_vapour_pressure():
    system = hn.compile(suction(VapourFluid()))
    with pytest.raises(InitializationError, match=r"suction_vol\.port\.p"):
        hn.simulate(system, 0.01, init="steady")


def test_newton_batch_refuses_non_physical_roots_and_keeps_physical_ones():
    closed = hn.compile(closed_volume())
    w0 = np.ones((3, 1))
    sol = newton_batch(closed, w0, np.tile(closed.p_default, (3, 1)), np.zeros((3, 0)), max_iter=60)
    assert not sol.ok.any()
    assert np.allclose(sol.x(closed)[:, 0], -1.65e9 / 9.558, rtol=1e-6)   # converged, but E = 0 there
    system = hn.compile(two_volumes())
    op = hn.steady_state(system)
    scale = _scales(system)
    w_guess = np.tile(np.concatenate([system.x_start(), system.z_guess()]) / scale, (2, 1))
    w_guess[1] *= 30.0
    good = newton_batch(system, w_guess, np.tile(system.p_default, (2, 1)), np.zeros((2, 0)), max_iter=80)
    assert good.ok.all()
    assert np.allclose(good.x(system), op.x[None, :], rtol=1e-8)


# --------------------------------------------------------------------------------------------
# pseudo-transient continuation


@pytest.mark.parametrize("name", ["demo_pump_volume", "pressure_control_valve", "vane_pump"])
def test_pseudo_transient_continuation_reaches_newtons_root(name):
    system = compiled(name)
    op_n = hn.steady_state(system)          # Newton converges from the defaults on these
    op_p = pseudo_transient(system)
    scale = _scales(system)[:system.nx]
    assert np.max(np.abs(op_p.x - op_n.x) / scale) < 1e-8
    assert np.max(np.abs(scaled_xdot(system, op_p))) < 1e-9


def test_pseudo_transient_continuation_on_a_stiff_circuit_from_far_away():
    """Eigenvalues ~1e5 and ~1 1/s; start at 300 bar in both volumes."""
    system = hn.compile(two_volumes())
    start = {"small.port.p": 300e5, "big.port.p": 300e5}
    op_n = hn.steady_state(system)
    op_p = pseudo_transient(system, start=start)
    assert op_p.x == pytest.approx(op_n.x, rel=1e-9)
    # the physics: the orifices and the leak carry the same flow
    assert op_p["o1.a.q"] == pytest.approx(op_p["leak.a.q"], rel=1e-9)
    assert op_p["o1.a.q"] == pytest.approx(2e-12 * (op_p["big.port.p"] - 1e5), rel=1e-9)


def test_pseudo_transient_budget_ends_in_a_named_error():
    system = hn.compile(closed_volume(kp=0.0))
    with pytest.raises(InitializationError, match=r"der\(vol\.port\.p\)"):
        pseudo_transient(system, max_steps=5)


# --------------------------------------------------------------------------------------------
# the command line, in process


@pytest.mark.parametrize("name", CIRCUITS)
def test_cli_steady_and_eig_pass_on_every_circuit(name, capsys):
    assert main(["steady", name]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    system = compiled(name)
    for s in system.states:
        assert re.search(rf"^{re.escape(s)}\s+\S+ \[", out, re.M), s
    assert main(["eig", name]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "operating point:" in out and re.search(r"max Re\(lambda\) = \S+ 1/s", out)


def test_cli_steady_reports_no_equilibrium_in_one_line(capsys, monkeypatch):
    monkeypatch.setattr(hn.circuits.registry, "_REGISTRY", dict(hn.circuits.registry._REGISTRY))
    hn.circuits.register("closed_volume_test")(lambda: closed_volume())
    assert main(["steady", "closed_volume_test"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "closed volume" in err and "'vol'" in err


def test_nan_start_is_refused_up_front_naming_the_state():
    system = hn.compile(two_volumes())
    with pytest.raises(InitializationError, match=r"start value of big\.port\.p is nan"):
        hn.steady_state(system, start={"big.port.p": float("nan")})
