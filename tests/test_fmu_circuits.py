"""Every registered circuit as an FMU: FMI 2.0 and 3.0, Model Exchange and Co-Simulation.

For each name in ``hydronet.circuits.names()`` (new circuits are covered automatically) and each FMI
version the circuit is exported once (module-scoped, with a session build cache) and

* ``fmpy.validate_fmu`` and ``hydronet.fmu.check_model_description`` report nothing;
* the FMU announces its time events at the model's breakpoints (input steps, ramps, tables) and
  fmpy's Model Exchange loop stops at each of them;
* fmpy simulates it as Model Exchange (CVode, rtol 1e-8) and it agrees with the native
  ``hydronet.simulate`` (cvodes, rtol 1e-8) within 1e-4 on every state -- except vane_pump, compared
  at rtol 1e-10 on both sides (see ME_RTOL for why, with the numbers at 1e-8);
* fmpy and ecospy simulate it as Co-Simulation (the FMU's own Rodas3 integrator at rtol 1e-8) at a
  1e-3 s communication step and it agrees with the native simulation within 1e-3 on every state,
  compared at the communication points.

Errors are ``max_t |fmu(t) - native(t)| / max_t |native(t)|`` per state, i.e. relative to the state's
largest magnitude over the run, not pointwise: a pointwise relative error is meaningless for states
that cross zero (velocities of the hunting vane pump ring) or decay to ~1e-16 (switched_system).

Each circuit runs its default scenario (``circuit.metadata["t_end"]``); every one is short enough
(the slowest, clutch_actuation over 0.6 s, takes well under a second in fmpy ME), so no ``t_end`` is
shortened: the clutch fill and kiss point (0.02-0.06 s), the PCV solenoid step (0.02 s) and the
vane pump load steps (0.05 s) are all inside the runs.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass, field

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

import hydronet  # noqa: E402
import hydronet.circuits  # noqa: E402
from hydronet.fmu import check_model_description, export, last_export_info  # noqa: E402

CIRCUITS = hydronet.circuits.names()
VERSIONS = ["2.0", "3.0"]

RTOL = 1e-8            # native cvodes, fmpy's CVode (ME) and the FMU's CS integrator
ME_TOL = 1e-4          # Model Exchange vs native, relative to max |state|
CS_TOL = 1e-3          # Co-Simulation vs native, relative to max |state|
CS_STEP = 1e-3         # communication step [s]
# ME output grid [s]. Not a free choice: fmpy's CVode wrapper hard-codes maxNumSteps = 500 per output
# interval, and the clutch's first milliseconds need ~1300 steps per 2 ms at rtol 1e-8 (the native
# cvodes run takes as many), so a coarser grid ends in "mxstep steps taken before reaching tout".
ME_GRID = 1e-4

# Shortened default scenarios, name -> (t_end, reason). None needed today (see the module docstring).
T_END: dict[str, tuple[float, str]] = {}

# Model Exchange comparisons run at a tighter tolerance on BOTH sides (native cvodes and fmpy's CVode)
# where rtol 1e-8 cannot resolve the trajectory to 1e-4; the acceptance tolerance ME_TOL is unchanged.
ME_RTOL: dict[str, float] = {
    # vane_pump's default scenario is a sustained hunting oscillation of the cam ring: ring.v jumps by
    # its whole range (0.8 m/s) within 1e-4 s, so a timing shift of ~1e-8 s is a 1e-4 velocity error.
    # At rtol 1e-8 the native solvers disagree among themselves by that much on ring.v (cvodes vs
    # radau 1.0e-4, vs bdf 1.1e-4, vs idas 1.3e-4; cvodes 1e-8 vs cvodes 1e-12: 1.0e-4) and fmpy's
    # CVode is 4.2e-4 off (7e-6 on line.port.p and ring.a.s). The difference is integration error, not
    # the FMU: its derivatives equal f_ode bit for bit along the run, and fmpy's error falls with the
    # tolerance (1e-9: 1.4e-5, 1e-10: 5.5e-6 on ring.v).
    "vane_pump": 1e-10,
}

# The native reference's absolute tolerance is rtol times each state's nominal value, as fmpy's CVode
# (abstol = rtol * getNominalsOfContinuousStates) and the FMU's CS error norm use it.
ATOL = RTOL


@dataclass
class Case:
    name: str
    system: object
    t_end: float
    times: np.ndarray                   # the ME grid (multiples of ME_GRID), native output grid
    native: dict[str, np.ndarray]       # at RTOL
    breakpoints: list[float]            # inside (0, t_end)
    fmus: dict[str, object] = field(default_factory=dict)
    export_seconds: dict[str, float] = field(default_factory=dict)
    runs: dict[tuple[str, str], dict[str, np.ndarray]] = field(default_factory=dict)
    native_at: dict[float, dict[str, np.ndarray]] = field(default_factory=dict)

    def native_for(self, rtol: float) -> dict[str, np.ndarray]:
        """The native solution on ``times`` at another tolerance (atol = rtol, nominal-scaled)."""
        if rtol == RTOL:
            return self.native
        if rtol not in self.native_at:
            res = hydronet.simulate(self.system, self.t_end, rtol=rtol, atol=rtol, t_eval=self.times)
            self.native_at[rtol] = {s: np.asarray(res[s], dtype=float) for s in self.system.states}
        return self.native_at[rtol]



class Cases:
    """Per circuit, built on first use and kept for the module: system, native run, FMUs, fmpy ME runs."""

    def __init__(self, out):
        self.out = out
        self.built: dict[str, Case] = {}

    def __call__(self, name: str) -> Case:
        if name not in self.built:
            circuit = hydronet.circuits.get(name)
            system = hydronet.compile(circuit)
            t_end = float(T_END[name][0] if name in T_END else circuit.metadata["t_end"])
            n = int(round(t_end / ME_GRID))
            assert abs(n * ME_GRID - t_end) < 1e-12, f"{name}: t_end {t_end} is not a multiple of {ME_GRID}"
            times = np.linspace(0.0, t_end, n + 1)
            res = hydronet.simulate(system, t_end, rtol=RTOL, atol=ATOL, t_eval=times)
            native = {s: np.asarray(res[s], dtype=float) for s in system.states}
            bps = sorted(b for b in system.breakpoints(system.p_default) if 0.0 < b < t_end)
            self.built[name] = Case(name, system, t_end, times, native, bps)
        return self.built[name]

    def fmu(self, name: str, version: str):
        case = self(name)
        if version not in case.fmus:
            t0 = time.perf_counter()
            # rtol=1e-8: the DefaultExperiment tolerance, i.e. the CS integrator's tolerance for
            # importers that do not pass one (ecospy)
            case.fmus[version] = export(case.system, self.out / f"{name}_{version[0]}.fmu", fmi_version=version,
                                        rtol=RTOL, stop_time=case.t_end)
            case.export_seconds[version] = time.perf_counter() - t0
            assert last_export_info().path == case.fmus[version]
        return case.fmus[version]


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    return Cases(tmp_path_factory.mktemp("circuit_fmus"))


def _errors(case: Case, t: np.ndarray, values: dict[str, np.ndarray], every: int,
            native: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """Per state: max |fmu - native| / max |native| on the native grid points ``times[::every]``."""
    t = np.asarray(t, dtype=float)
    k = np.rint(t / ME_GRID).astype(int)
    # rows at state events (zero crossings of the event indicators) lie between grid points
    on_grid = np.abs(t - k * ME_GRID) <= 1e-9
    t, k = t[on_grid], k[on_grid]
    values = {name: np.asarray(v)[on_grid] for name, v in values.items()}
    assert t.size and np.allclose(t, k * ME_GRID, rtol=0, atol=1e-9), "results off the expected grid"
    assert k[0] == 0 and k[-1] == len(case.times) - 1, (t[0], t[-1])
    expected = np.arange(0, len(case.times), every)
    assert np.array_equal(np.unique(k), expected), "missing communication/output points"
    errors = {}
    for s in case.system.states:
        ref = (native or case.native)[s]
        diff = np.abs(np.asarray(values[s], dtype=float) - ref[k])
        assert np.all(np.isfinite(diff)), s
        errors[s] = float(diff.max() / np.abs(ref).max())
    return errors


def _model_exchange(cases, name: str, version: str) -> dict[str, np.ndarray]:
    case = cases(name)
    if (version, "ME") not in case.runs:
        path = cases.fmu(name, version)
        res = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=case.t_end,
                                relative_tolerance=ME_RTOL.get(name, RTOL),
                                output_interval=ME_GRID, output=list(case.system.states))
        case.runs[(version, "ME")] = {n: np.asarray(res[n]) for n in res.dtype.names}
    return case.runs[(version, "ME")]


CASES = [(n, v) for n in CIRCUITS for v in VERSIONS]


@pytest.mark.parametrize("name,version", CASES)
def test_export_validates(cases, name, version, record_property):
    path = cases.fmu(name, version)
    case = cases(name)
    record_property("export_seconds", round(case.export_seconds[version], 3))
    assert validate_fmu(str(path)) == []
    assert check_model_description(path) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == version
    assert md.modelExchange is not None and md.coSimulation is not None
    by_name = {v.name: v for v in md.modelVariables}
    for s in case.system.states:
        assert by_name[f"der({s})"].derivative is by_name[s]
    assert float(md.defaultExperiment.tolerance) == pytest.approx(RTOL)        # fmpy keeps the XML text
    assert float(md.defaultExperiment.stopTime) == pytest.approx(case.t_end)


@pytest.mark.parametrize("name,version", CASES)
def test_time_events_at_breakpoints(cases, name, version):
    """fmpy records a row before and after every event: every breakpoint is among the duplicated times.

    The other events are state events: zero crossings of the FMU's event indicators (the switching
    functions of the model, hydronet.fmu.events), located by fmpy's CVode.
    """
    case = cases(name)
    t = _model_exchange(cases, name, version)["time"]
    events = np.array(sorted(set(t[1:][np.diff(t) == 0.0])))
    for b in case.breakpoints:
        assert events.size and np.min(np.abs(events - b)) <= 1e-12 * max(1.0, abs(b)), (b, events)


@pytest.mark.parametrize("name,version", CASES)
def test_model_exchange_matches_native(cases, name, version, record_property):
    case = cases(name)
    res = _model_exchange(cases, name, version)
    keep = np.concatenate([np.diff(res["time"]) > 0, [True]])      # the post-event row of each event
    errors = _errors(case, res["time"][keep], {s: res[s][keep] for s in case.system.states}, 1,
                     case.native_for(ME_RTOL.get(name, RTOL)))
    record_property("errors", json.dumps(errors))
    assert max(errors.values()) < ME_TOL, errors


@pytest.mark.parametrize("name,version", CASES)
def test_co_simulation_fmpy_matches_native(cases, name, version, record_property):
    case = cases(name)
    path = cases.fmu(name, version)
    res = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=case.t_end, relative_tolerance=RTOL,
                            output_interval=CS_STEP, output=list(case.system.states))
    errors = _errors(case, res["time"], {s: res[s] for s in case.system.states}, int(round(CS_STEP / ME_GRID)))
    record_property("errors", json.dumps(errors))
    assert max(errors.values()) < CS_TOL, errors


def _step_missing_breakpoints(case: Case) -> int:
    """A communication step (in ME_GRID units, 1e-3..1e-2 s) dividing t_end and hitting no breakpoint."""
    n = len(case.times) - 1
    bps = [int(round(b / ME_GRID)) for b in case.breakpoints]
    for m in range(100, 9, -1):
        if n % m == 0 and all(k % m for k in bps):
            return m
    raise AssertionError(f"{case.name}: no step of 1e-3..1e-2 s divides t_end and misses {case.breakpoints}")


@pytest.mark.parametrize("name,version", CASES)
def test_co_simulation_events_inside_steps(cases, name, version, record_property):
    """Breakpoints inside a communication step (a 1e-3..1e-2 s step that hits none of them).

    The FMU's Rodas3 integrator clips its substeps at the breakpoints; at rtol 1e-8 its error control
    alone would also cope with these input steps (an FMU exported without breakpoints passes this test
    too), so this checks results with events inside steps, while test_time_events_at_breakpoints is the
    check that the events are announced.
    """
    case = cases(name)
    path = cases.fmu(name, version)
    m = _step_missing_breakpoints(case)
    res = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=case.t_end, relative_tolerance=RTOL,
                            output_interval=m * ME_GRID, output=list(case.system.states))
    errors = _errors(case, res["time"], {s: res[s] for s in case.system.states}, m)
    record_property("step", m * ME_GRID)
    record_property("errors", json.dumps(errors))
    assert max(errors.values()) < CS_TOL, errors


_ECOSPY_SCRIPT = textwrap.dedent("""
    import json, sys
    from ecospy import EcosSimulation, EcosSimulationStructure
    path, names, step, n = json.loads(sys.argv[1])
    ss = EcosSimulationStructure()
    ss.add_model("m", path)
    sim = EcosSimulation(structure=ss, step_size=step)
    sim.init()
    rows = [[sim.get_time()] + [sim.get_real("m::" + v) for v in names]]
    for _ in range(n):
        sim.step()
        rows.append([sim.get_time()] + [sim.get_real("m::" + v) for v in names])
    sim.terminate()
    print("RESULT " + json.dumps(rows))
""")


@pytest.mark.parametrize("name,version", CASES)
def test_co_simulation_ecospy_matches_native(cases, name, version, record_property):
    """ecospy (Vico) runs the CS FMU at its DefaultExperiment tolerance (1e-8, see the export)."""
    case = cases(name)
    path = cases.fmu(name, version)
    states = list(case.system.states)
    n = int(round(case.t_end / CS_STEP))
    # a separate process, as in test_fmu_simulate: ecospy's native library may fail to load (libtbb)
    proc = subprocess.run([sys.executable, "-c", _ECOSPY_SCRIPT, json.dumps([str(path), states, CS_STEP, n])],
                          capture_output=True, text=True, timeout=300)
    if "libtbb" in proc.stderr or "No module named 'ecospy'" in proc.stderr:
        pytest.skip(f"ecospy cannot run here: {proc.stderr.strip().splitlines()[-1]}")
    line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")), None)
    assert line is not None, proc.stdout[-2000:] + proc.stderr[-2000:]
    rows = np.array(json.loads(line[len("RESULT "):]), dtype=float)
    assert rows.shape == (n + 1, len(states) + 1)
    # ecospy's clock sums the steps: snap to the grid (_errors checks it is within 1e-9 s)
    errors = _errors(case, rows[:, 0], {s: rows[:, i + 1] for i, s in enumerate(states)},
                     int(round(CS_STEP / ME_GRID)))
    record_property("errors", json.dumps(errors))
    assert max(errors.values()) < CS_TOL, errors
