"""
FMU export and co-simulation
============================

:func:`hydronet.fmu.export` writes a standalone C FMU (FMI 2.0 or 3.0, Model Exchange and
Co-Simulation; it needs a C compiler) from a compiled system or a circuit, and
:func:`hydronet.fmu.compare` runs it against the native simulation. A Co-Simulation FMU also joins
a hydronet circuit as a block, :class:`hydronet.fmu.FMUBlock`, sampled and held at its
communication step (:doc:`/cosimulation`).

Here a proportional pressure controller is built as a signal-only circuit, exported, and closes the
loop around a pump, a volume and an orifice.
"""
import tempfile
from pathlib import Path

import numpy as np

import hydronet as hn
import hydronet.fmu
from hydronet.components import (ControlledFlowSource, Feedback, Gain, Constant, Orifice, PressureSensor,
                                 Tank, Volume)

SETPOINT, K = 20e5, 4e-11            # Pa; m^3/s per Pa of pressure error


def add_controller(c):
    """setpoint - measured pressure -> gain -> flow demand; returns (input, output) ports."""
    ref = c.add("setpoint", Constant(k=SETPOINT))
    err = c.add("error", Feedback())
    gain = c.add("gain", Gain(k=K))
    c.connect(ref.y, err.u1)
    c.connect(err.y, gain.u)
    return err.u2, gain.y


def plant():
    c = hn.Circuit("plant")
    pump = c.add("pump", ControlledFlowSource())
    vol = c.add("vol", Volume(V=1e-4))
    ori = c.add("orifice", Orifice(A=2e-6))
    tank = c.add("tank", Tank(p=1e5))
    sensor = c.add("sensor", PressureSensor())
    c.connect(pump.port, vol.port, ori.a, sensor.port)
    c.connect(ori.b, tank.port)
    return c


controller = hn.Circuit("p_controller")
add_controller(controller)                      # error.u2 is unconnected: the FMU's input
print(hn.compile(controller).inputs)

folder = Path(tempfile.mkdtemp())
fmu_path = hydronet.fmu.export(controller, folder / "p_controller.fmu", fmi_version="2.0",
                               kinds=["CoSimulation"], outputs=["gain.y"])
print(fmu_path.name, fmu_path.stat().st_size, "bytes")

# %%
# The exported FMU against the native simulation (here a pure feed-through: zero states):
print(hydronet.fmu.compare(controller, fmu_path, t_end=0.01, inputs={"error.u2": 5e5}))

# %%
# The loop, once with the FMU as a sampled block (step 0.2 ms) and once with the same controller
# as native components. They agree to first order in the communication step.
step = 2e-4
cosim = plant()
block = hydronet.fmu.FMUBlock(fmu_path, step=step, ports={"error.u2": "p", "gain.y": "q"})
ctrl = cosim.add("ctrl", block.component())
cosim.connect(cosim.sensor.p, ctrl.p)
cosim.connect(ctrl.q, cosim.pump.u)
res_cosim = hn.simulate(hn.compile(cosim), t_end=0.03)

native = plant()
p_in, q_out = add_controller(native)
native.connect(native.sensor.p, p_in)
native.connect(q_out, native.pump.u)
res_native = hn.simulate(hn.compile(native), t_end=0.03, t_eval=res_cosim.t)

diff = np.max(np.abs(res_cosim["vol.port.p"] - res_native["vol.port.p"]))
print(f"largest difference {diff / 1e5:.4f} bar over {np.ptp(res_native['vol.port.p']) / 1e5:.2f} bar of rise")
assert diff < 0.05 * np.ptp(res_native["vol.port.p"])

import matplotlib.pyplot as plt
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(res_native.t * 1e3, res_native["vol.port.p"] / 1e5, label="native controller")
ax.step(res_cosim.t * 1e3, res_cosim["vol.port.p"] / 1e5, where="post", label=f"FMU block, step {step * 1e3:g} ms")
ax.set_xlabel("t [ms]"); ax.set_ylabel("p [bar]"); ax.legend(); ax.grid(True, alpha=0.3)
