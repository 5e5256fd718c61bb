"""Pressure and flow sensors: they read the circuit without disturbing it."""
from __future__ import annotations

import numpy as np

import hydronet as hn
from hydronet.components import (ControlledPressureSource, FlowSensor, Gain, Orifice, PressureSensor,
                                  PressureSource, Tank, Volume)


def drain(with_sensors: bool) -> hn.Circuit:
    c = hn.Circuit("drain")
    vol = c.add("vol", Volume(V=1e-3, p0=80e5))
    ori = c.add("ori", Orifice(A=2e-6))
    tank = c.add("tank", Tank())
    c.connect(vol.port, ori.a)
    if with_sensors:
        ps, fs = c.add("ps", PressureSensor()), c.add("fs", FlowSensor())
        c.connect(vol.port, ps.port)
        c.connect(ori.b, fs.a)
        c.connect(fs.b, tank.port)
    else:
        c.connect(ori.b, tank.port)
    return c


def test_sensors_read_pressure_and_flow_without_disturbing_the_circuit():
    plain = hn.simulate(hn.compile(drain(False)), 0.01, rtol=1e-10, atol=1e-12)
    sensed = hn.simulate(hn.compile(drain(True)), 0.01, rtol=1e-10, atol=1e-12)
    assert np.allclose(sensed["vol.port.p"], plain["vol.port.p"], rtol=1e-10)
    assert np.allclose(sensed["ps.p"], sensed["vol.port.p"], rtol=1e-14)
    assert np.allclose(sensed["fs.q"], sensed["ori.a.q"], rtol=1e-14)
    assert np.all(sensed["ps.port.q"] == 0.0)
    # the flow sensor has no pressure drop: it sees the tank pressure on both sides
    assert np.allclose(sensed["fs.a.p"], 1e5) and np.all(sensed["fs.q"] > 0)


def test_sensor_signal_drives_another_component():
    # a pressure source that copies half the measured pressure: signals close the loop
    c = drain(True)
    gain, copy = c.add("gain", Gain(k=0.5)), c.add("copy", ControlledPressureSource())
    ref = c.add("ref", PressureSource(p=3e5))
    ori2 = c.add("ori2", Orifice(A=1e-6))
    c.connect(c.ps.p, gain.u)
    c.connect(gain.y, copy.u)
    c.connect(copy.port, ori2.a)
    c.connect(ori2.b, ref.port)
    res = hn.simulate(hn.compile(c), 0.02, rtol=1e-10, atol=1e-12)
    assert np.allclose(res["copy.port.p"], 0.5 * res["vol.port.p"], rtol=1e-14)
