"""Rotational mechanics: inertia-spring oscillator, damped spin-up, speed source, sensors, energy,
and the structural errors in rotational words (the counterparts of the translational ones)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet.components.rotational import (AngleSensor, ConstantSpeed, ConstantTorque, FixedRotation, Inertia,
                                            RotationalDamper, RotationalSpring, SpeedSensor, Torque, TorqueSensor)
from hydronet.errors import HighIndexError, ParameterError, StructureError

J, C = 0.02, 800.0


def oscillator(phi0: float = 0.3) -> hn.Circuit:
    c = hn.Circuit("rot_osc")
    g = c.add("g", FixedRotation())
    ts, spring = c.add("ts", TorqueSensor()), c.add("spring", RotationalSpring(c=C))
    inertia = c.add("J", Inertia(J=J, phi0=phi0))
    angle, speed = c.add("angle", AngleSensor()), c.add("speed", SpeedSensor())
    c.connect(g.flange, ts.a)
    c.connect(ts.b, spring.a)
    c.connect(spring.b, inertia.a, angle.flange, speed.flange)
    return c


def test_inertia_on_a_torsion_spring_oscillates_at_sqrt_c_over_J_and_keeps_its_energy():
    res = hn.simulate(hn.compile(oscillator()), 0.2, rtol=1e-10, atol=1e-12, n_points=2001)
    w = math.sqrt(C / J)
    assert np.allclose(res["angle.phi"], 0.3 * np.cos(w * res.t), atol=1e-7)
    assert np.allclose(res["speed.w"], -0.3 * w * np.sin(w * res.t), atol=1e-5)
    # the sensor carries the spring torque c*phi (positive when twisted), the sign of Spring
    assert np.allclose(res["ts.tau"], C * res["angle.phi"], atol=1e-6)
    energy = 0.5 * J * res["J.w"] ** 2 + 0.5 * C * res["J.a.phi"] ** 2
    assert np.allclose(energy, 0.5 * C * 0.3 ** 2, rtol=1e-6)      # BDF: numerical damping only


def spin_up(tau: float = 2.0, d: float = 0.05, preload: float = 0.0) -> hn.Circuit:
    c = hn.Circuit("spin")
    g = c.add("g", FixedRotation())
    inertia = c.add("J", Inertia(J=J))
    damper = c.add("d", RotationalDamper(d=d))
    drive = c.add("drive", ConstantTorque(tau=tau))
    c.connect(g.flange, damper.a)
    c.connect(damper.b, inertia.a, drive.flange)
    return c


def test_constant_torque_spins_an_inertia_up_against_a_damper():
    tau, d = 2.0, 0.05
    res = hn.simulate(hn.compile(spin_up(tau, d)), 1.0, rtol=1e-10, atol=1e-12, n_points=101)
    w_exact = tau / d * (1 - np.exp(-d * res.t / J))
    assert np.allclose(res["J.w"], w_exact, rtol=1e-7, atol=1e-9)
    phi_exact = tau / d * (res.t - J / d * (1 - np.exp(-d * res.t / J)))
    assert np.allclose(res["J.a.phi"], phi_exact, rtol=1e-7, atol=1e-9)
    # the damper's torque drags the inertia back: b.tau = d*w
    assert np.allclose(res["d.b.tau"], d * res["J.w"], rtol=1e-9, atol=1e-12)


def test_torque_input_drives_the_shaft_like_the_constant_torque():
    c = hn.Circuit("spin_in")
    inertia, drive = c.add("J", Inertia(J=J)), c.add("drive", Torque())
    c.connect(inertia.a, drive.flange)
    res = hn.simulate(hn.compile(c), 0.5, inputs={"drive.u": 0.4}, rtol=1e-10, atol=1e-12)
    assert res.final("J.w") == pytest.approx(0.4 / J * 0.5, rel=1e-9)


def test_speed_source_drags_an_inertia_through_a_damper_to_its_speed():
    w, d = 100.0, 0.4
    c = hn.Circuit("drag")
    src, damper = c.add("src", ConstantSpeed(w=w)), c.add("d", RotationalDamper(d=d))
    inertia = c.add("J", Inertia(J=J))
    c.connect(src.flange, damper.a)
    c.connect(damper.b, inertia.a)
    res = hn.simulate(hn.compile(c), 0.3, rtol=1e-10, atol=1e-12, n_points=31)
    assert np.allclose(res["J.w"], w * (1 - np.exp(-d * res.t / J)), rtol=1e-7, atol=1e-8)
    assert np.allclose(res["d.a.phi"], w * res.t, rtol=1e-12, atol=1e-12)


def test_structural_errors_speak_rotational():
    c = hn.Circuit("rigid")
    src, inertia = c.add("src", ConstantSpeed()), c.add("J", Inertia())
    c.connect(src.flange, inertia.a)
    with pytest.raises(HighIndexError, match=r"src prescribes the motion of J.*RotationalSpring/RotationalDamper"
                                             r".*prescribe a torque"):
        hn.compile(c)
    ring = hn.Circuit("ring")
    springs = [ring.add(f"r{i}", RotationalSpring()) for i in range(3)]
    for i in range(3):
        ring.connect(springs[i].b, springs[(i + 1) % 3].a)
    with pytest.raises(StructureError, match=r"no angle reference: r0, r1, r2.*FixedRotation"):
        hn.compile(ring)
    dead = hn.Circuit("dead")
    drive, spring = dead.add("drive", ConstantTorque(tau=1.0)), dead.add("spring", RotationalSpring())
    dead.connect(drive.flange, spring.a)
    with pytest.raises(StructureError, match=r"drive \(ConstantTorque\) sets a torque.*free: zero torque.*Inertia"):
        hn.compile(dead)


def test_bad_parameters_are_refused_naming_them():
    c = spin_up()
    c.J.set_parameter("J", 0.0)
    with pytest.raises(ParameterError, match=r"J\.J"):
        hn.compile(c)
    with pytest.raises(ParameterError, match=r"d\.d"):
        hn.compile(spin_up(d=-1.0))


def test_rotational_friction_brakes_a_spinning_inertia_at_the_coulomb_torque():
    from hydronet.components.rotational import RotationalFriction
    c = hn.Circuit("brake")
    g, fr = c.add("g", FixedRotation()), c.add("fr", RotationalFriction(tau_c=0.5, tau_s=0.8, sigma=1e-3))
    inertia = c.add("J", Inertia(J=J, w0=100.0))
    c.connect(g.flange, fr.a)
    c.connect(fr.b, inertia.a)
    res = hn.simulate(hn.compile(c), 5.0, rtol=1e-10, atol=1e-12, n_points=501)   # stops near 3.65 s
    # far above w_s: J*dw/dt = -(tau_c + sigma*w), so w = (w0 + tau_c/sigma)*exp(-sigma*t/J) - tau_c/sigma
    fast = res["J.w"] > 10.0
    w = (100.0 + 500.0) * np.exp(-1e-3 * res.t[fast] / J) - 500.0
    assert np.allclose(res["J.w"][fast], w, rtol=1e-7)
    assert abs(res.final("J.w")) < 0.05                 # then it stops (creeps within w_eps)
    with pytest.raises(ParameterError, match=r"fr\.tau_s"):
        c.fr.set_parameter("tau_s", 0.1)
        hn.compile(c)
