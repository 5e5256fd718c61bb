"""
Chapter 9: MIMO control of the transmission [R]
===============================================

The transmission joins the earlier chapters (circuit ``transmission``, **[R]**): the servo-valve
vane pump of chapter 8 supplies the line, the pressure control valve of chapter 3 feeds the
clutch of chapter 4, and a secondary consumer (lubrication and cooling) draws from the line
through an orifice. Two inputs (the servo spool ``servo.x`` and the valve's solenoid force
``valve.F_M``) act on two outputs (clutch pressure ``clutch.p_K`` and secondary flow
``secondary.a.q``). hydronet derives the vector relative degree and the decoupling matrix from the
compiled equations; with it invertible, input-output linearization decouples the two channels,
and a disturbance observer or a PI observer (``hydronet.control.disturbance``) estimates the
unknown loads for offset-free tracking. ``tests/test_circuits_transmission.py`` checks the
operating points against the orifice and leakage laws, the ``valve.F_M`` entry of the decoupling
matrix against its closed form, decoupled step responses and the steady error after a demand step;
``examples/transmission_control.py`` makes the figures.

Measured there (steady errors at 0.3 s as (p_K, q_sec)): after a step in secondary demand -33.2 % /
-2.0 % without an observer, -0.002 % / -0.003 % with the disturbance observer. A consumer orifice
20 % larger or smaller than the law's model leaves the secondary flow off by 20 % as long as the law
infers it from the nominal orifice law; with the secondary flow measured and the orifice area
estimated as a slowly varying state, the error is below 0.02 % (q_sec) and 0.08 % (p_K) with either
observer. With the chapter-8 servo overlap of 50 um the plain valve hunts in its dead band (96 % /
111 % of the steps reached, 0.1 % hunting); ``servo="compensated"`` inverts the real edge laws
(the overlap as an offset) and reaches 100.0 % with 6.3 % / 8.9 % cross-coupling. The decoupling
matrix is singular wherever the servo valve draws nothing from the line: inside its overlap and on
the whole vent side (``hydronet.circuits.transmission_deadband.check_decoupling`` refuses such a
point and says which).
"""
import numpy as np

import hydronet as hn
from hydronet import control as ctl
from hydronet.circuits import transmission as T

plant = hn.compile(T.transmission())
op = T.operating_point(plant, 11e5, 3.5e-4)
print(f"operating point: line {float(op[T.LINE_PRESSURE]) / 1e5:.2f} bar abs, clutch "
      f"{float(op[T.CLUTCH_PRESSURE]) / 1e5:.2f} bar abs, secondary flow {float(op[T.SECONDARY_FLOW]) * 6e4:.1f} l/min")

# %%
# The law's model: the servo's active edge as an affine design model, the servo input extended by
# one integrator (it enters through the edge law), both outputs.
design = hn.compile(T.with_start(T.transmission(servo="ideal", tau_w=1e6), dict(zip(plant.states, op.x))))
model = ctl.affine(design, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                   extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: T.TRANSMISSION_DEFAULTS["u_V"][0]})
A = np.asarray(model.decoupling_matrix(model.x0))
print(f"{len(model.states)} states, vector relative degree {model.relative_degree()}")
print("decoupling matrix (rows: p_K, q_sec; columns: servo rate, F_M):")
print(np.array2string(A, precision=4))
assert abs(np.linalg.det(A)) > 0
