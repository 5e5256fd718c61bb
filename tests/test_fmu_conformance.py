"""FMUBlock conformance with Co-Simulation FMUs made by other tools (pythonfmu: FMI 2.0, pythonfmu3: FMI 3.0).

The FMU under test is ``Decay``: a Dahlquist-like explicit Euler step ``x <- x - k x h`` (so at the
communication points ``x_k = x0 (1 - k h)^k``), an Integer counter ``n`` of steps, a Boolean ``odd``
(``n`` odd), a String ``label`` and a parameter ``stop_at`` after which ``do_step`` returns False
(pythonfmu answers ``fmi2Discard`` with ``fmi2Terminated``; the FMI 3 twin returns
``terminateSimulation``). The FMI 3 twin declares the unit of ``x`` and the min/max of ``k`` in
declared types; for FMI 2 a rewritten model description adds them, and an alias. FMI 3 refusals
(clocks, arrays) and aliases use hand-written FMI 3 descriptions (construction only).
"""
from __future__ import annotations

import math
import re
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

import hydronet as hn
from hydronet.components import Integrator
from hydronet.errors import HydronetWarning, ParameterError
from hydronet.fmu import FMUBlock, UnsupportedFeatureError, VariableNameError

fmpy = pytest.importorskip("fmpy")
pythonfmu_builder = pytest.importorskip("pythonfmu.builder")
pythonfmu3_builder = pytest.importorskip("pythonfmu3.builder")

SCRIPT = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Integer, Boolean, Real, String


class Decay(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 1.0
        self.k = 1.0
        self.n = 0
        self.odd = False
        self.label = "decay"
        self.stop_at = 1e9
        self.register_variable(Real("x", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("stop_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Integer("n", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("odd", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(String("label", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))

    def do_step(self, t, h):
        if t + h > self.stop_at + 1e-12:
            return False
        self.x = self.x - self.k * self.x * h
        self.n += 1
        self.odd = self.n % 2 == 1
        return True
'''

ECHO = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Integer, Boolean, Real


class Echo(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.i = 0
        self.b = False
        self.y = 0.0
        self.i2 = 0
        self.nb = True
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Integer("i", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("b", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: 2.0 * self.u))
        self.register_variable(Integer("i2", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       getter=lambda: 2 * self.i))
        self.register_variable(Boolean("nb", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       getter=lambda: not self.b))

    def do_step(self, t, h):
        return True
'''

SCRIPT3 = '''
from pythonfmu3 import Fmi3Slave, Fmi3Causality, Fmi3Variability, Fmi3Initial, Int32, Float64, Boolean, String
from pythonfmu3.fmi3slave import Fmi3StepResult
from pythonfmu3.unit import Unit
from pythonfmu3.variable_types import Float64Type


class Decay3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.x = 1.0
        self.k = 1.0
        self.n = 0
        self.odd = False
        self.label = "decay"
        self.stop_at = 1e9
        self.register_units([Unit("m", m=1), Unit("1/s", s=-1)])
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Float64("x", causality=Fmi3Causality.output, initial=Fmi3Initial.exact,
                                       variability=Fmi3Variability.continuous),
                               var_type=Float64Type("Position", unit="m"))
        self.register_variable(Float64("k", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable),
                               var_type=Float64Type("Rate", unit="1/s", min=0, max=10))
        self.register_variable(Float64("stop_at", causality=Fmi3Causality.parameter,
                                       variability=Fmi3Variability.tunable))
        self.register_variable(Int32("n", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(Boolean("odd", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(String("label", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))

    def do_step(self, t, h):
        if t + h > self.stop_at + 1e-12:
            return Fmi3StepResult(terminateSimulation=True)
        self.x = self.x - self.k * self.x * h
        self.n += 1
        self.odd = self.n % 2 == 1
        return True
'''


def _rewrite(src: Path, dst: Path, edit) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return dst


@pytest.fixture(scope="module")
def decay(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("pythonfmu")
    script = out / "Decay.py"
    script.write_text(SCRIPT)
    fmu = Path(pythonfmu_builder.FmuBuilder.build_FMU(script, dest=out))
    types = ('<UnitDefinitions><Unit name="m"><BaseUnit m="1"/></Unit></UnitDefinitions>'
             '<TypeDefinitions><SimpleType name="Position"><Real quantity="Length" unit="m"/></SimpleType>'
             '<SimpleType name="Rate"><Real unit="1/s" min="0" max="10"/></SimpleType></TypeDefinitions>')

    def declared(xml: str) -> str:
        xml = xml.replace("<LogCategories>", types + "<LogCategories>", 1)
        xml = re.sub(r'(name="x".*?)<Real ', r'\1<Real declaredType="Position" ', xml, count=1, flags=re.S)
        return re.sub(r'(name="k".*?)<Real ', r'\1<Real declaredType="Rate" ', xml, count=1, flags=re.S)

    def alias(xml: str) -> str:
        extra = ('<ScalarVariable name="x_copy" valueReference="0" causality="output"><Real/></ScalarVariable>'
                 '</ModelVariables>')
        return xml.replace("</ModelVariables>", extra).replace("</Outputs>", '<Unknown index="7"/></Outputs>')

    echo = out / "Echo.py"
    echo.write_text(ECHO)
    echo_fmu = Path(pythonfmu_builder.FmuBuilder.build_FMU(echo, dest=out))
    script3 = out / "Decay3.py"
    script3.write_text(SCRIPT3)
    fmu3 = Path(pythonfmu3_builder.FmuBuilder.build_FMU(script3, dest=out))
    return {"plain": fmu, "declared": _rewrite(fmu, out / "declared.fmu", declared),
            "alias": _rewrite(fmu, out / "alias.fmu", alias), "fmi3": fmu3, "echo": echo_fmu}


BOTH = pytest.mark.parametrize("kind", ["plain", "fmi3"])        # FMI 2.0 (pythonfmu), FMI 3.0 (pythonfmu3)


def _run(block: FMUBlock, t_end: float, **kw):
    c = hn.Circuit("cosim")
    f = c.add("f", block.component())
    i = c.add("i", Integrator())
    c.connect(f.x, i.u)
    return hn.simulate(hn.compile(c), t_end, rtol=1e-10, atol=1e-12, **kw)


# -- item 1: recorded values, order ----------------------------------------------------------------

@BOTH
def test_recorded_outputs_equal_fmpy_at_every_communication_point(decay, kind):
    h, t_end = 0.1, 1.0
    res = _run(FMUBlock(decay[kind], step=h), t_end)
    ref = fmpy.simulate_fmu(str(decay[kind]), stop_time=t_end, step_size=h, output_interval=h,
                            output=["x", "n", "odd"])
    assert np.allclose(res.t, ref["time"], atol=1e-12, rtol=0)
    assert np.max(np.abs(res["f.x"] - ref["x"])) < 1e-14              # no lag, t_end included
    assert np.array_equal(res["f.n"], ref["n"]) and np.array_equal(res["f.odd"], ref["odd"].astype(float))
    assert abs(res["f.x"][-1] - 0.9 ** 10) < 1e-14                       # closed form x0 (1 - k h)^10


@BOTH
@pytest.mark.parametrize("order", ["jacobi", "gauss-seidel"])
def test_coupling_order_decides_what_the_circuit_integrates(decay, order, kind):
    """The circuit's integral of the held x: Jacobi holds x_k over [t_k, t_k+1), Gauss-Seidel x_k+1."""
    h, n = 0.1, 10
    res = _run(FMUBlock(decay[kind], step=h, order=order), n * h)
    x = 0.9 ** np.arange(n + 1)
    held = x[:-1] if order == "jacobi" else x[1:]
    assert abs(res.final("i.y") - h * held.sum()) < 1e-9
    assert np.max(np.abs(res["f.x"] - x)) < 1e-14                      # recorded: the output at t_k
    with pytest.raises(ParameterError, match="order must be one of jacobi, gauss-seidel"):
        FMUBlock(decay["plain"], step=h, order="seidel")


# -- items 2, 3: termination, last step --------------------------------------------------------

@BOTH
def test_request_to_terminate_ends_the_run_with_the_result_so_far(decay, kind):
    """doStep(0.3, 0.1) asks to terminate. pythonfmu reports the last successful time 0.3, pythonfmu3
    0.4 (the end of the step, with the values of 0.3): the run ends there, as fmpy's does."""
    block = FMUBlock(decay[kind], step=0.1, parameters={"stop_at": 0.3})
    t_stop = 0.3 if kind == "plain" else 0.4
    with pytest.warns(HydronetWarning, match=rf"block f asked to stop at t = {t_stop} s.*asked to terminate"):
        res = _run(block, 1.0)
    assert np.allclose(res.t, np.arange(0.0, t_stop + 1e-9, 0.1))
    assert np.max(np.abs(res["f.x"] - 0.9 ** np.minimum(np.arange(len(res.t)), 3))) < 1e-14
    info = res.stats["terminated_by"]
    assert info["block"] == "f" and abs(info["time"] - t_stop) < 1e-12
    assert ("fmi2Terminated" if kind == "plain" else "terminateSimulation") in info["reason"]
    assert abs(res.final("i.y") - 0.1 * sum(0.9 ** np.minimum(np.arange(len(res.t) - 1), 3))) < 1e-9
    ref = fmpy.simulate_fmu(str(decay[kind]), stop_time=1.0, step_size=0.1, output_interval=0.1,
                            start_values={"stop_at": 0.3}, output=["x"])
    assert abs(ref["time"][-1] - res.t[-1]) < 1e-12 and abs(ref["x"][-1] - res["f.x"][-1]) < 1e-14


@BOTH
def test_last_communication_step_is_shortened_to_t_end(decay, kind):
    if kind == "plain":
        res = _run(FMUBlock(decay[kind], step=0.2), 0.9)
    else:   # pythonfmu3 declares canHandleVariableCommunicationStepSize="false" (and steps anyway)
        with pytest.warns(HydronetWarning, match="shortened to 0.1 s.*canHandleVariableCommunicationStepSize"):
            res = _run(FMUBlock(decay[kind], step=0.2), 0.9)
    assert np.allclose(res.t, [0.0, 0.2, 0.4, 0.6, 0.8, 0.9])
    # the last doStep is (0.8, 0.1): x(0.9) = 0.8^4 * 0.9, not 0.8^5
    assert abs(res["f.x"][-1] - 0.8 ** 4 * 0.9) < 1e-14


# -- item 4: Integer, Boolean, String --------------------------------------------------------------

@BOTH
def test_integer_and_boolean_outputs_are_ports_strings_ignored(decay, kind):
    block = FMUBlock(decay[kind], step=0.1)
    types = ["Real", "Integer", "Boolean"] if kind == "plain" else ["Float64", "Int32", "Boolean"]
    assert [(p.port, p.type) for p in block.outputs] == list(zip(["x", "n", "odd"], types))
    assert block.ignored == ["label"]
    res = _run(block, 0.5)
    assert np.array_equal(res["f.n"], np.arange(6)) and np.array_equal(res["f.odd"], np.arange(6) % 2)


def test_integer_and_boolean_inputs_take_circuit_reals(decay):
    """Feed-through at the exchange: y = 2 u, i2 = 2 round(i), nb = not (b > 0.5), recorded at each t_k."""
    from hydronet.components import Constant
    block = FMUBlock(decay["echo"], step=0.1)
    assert [(p.port, p.type) for p in block.inputs] == [("u", "Real"), ("i", "Integer"), ("b", "Boolean")]
    c = hn.Circuit("echo")
    f = c.add("f", block.component())
    for name, value in (("u", 1.25), ("i", 3.2), ("b", 0.7)):
        src = c.add(f"src_{name}", Constant(k=value))
        c.connect(src.y, getattr(f, name))
    res = hn.simulate(hn.compile(c), 0.3)
    assert np.allclose(res["f.y"], 2.5) and np.allclose(res["f.i2"], 6.0) and np.allclose(res["f.nb"], 0.0)


# -- item 5: start values --------------------------------------------------------------------------

@BOTH
def test_start_values_and_name_errors(decay, kind):
    res = _run(FMUBlock(decay[kind], step=0.1, start={"x": 2.0}), 0.3)
    assert np.max(np.abs(res["f.x"] - 2.0 * 0.9 ** np.arange(4))) < 1e-14
    with pytest.raises(VariableNameError, match=r"no variable 'xx'.*did you mean x"):
        FMUBlock(decay["plain"], step=0.1, start={"xx": 2.0})
    with pytest.raises(VariableNameError, match=r"no parameter 'x'.*start=\{'x': \.\.\.\}"):
        FMUBlock(decay["plain"], step=0.1, parameters={"x": 2.0})
    with pytest.raises(VariableNameError, match=r"'k' .* is a parameter: pass parameters="):
        FMUBlock(decay["plain"], step=0.1, start={"k": 2.0})
    with pytest.raises(VariableNameError, match=r"'n' .*no start value that can be set"):
        FMUBlock(decay["plain"], step=0.1, start={"n": 2})


# -- items 6, 7: declared types, refusals, aliases ----------------------------------------------

@pytest.mark.parametrize("kind", ["declared", "fmi3"])
def test_units_and_bounds_from_declared_types(decay, kind):
    block = FMUBlock(decay[kind], step=0.1, parameters={"k": 2.0})
    assert [p.unit for p in block.outputs] == ["m", "", ""]
    res = _run(block, 0.2)
    assert res.units["f.x"] == "m" and abs(res["f.x"][-1] - 0.8 ** 2) < 1e-14
    with pytest.raises(ParameterError, match=r"parameter k = -1 is below its declared min = 0"):
        FMUBlock(decay[kind], step=0.1, parameters={"k": -1.0})
    with pytest.raises(ParameterError, match=r"parameter k = 11 is above its declared max = 10"):
        FMUBlock(decay[kind], step=0.1, parameters={"k": 11.0})
    with pytest.raises(ParameterError, match=r"parameter k must be finite, got nan"):
        FMUBlock(decay[kind], step=0.1, parameters={"k": math.nan})


def test_alias_is_one_port_named_after_the_first_variable(decay):
    block = FMUBlock(decay["alias"], step=0.1)
    assert [p.port for p in block.outputs] == ["x", "n", "odd"] and block.aliases == {"x_copy": "x"}
    assert FMUBlock(decay["alias"], step=0.1, outputs=["x_copy"]).outputs[0].fmu_name == "x"


def _fmi3(tmp_path: Path, body: str, interface: str = '<CoSimulation modelIdentifier="m"/>') -> Path:
    xml = (f'<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription fmiVersion="3.0" modelName="m" '
           f'instantiationToken="{{00000000-0000-0000-0000-000000000000}}">{interface}'
           f'<ModelVariables><Float64 name="time" valueReference="0" causality="independent" '
           f'variability="continuous"/>{body}</ModelVariables><ModelStructure/></fmiModelDescription>')
    path = tmp_path / "m.fmu"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
        zf.writestr(f"binaries/{fmpy.platform_tuple}/m{fmpy.sharedLibraryExtension}", b"")
    return path


def test_fmi3_refusals_and_alias(tmp_path):
    clocks = _fmi3(tmp_path, "", interface='<ScheduledExecution modelIdentifier="m"/>')
    with pytest.raises(UnsupportedFeatureError, match="Scheduled Execution"):
        FMUBlock(clocks, step=0.1)
    array = _fmi3(tmp_path, '<Float64 name="A" valueReference="1" causality="parameter" variability="tunable" '
                            'start="1 0 0 1"><Dimension start="2"/><Dimension start="2"/></Float64>')
    with pytest.raises(UnsupportedFeatureError, match="parameter 'A' is an array"):
        FMUBlock(array, step=0.1)
    alias = _fmi3(tmp_path, '<Float64 name="h" valueReference="1" causality="output" variability="continuous"/>'
                            '<Float64 name="h_ft" valueReference="1" causality="output" variability="continuous"/>'
                            '<Int32 name="count" valueReference="2" causality="output" variability="discrete"/>')
    block = FMUBlock(alias, step=0.1)
    assert [(p.port, p.type) for p in block.outputs] == [("h", "Float64"), ("count", "Int32")]
    assert block.aliases == {"h_ft": "h"}
    # a local first and its output alias second (common in tool exports): the output is kept
    local = _fmi3(tmp_path, '<Float64 name="ball.h" valueReference="1" causality="local" variability="continuous"/>'
                            '<Float64 name="h" valueReference="1" causality="output" variability="continuous"/>')
    block = FMUBlock(local, step=0.1)
    assert [p.fmu_name for p in block.outputs] == ["h"] and block.aliases == {"ball.h": "h"}


# -- the SampledBlock protocol without an FMU ----------------------------------------------------

class _Counter:
    """A Python sampled block: output c = number of steps taken; asks to stop at ``stop`` [s]."""

    @staticmethod
    def make(stop: float | None = None, order: str = "jacobi", readable: bool = True):
        from hydronet.core.sampled import SampledBlock, StopRequest, sampled_block_class

        class Base(SampledBlock):
            partial = True

            def begin(self, t0):
                self.n, self.calls = 0, []

            def exchange(self, t, inputs):
                self.calls.append(("exchange", round(t, 12)))
                return {"c": float(self.n)}

            if readable:
                def read(self, t):
                    return {"c": float(self.n)}

            def advance(self, t, h):
                self.calls.append(("advance", round(t, 12), round(h, 12)))
                if stop is not None and t + h > stop + 1e-12:
                    self.n += 0.5
                    return StopRequest(stop, "counter done")
                self.n += 1
                return None

        cls = sampled_block_class("Counter", [], [("c", "")], base=Base)
        block = cls()
        block.step, block.order = 0.1, order
        return block


def _counter_run(block, t_end, step_at=None):
    from hydronet.components import Step
    c = hn.Circuit("counter")
    b = c.add("b", block)
    i = c.add("i", Integrator())
    c.connect(b.c, i.u)
    if step_at is not None:      # a breakpoint inside a communication step
        s = c.add("s", Step(t0=step_at))
        j = c.add("j", Integrator())
        c.connect(s.y, j.u)
    return hn.simulate(hn.compile(c), t_end, rtol=1e-10, atol=1e-12)


def test_stop_request_inside_a_step_after_a_breakpoint():
    """advance(0.2, 0.1) asks to stop at 0.25; a Step breakpoint at 0.22 splits that step: the circuit
    is integrated to 0.25 (not 0.22), the block's read() value is recorded there, and the run ends."""
    block = _Counter.make(stop=0.25)
    with pytest.warns(HydronetWarning, match="counter done"):
        res = _counter_run(block, 1.0, step_at=0.22)
    assert abs(res.t[-1] - 0.25) < 1e-12 and res["b.c"][-1] == 2.5
    assert abs(res.final("i.y") - (0.1 * (0 + 1) + 0.05 * 2)) < 1e-9        # held 0, 1, then 2
    assert abs(res.final("j.y") - 0.03) < 1e-9
    assert res.stats["terminated_by"] == {"block": "b", "time": 0.25, "reason": "counter done"}
    assert [c for c in block.calls if c[0] == "advance"] == [("advance", 0.0, 0.1), ("advance", 0.1, 0.1),
                                                             ("advance", 0.2, 0.1)]


def test_gauss_seidel_needs_read_and_calls_in_order():
    with pytest.raises(NotImplementedError, match="read"):
        _counter_run(_Counter.make(order="gauss-seidel", readable=False), 0.2)
    block = _Counter.make(order="gauss-seidel")
    res = _counter_run(block, 0.25)
    assert np.allclose(res.t, [0.0, 0.1, 0.2, 0.25]) and np.array_equal(res["b.c"], [0, 1, 2, 3])
    assert abs(res.final("i.y") - (0.1 * 1 + 0.1 * 2 + 0.05 * 3)) < 1e-9      # held after each step
    assert block.calls == [("exchange", 0.0), ("advance", 0.0, 0.1), ("exchange", 0.1), ("advance", 0.1, 0.1),
                           ("exchange", 0.2), ("advance", 0.2, 0.05), ("exchange", 0.25)]
