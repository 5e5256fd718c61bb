"""Reliability catalogue: bad input and faults a new user meets, each answered by a hydronet error.

Every case is one row of a table ``(id, callable, hydronet type, builtin type, regex)``: calling it
must raise the hydronet exception (also an instance of the builtin a caller would catch without
knowing hydronet) whose message names the culprit (``regex`` is searched in it). Warnings are
turned into errors for the cases whose answer is a :class:`~hydronet.errors.HydronetWarning`.

Command-line cases run ``hydronet.cli.main`` in process: exit status 2 and one ``error:`` line.
"""
from __future__ import annotations

import math
import re
import warnings
from typing import Callable

import casadi as ca
import numpy as np
import pytest

import hydronet as hn
from conftest import drain, pump_into_closed_volume
from hydronet import analysis as an
from hydronet.components import (Constant, ControlledPressureSource, FixedDisplacementPump, Fixed, FlowSource, Fluid,
                                 Mass, Orifice, PressureSource, Spring, Tank, Volume)
from hydronet.components.base import HydraulicTwoPort
from hydronet.errors import (ConnectionError_, FileError, HighIndexError, HydronetError, HydronetWarning,
                             InitializationError, ModelError, ParameterError, SolverError, StructureError,
                             UnknownPathError)


# --------------------------------------------------------------------------------------------
# builders


_CACHE: dict[str, object] = {}


def drain_system():
    if "drain" not in _CACHE:
        _CACHE["drain"] = hn.compile(drain(p0=5e5))
    return _CACHE["drain"]


def drain_op():
    if "op" not in _CACHE:
        _CACHE["op"] = hn.steady_state(drain_system())
    return _CACHE["op"]


def drain_result():
    if "res" not in _CACHE:
        _CACHE["res"] = hn.simulate(drain_system(), 0.01, n_points=5)
    return _CACHE["res"]


def sim(**kw):
    return hn.simulate(drain_system(), kw.pop("t_end", 0.01), **kw)


def circuit_with(*pairs, connect=()) -> hn.Circuit:
    c = hn.Circuit("case")
    for name, comp in pairs:
        c.add(name, comp)
    for ports in connect:
        c.connect(*[_port(c, p) for p in ports])
    return c


def _port(c: hn.Circuit, path: str):
    comp, port = path.split(".")
    return getattr(c.components[comp], port)


def compile_(*pairs, connect=()):
    return lambda: hn.compile(circuit_with(*pairs, connect=connect))


class Vec(hn.Component):
    port = hn.HydraulicPort()

    def equations(self):
        return [hn.Eq(ca.vertcat(self.port.q, self.port.q), 0)]


class StrSide(hn.Component):
    port = hn.HydraulicPort()

    def equations(self):
        return [hn.Eq(self.port.q, "abc")]


class Boom(hn.Component):
    port = hn.HydraulicPort()

    def equations(self):
        return [hn.Eq(self.port.q, 1 / 0)]


class NotEq(hn.Component):
    port = hn.HydraulicPort()

    def equations(self):
        return [self.port.q]


class Stray(hn.Component):
    port = hn.HydraulicPort()

    def equations(self):
        return [hn.Eq(self.port.q, ca.SX.sym("k") * self.port.p)]


class TooFew(hn.Component):
    a = hn.HydraulicPort()
    b = hn.HydraulicPort()

    def equations(self):
        return [hn.Eq(self.a.q, 1e-5)]


class Doubler(hn.Component):
    a = hn.HydraulicPort()
    b = hn.HydraulicPort()

    def equations(self):
        return [hn.Eq(self.b.p, 2 * self.a.p), hn.Eq(self.a.q + 2 * self.b.q, 0)]


class Dangling(hn.Component):
    port = hn.HydraulicPort()
    x = hn.Variable(0.0)
    y = hn.Variable(0.0)

    def equations(self):
        return [hn.Eq(self.port.q, 0), hn.Eq(hn.der(self.x), -self.x), hn.Eq(self.x, 1.0)]


class PositionSource(hn.Component):
    flange = hn.Flange()
    speed = hn.Parameter(0.01, "m/s")

    def equations(self):
        return [hn.Eq(self.flange.s, self.speed * hn.time)]


class BadRequire(hn.Component):
    port = hn.HydraulicPort()
    k = hn.Parameter(1.0)

    def equations(self):
        return [hn.Eq(self.port.q, 0)]

    def constraints(self):
        return [hn.Require(self.k > 0, "kk", "k must be positive")]


class BlowUp(hn.Component):
    x = hn.Variable(1.0, fixed=True)

    def equations(self):
        return [hn.Eq(hn.der(self.x), self.x ** 2)]


def foreign_reader():
    c = drain()
    v = c.components["v"]

    class Spy(hn.Component):
        port = hn.HydraulicPort()

        def equations(self):
            return [hn.Eq(self.port.q, 1e-12 * v.port.p)]

    s = c.add("spy", Spy())
    c.connect(s.port, c.components["t"].port)
    return hn.compile(c)


def ring(kind: str):
    c = hn.Circuit("ring")
    make = Orifice if kind == "orifice" else Spring
    parts = [c.add(f"r{i}", make()) for i in range(3)]
    for i in range(3):
        c.connect(parts[i].b, parts[(i + 1) % 3].a)
    return hn.compile(c)


def same_instance_twice():
    c = hn.Circuit("c")
    v = Volume()
    c.add("a", v)
    c.add("b", v)


def add_twice():
    c = hn.Circuit("c")
    c.add("v", Volume())
    c.add("v", Volume())


def connect_(*kinds):
    def run():
        c = hn.Circuit("c")
        v = c.add("v", Volume())
        m = c.add("m", Mass())
        ports = {"v": v.port, "m": m.a, "3": 3.0}
        c.connect(*[ports[k] for k in kinds])
    return run


def never_added():
    c = drain()
    c.connect(c.components["v"].port, Tank().port)
    return hn.compile(c)


def linear_model():
    return an.linearize(drain_system(), drain_op(), inputs=["o.A"], outputs=["v.port.p"])


def not_steady():
    op = drain_op()
    import dataclasses
    far = dataclasses.replace(op, x=np.array([5e5]))
    return an.linearize(drain_system(), far)


def csv_to_directory(tmp):
    return drain_result().to_csv(tmp)


def pump_into_closed_volume_run():
    res = hn.simulate(hn.compile(pump_into_closed_volume()), 10.0, n_points=3)
    if not np.all(np.isfinite(res.values)):
        raise AssertionError("non-finite values in the result, silently")
    return res


def _with_fluid(fluid: Fluid) -> hn.Circuit:
    c = hn.Circuit("fluid_case", fluid=fluid)
    c.add("v", Volume())
    return c


def uncompiled():
    return hn.simulate(drain(), 0.1)


def as_errors(fn: Callable) -> Callable:
    def run():
        with warnings.catch_warnings():
            warnings.simplefilter("error", HydronetWarning)
            return fn()
    return run


# --------------------------------------------------------------------------------------------
# the table: id, callable, hydronet type, builtin, regex [, xfail reason]

CASES = [
    # -- construction
    ("volume_p0_text", lambda: Volume(p0="abc"), ParameterError, ValueError, r"Volume\.p0: .*number.*'abc'"),
    ("volume_p0_positional_text", lambda: Volume("abc"), ParameterError, ValueError, r"Volume\.p0"),
    ("volume_p0_nan", lambda: Volume(p0=math.nan), ParameterError, ValueError, r"Volume\.p0: .*finite"),
    ("mass_v0_text", lambda: Mass(v0="fast"), ParameterError, ValueError, r"Mass\.v0"),
    ("volume_V_text", lambda: Volume(V="big"), ParameterError, ValueError, r"Volume\.V: expected a number"),
    ("unknown_keyword", lambda: Volume(VV=1e-3), ParameterError, ValueError, r"'VV'.*did you mean: V"),
    ("set_unknown_parameter", lambda: Orifice().set_parameter("AA", 1.0), ParameterError, ValueError,
     r"no parameter 'AA'.*did you mean: A"),
    ("set_unknown_start", lambda: Volume().set_start("port.pp", 1.0), ParameterError, ValueError,
     r"no variable 'port\.pp'.*did you mean: port\.p"),
    ("unknown_unit_target", lambda: Volume(units={"port.x": "Pa"}), ParameterError, ValueError, r"'port\.x'"),
    ("variable_nominal_zero", lambda: hn.Variable(nominal=0.0), ModelError, ValueError, r"nominal must be"),
    ("parameter_default_text", lambda: hn.Parameter("x"), ModelError, ValueError, r"Parameter: default value"),
    ("der_outside_compile", lambda: hn.der(1.0), ModelError, ValueError, r"der\(\) can only be used inside"),
    ("name_not_identifier", lambda: hn.Circuit("c").add("1bad", Volume()), ModelError, ValueError,
     r"'1bad' must be a Python identifier"),
    ("name_twice", add_twice, ModelError, ValueError, r"'v' already exists"),
    ("name_fluid_reserved", lambda: hn.Circuit("c").add("fluid", Volume()), ModelError, ValueError, r"reserved"),
    ("add_not_a_component", lambda: hn.Circuit("c").add("x", 3.0), ModelError, ValueError,
     r"'x' must be a Component or a Circuit, got float"),
    ("same_instance_twice", same_instance_twice, ModelError, ValueError, r"same instance is added as 'a' and 'b'"),
    ("add_partial", lambda: hn.Circuit("c").add("tp", HydraulicTwoPort()), ModelError, ValueError,
     r"'tp' is a HydraulicTwoPort, a partial"),
    ("connect_one_port", connect_("v"), ConnectionError_, ValueError, r"at least two ports"),
    ("connect_not_a_port", connect_("v", "3"), ConnectionError_, ValueError, r"takes ports, got 3\.0"),
    ("connect_kinds", connect_("v", "m"), ConnectionError_, ValueError,
     r"cannot connect hydraulic port v\.port to translational port m\.a"),
    ("connect_port_to_itself", connect_("v", "v"), ConnectionError_, ValueError, r"port v\.port appears twice"),
    ("expose_bad_name", lambda: hn.Circuit("c").expose("2x", Volume().port), ModelError, ValueError, r"'2x'"),
    # -- structure (compile)
    ("compile_not_a_circuit", lambda: hn.compile(Volume()), ModelError, ValueError, r"takes a Circuit, got Volume"),
    ("empty_circuit", lambda: hn.compile(hn.Circuit("nothing")), ModelError, ValueError,
     r"circuit nothing has no components"),
    ("eq_vector_side", compile_(("vv", Vec())), ModelError, ValueError, r"^vv \(Vec\).*Eq needs scalar sides"),
    ("eq_text_side", compile_(("ss", StrSide())), ModelError, ValueError, r"^ss \(StrSide\).*right side"),
    ("equations_raise", compile_(("boom", Boom())), ModelError, ValueError, r"boom \(Boom\).*division by zero"),
    ("equations_not_eq", compile_(("ne", NotEq())), ModelError, ValueError, r"ne: .*must return Eq objects"),
    ("stray_symbol", compile_(("st", Stray())), ModelError, ValueError, r"st \(Stray\).*symbol 'k'"),
    ("reads_other_component", foreign_reader, ModelError, ValueError,
     r"spy \(Spy\).*reads 'v\.port\.p' of component v"),
    ("unbalanced", compile_(("bad", TooFew())), ModelError, ValueError, r"bad \(TooFew\) is unbalanced"),
    ("require_unknown_parameter", compile_(("br", BadRequire())), ModelError, ValueError,
     r"br: a Require names 'kk'"),
    ("never_added", never_added, ConnectionError_, ValueError, r"port Tank\.port .*never"),
    ("two_signal_outputs", compile_(("a", Constant()), ("b", Constant()), ("cs", ControlledPressureSource()),
                                    connect=[("a.y", "b.y", "cs.u")]), ConnectionError_, ValueError,
     r"signal outputs a\.y, b\.y"),
    ("two_pressure_sources", compile_(("s1", PressureSource(p=2e5)), ("s2", PressureSource(p=3e5)), ("v", Volume()),
                                      connect=[("s1.port", "s2.port", "v.port")]), StructureError, ValueError,
     r"s1.*s2.*two sources"),
    ("flow_source_closed", compile_(("src", FlowSource())), StructureError, ValueError,
     r"src \(FlowSource\) sets a flow, but its port src\.port is not connected.*not two sources"),
    ("flow_source_dead_end", compile_(("src", FlowSource()), ("o", Orifice()), connect=[("src.port", "o.a")]),
     StructureError, ValueError, r"src \(FlowSource\).*port o\.b is not connected"),
    ("pump_both_ports_closed", compile_(("pump", FixedDisplacementPump())), StructureError, ValueError,
     r"pump\.inlet and pump\.outlet are both unconnected"),
    ("orifice_ring_no_reference", lambda: ring("orifice"), StructureError, ValueError,
     r"no pressure reference: r0, r1, r2.*Connect a Tank"),
    ("spring_ring_no_reference", lambda: ring("spring"), StructureError, ValueError,
     r"no position reference: r0, r1, r2.*Fixed"),
    ("position_source_drives_mass", compile_(("src", PositionSource()), ("m", Mass()), connect=[("src.flange", "m.a")]),
     HighIndexError, ValueError, r"src prescribes the motion of m.*Spring/Damper.*prescribe a force"),
    ("wall_holds_mass", compile_(("wall", Fixed()), ("m", Mass()), connect=[("wall.flange", "m.a")]),
     HighIndexError, ValueError, r"wall prescribes the motion of m.*Spring/Damper"),
    ("rigid_capacitances", compile_(("v1", Volume()), ("v2", Volume()), ("d", Doubler()),
                                    connect=[("v1.port", "d.a"), ("d.b", "v2.port")]), HighIndexError, ValueError,
     r"equations of d constrain the states v1\.port\.p.*put a resistance"),
    ("dangling_variable", compile_(("dang", Dangling()), ("v", Volume()), connect=[("dang.port", "v.port")]),
     StructureError, ValueError, r"dang\.y"),
    ("input_driven_volume", compile_(("cs", ControlledPressureSource()), ("v", Volume()),
                                     connect=[("cs.port", "v.port")]), StructureError, ValueError,
     r"v\.port\.p is fixed by cs.*external input"),
    ("negative_volume", lambda: hn.compile(drain(V=-1e-4)), ParameterError, ValueError, r"v\.V: must be > 0"),
    ("bulk_modulus_negative", lambda: hn.compile(_with_fluid(Fluid(E0=-1.0))), ParameterError, ValueError,
     r"fluid\.E0: must be > 0"),
    ("two_start_values", compile_(("v1", Volume(p0=10e5)), ("v2", Volume(p0=20e5)), connect=[("v1.port", "v2.port")]),
     InitializationError, RuntimeError, r"over-fixed.*v1\.port\.p.*v2\.port\.p"),
    # -- simulate arguments
    ("unknown_solver", lambda: sim(solver="cvode"), ParameterError, ValueError, r"did you mean: cvodes"),
    ("t_end_negative", lambda: sim(t_end=-1.0), ParameterError, ValueError, r"t_end"),
    ("rtol_zero", lambda: sim(rtol=0.0), ParameterError, ValueError, r"rtol must be > 0"),
    ("n_points_one", lambda: sim(n_points=1), ParameterError, ValueError, r"n_points must be >= 2"),
    ("init_unknown", lambda: sim(init="warm"), ParameterError, ValueError, r"init must be"),
    ("events_need_scipy", lambda: sim(events=[hn.Event("v.port.p", 2e5)]), ParameterError, ValueError,
     r"state events need a scipy solver"),
    ("event_unknown_path", lambda: sim(solver="bdf", events=[hn.Event("v.port.pp", 2e5)]), UnknownPathError,
     KeyError, r"'v\.port\.pp'.*did you mean: v\.port\.p"),
    ("param_unknown", lambda: sim(params={"o.AA": 1e-6}), ParameterError, ValueError, r"'o\.AA'.*did you mean: o\.A"),
    ("param_out_of_range", lambda: sim(params={"o.A": -1e-6}), ParameterError, ValueError, r"o\.A: must be > 0"),
    ("param_nan", lambda: sim(params={"o.A": math.nan}), ParameterError, ValueError, r"o\.A: must be finite"),
    ("start_unknown", lambda: sim(start={"v.port.pp": 1e5}), InitializationError, RuntimeError,
     r"unknown variable 'v\.port\.pp'"),
    ("start_not_a_state", lambda: sim(start={"o.a.q": 1.0}), InitializationError, RuntimeError,
     r"'o\.a\.q' is not a state"),
    ("max_step_negative", lambda: sim(max_step=-1e-3), ParameterError, ValueError, r"max_step"),
    ("start_nan", lambda: sim(start={"v.port.p": math.nan}), (ParameterError, InitializationError),
     (ValueError, RuntimeError), r"v\.port\.p"),
    ("atol_too_loose", as_errors(lambda: sim(atol=1e3)), HydronetWarning, UserWarning, r"atol"),
    ("simulate_uncompiled_circuit", uncompiled, HydronetError, (TypeError, ValueError), r"compile"),
    # -- physics faults
    ("blow_up", lambda: hn.simulate(hn.compile(circuit_with(("b", BlowUp()))), 2.0, solver="bdf"), SolverError, RuntimeError,
     r"failed at t = .*b\.x"),
    ("steady_without_equilibrium", lambda: hn.steady_state(hn.compile(circuit_with(
        ("m", Mass()), ("f", hn.components.ConstantForce(F=10.0)), connect=[("f.flange", "m.a")]))),
     InitializationError, RuntimeError, r"der\(m\.v\)"),
    ("negative_start_pressure", lambda: hn.simulate(hn.compile(drain(p0=-1e5)), 0.01), HydronetError,
     (ValueError, RuntimeError), r"v\.port\.p|v\.p0"),
    ("negative_source_pressure", lambda: hn.simulate(hn.compile(circuit_with(
        ("s", PressureSource(p=-5e5)), ("o", Orifice()), ("t", Tank()), connect=[("s.port", "o.a"), ("o.b", "t.port")])),
        0.01), HydronetError, (ValueError, RuntimeError), r"\bs\.p\b|s\.port\.p"),
    ("pump_into_closed_volume", pump_into_closed_volume_run, HydronetError, (ValueError, RuntimeError),
     r"vol\.port\.p|pump"),
    # -- analysis and results
    ("result_unknown_path", lambda: drain_result()["v.port.pp"], UnknownPathError, KeyError,
     r"no variable 'v\.port\.pp'.*did you mean: v\.port\.p"),
    ("result_final_unknown", lambda: drain_result().final("o.qq"), UnknownPathError, KeyError, r"'o\.qq'"),
    ("result_not_a_string", lambda: drain_result()[3], UnknownPathError, KeyError, r"dotted strings.*got 3"),
    ("output_index_unknown", lambda: drain_system().output_index("x.y"), UnknownPathError, KeyError, r"'x\.y'"),
    ("linearize_unknown_input", lambda: an.linearize(drain_system(), drain_op(), inputs=["o.AA"]), UnknownPathError,
     KeyError, r"linearize: input 'o\.AA'.*did you mean: o\.A"),
    ("linearize_unknown_output", lambda: an.linearize(drain_system(), drain_op(), outputs=["v.port.pp"]),
     UnknownPathError, KeyError, r"linearize: output 'v\.port\.pp'.*did you mean: v\.port\.p"),
    ("linearize_not_steady", as_errors(not_steady), HydronetWarning, UserWarning,
     r"not steady: der\(v\.port\.p\) = -?\d"),
    ("bode_zero_frequency", lambda: an.bode(linear_model(), "o.A", "v.port.p", [0.0, 1.0]), ParameterError,
     ValueError, r"bode: frequencies must be finite and > 0 Hz, got 0\.0"),
    ("bode_negative_frequency", lambda: an.bode(linear_model(), "o.A", "v.port.p", [-5.0]), ParameterError,
     ValueError, r"got -5\.0"),
    ("bode_nan_frequency", lambda: an.bode(linear_model(), "o.A", "v.port.p", [1.0, math.nan]), ParameterError,
     ValueError, r"got nan at index 1"),
    ("bode_unknown_input", lambda: an.bode(drain_system(), "o.AA", "v.port.p", [1.0], op=drain_op()),
     UnknownPathError, KeyError, r"bode: input 'o\.AA'.*did you mean: o\.A"),
    ("bode_unknown_output", lambda: an.bode(drain_system(), "o.A", "v.port.pp", [1.0], op=drain_op()),
     UnknownPathError, KeyError, r"bode: output 'v\.port\.pp'"),
    ("bode_model_unknown_input", lambda: an.bode(linear_model(), "o.B", "v.port.p", [1.0]), UnknownPathError,
     KeyError, r"bode: input 'o\.B' is not one of the linear model's inputs: o\.A"),
    ("frequency_response_unknown", lambda: linear_model().frequency_response([1.0], "o.A", "zz"), UnknownPathError,
     KeyError, r"'zz' is not one of the outputs"),
    ("forced_response_unknown_sine", lambda: an.forced_response(drain_system(), "sine", "v.port.p", [1.0],
                                                                amplitude=1.0), UnknownPathError, KeyError,
     r"'sine' is not a Sine block"),
    ("steady_unknown_param", lambda: hn.steady_state(drain_system(), params={"o.AA": 1.0}), ParameterError,
     ValueError, r"'o\.AA'"),
]


def _params():
    out = []
    for row in CASES:
        marks = [pytest.mark.xfail(strict=True, reason=row[5])] if len(row) > 5 else []
        out.append(pytest.param(*row[1:5], id=row[0], marks=marks))
    return out


@pytest.mark.parametrize("call, kind, builtin, pattern", _params())
def test_catalogue(call, kind, builtin, pattern):
    with pytest.raises(kind) as err:
        call()
    assert isinstance(err.value, builtin), f"{type(err.value).__mro__} is not a {builtin}"
    if kind is not HydronetWarning:
        assert isinstance(err.value, HydronetError)
    assert err.match(pattern), str(err.value)


def test_csv_onto_a_directory_is_a_file_error(tmp_path):
    with pytest.raises(FileError) as err:
        csv_to_directory(tmp_path)
    assert isinstance(err.value, OSError) and isinstance(err.value, HydronetError)
    assert str(tmp_path) in str(err.value) and "is a directory" in str(err.value)


# --------------------------------------------------------------------------------------------
# command line: exit status 2, one line "hydronet CMD: error: ...", no traceback

CLI_CASES = [
    ("unknown_circuit", ["simulate", "demo_pump_volum"], r"did you mean: demo_pump_volume"),
    ("n_points_zero", ["simulate", "demo_pump_volume", "--n-points", "0"], r"--n-points must be >= 2.*got 0"),
    ("n_points_one", ["simulate", "demo_pump_volume", "--n-points", "1"], r"--n-points must be >= 2.*got 1"),
    ("csv_is_a_directory", ["simulate", "demo_pump_volume", "--n-points", "3", "--csv", "{tmp}"],
     r"cannot write the CSV to .*: it is a directory"),
    ("csv_below_a_file", ["simulate", "demo_pump_volume", "--n-points", "3", "--csv", "{tmp}/conftest.py/x.csv"],
     r"cannot write the CSV to .*conftest\.py/x\.csv.*(Not a directory|File exists)"),
    ("output_unknown", ["simulate", "demo_pump_volume", "--n-points", "3", "--output", "vol.pp"],
     r"no variable 'vol\.pp'.*did you mean: vol\.port\.p"),
    ("set_not_a_number", ["simulate", "demo_pump_volume", "--set", "orifice.A=big"], r"'big' is not a number"),
    ("set_unknown", ["steady", "demo_pump_volume", "--set", "orifice.AA=1"], r"did you mean: orifice\.A"),
    ("option_unknown", ["report", "demo_pump_volume", "--option", "colour=red"], r"does not take the options colour"),
    ("t_end_negative", ["simulate", "demo_pump_volume", "--t-end", "-1"], r"t_end"),
    ("rtol_zero", ["simulate", "demo_pump_volume", "--rtol", "0"], r"rtol must be > 0"),
]


@pytest.mark.parametrize("argv, pattern", [pytest.param(a, p, id=i) for i, a, p in CLI_CASES])
def test_cli_catalogue(argv, pattern, tmp_path, capsys):
    from hydronet.cli import main
    (tmp_path / "conftest.py").write_text("# a file, not a folder\n")
    code = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith(f"hydronet {argv[0]}: error: "), err
    assert "Traceback" not in err
    assert re.search(pattern, lines[0]), lines[0]


def test_catalogue_size():
    """The issue asks for at least 60 cases, each naming its culprit."""
    assert len(CASES) + len(CLI_CASES) + 1 >= 60
    assert len({row[0] for row in CASES}) == len(CASES)


def test_python_if_in_equations_points_to_if_else():
    """A Python `if` on a symbol is the first mistake of a new component author: the error says what to use."""
    class Clip(hn.Component):
        port = hn.HydraulicPort()
        q0 = hn.Parameter(1e-4)

        def equations(self):
            q = self.q0 if self.port.p > 2e5 else 0.0      # decided once, on a symbol: refused
            return [hn.Eq(self.port.q, q)]

    c = hn.Circuit("clip")
    c.add("clip", Clip())
    with pytest.raises(ModelError, match=r"clip \(Clip\): equations\(\) failed: .*truth value.*casadi\.if_else"):
        hn.compile(c)
