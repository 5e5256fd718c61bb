"""Plain multipliers from datasheet units to SI, and back for reading results.

Parameters and results in hydronet are SI (Pa, m^3/s, m, m^3, N, s). Write datasheet values as
products and read results as quotients::

    from hydronet.units import bar, lpm, mm, cm3
    Orifice(A=3 * mm**2)               # 3 mm^2
    PressureSource(p=210 * bar)        # absolute pressure, 210 bar
    FlowSource(q=40 * lpm)             # 40 l/min
    res["pump.outlet.q"] / lpm         # the flow in l/min

Pressures in hydronet are absolute: 0 bar gauge is ``atm`` (101325 Pa); ``bar`` is a pressure
difference or an absolute value, as the parameter says.
"""
from __future__ import annotations

__all__ = ["bar", "mbar", "MPa", "kPa", "psi", "atm", "lpm", "lps", "gpm", "cm3", "liter", "mm", "cm", "um",
           "mm2", "kN", "rpm", "rad_per_s_per_rpm", "ms", "cSt", "deg", "DISPLAY", "display"]

import math

# pressure [Pa]
bar = 1e5
mbar = 1e2
kPa = 1e3
MPa = 1e6
psi = 6894.757293168361          # lbf/in^2
atm = 101325.0                   # standard atmosphere (absolute pressure of "0 bar gauge")

# volume flow [m^3/s]
lpm = 1e-3 / 60.0                # litre per minute
lps = 1e-3                       # litre per second
gpm = 3.785411784e-3 / 60.0      # US gallon per minute

# volume [m^3] and length [m]
liter = 1e-3
cm3 = 1e-6                       # also the usual unit of a displacement per revolution
mm = 1e-3
cm = 1e-2
um = 1e-6
mm2 = 1e-6                       # area [m^2]

# force [N], speed, time, viscosity, angle
kN = 1e3
rpm = 1.0 / 60.0                 # rev/s per rev/min: pump speeds `n` are in rev/s (FixedDisplacementPump)
rad_per_s_per_rpm = 2.0 * math.pi / 60.0   # for angular velocities in rad/s
ms = 1e-3                        # millisecond
cSt = 1e-6                       # kinematic viscosity [m^2/s]
deg = math.pi / 180.0            # rad


#: how a user reads an SI unit: unit -> (shown unit, factor from SI to it). Pressures in bar
#: (absolute, as computed), flows in l/min, strokes in mm, small volumes in cm^3, speeds in mm/s.
DISPLAY: dict[str, tuple[str, float]] = {
    "Pa": ("bar", 1.0 / bar),
    "m^3/s": ("l/min", 1.0 / lpm),
    "m": ("mm", 1.0 / mm),
    "m/s": ("mm/s", 1.0 / mm),
    "m^3": ("cm^3", 1.0 / cm3),
    "rad/s": ("rpm", 1.0 / rad_per_s_per_rpm),
}


def display(unit: str) -> tuple[str, float]:
    """The unit a hydraulics engineer reads a quantity in SI ``unit`` in, and the factor to it.

    >>> display("Pa")
    ('bar', 1e-05)
    >>> display("N")
    ('N', 1.0)
    """
    return DISPLAY.get(unit, (unit, 1.0))
