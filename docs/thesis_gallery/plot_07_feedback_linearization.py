"""
Chapters 7 and 8: feedback linearization and pump flow control [F fragments, R design]
======================================================================================

The control chapters work on the input-affine form ``x' = f(x) + g(x) u, y = h(x)`` of the plant
**[F]**. hydronet derives it from the compiled equations (:func:`hydronet.control.affine`): exact
Lie derivatives by CasADi, the vector relative degree, the decoupling matrix, the normal form and
the zero dynamics.

The plant of chapter 8 is the vane pump with a servo valve on its actuator chamber (circuit
``vane_pump_servo``, **[R]**, consistent with the fragments): output the cam ring position
(the delivered flow is ``n V_g(x_S)``), input the valve spool position. A drop in flow pressurizes
the chamber from the line, a rise vents it to tank: two edges, two design models. With the spool
as input the relative degree is 3 with 4 states, so one internal state remains, the line pressure,
whose zero dynamics are stable (minimum phase); with the valve dynamics (solenoid force as input)
it is 5 with 6 states. ``tests/test_circuits_vane_pump_servo.py`` checks these against closed forms
(the edge gain of ``L_g L_f^2 h``, the zero-dynamics eigenvalue ``-G/C``).

The closed loops (``hydronet.circuits.vane_pump_servo_loop``, ``..._valve``; measured in
``examples/flow_control.py`` and the tests named there): the choice of the placed poles decides
everything. Three poles at -300 1/s make the law cancel the plant's 2.2 kHz oil column; it then
tracks on ideal measurements but fails under 1 kPa of pressure noise and on the plant with valve
dynamics. ``column_poles()`` leaves the column where the plant has it and moves only the free
integrator to -300 1/s: steps and ramps in both directions with 13.7 ms rise (the reference
filter's closed form), no overshoot, steady error below 1e-4 l/min, with 10 kPa of pressure noise
0.05 l/min RMS (0.006 l/min on the two-output observer's estimate), and the same law runs the plant
with valve dynamics, also on the estimate started 20 % off. The relative-degree-5 law with the
solenoid force as input does the same with ``valve_column_poles()`` (the spool pair kept too):
steps end within 0.05 %. The single-output high-gain and tracking observers from the ring
position converge from 20 % off at a hold (their gains are solved in scaled coordinates: the
observability map spans 18 decades in SI units); in a fast flow step the ring position alone
stops observing the state, and the two-output observer (line pressure too) is the one to use.
"""
import numpy as np

import hydronet as hn
from hydronet import control as ctl
from hydronet.circuits.vane_pump_servo import (RING_POSITION, SOLENOID_INPUT, SPOOL_INPUT, design_equilibrium,
                                               hold_point, ring_position_for_flow, vane_pump_servo)

for edge in ("drop", "rise"):
    model = ctl.affine(hn.compile(vane_pump_servo(edge=edge)), [SPOOL_INPUT], [RING_POSITION])
    for q in (2e-4, 4e-4, 6e-4):
        eq = design_equilibrium(ring_position_for_flow(q))
        x = np.array([eq[s] for s in model.states])
        zd = model.zero_dynamics(x)
        print(f"{edge}: {q * 6e4:4.0f} l/min, relative degree {model.relative_degree()}, zero dynamics "
              f"{zd.states} at {zd.eigenvalues[0].real:.4g} 1/s, minimum phase {zd.minimum_phase}")

# %%
# With the servo valve's own spool dynamics, the solenoid force is the input: relative degree 5.
with_valve = hn.compile(vane_pump_servo(valve_dynamics=True))
model = ctl.affine(with_valve, [SOLENOID_INPUT], [RING_POSITION])
op = hold_point(with_valve, 4e-4)
print(f"{model.nx} states, relative degree {model.relative_degree(op)}")
