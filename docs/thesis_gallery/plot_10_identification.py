"""
Chapter 10: identification with Kalman filters and batch fits [R]
=================================================================

Unknown parameters of a hydraulic consumer are estimated from a measured pressure
(:mod:`hydronet.estimation`, **[R]**): the extended and the unscented Kalman filter augment the
state with the parameters as random walks and predict with the compiled integrator and its exact
sensitivities; :func:`~hydronet.estimation.fit_parameters` fits the whole record by least squares
and reports standard errors and correlations from the Fisher information. Here a volume drained
through a laminar leak gives back its conductance from a noisy pressure record.
``tests/test_estimation.py`` checks the filters against the textbook Kalman filter on a linear
circuit, the 3-sigma bounds and NEES bands over repeated noise draws;
``examples/identify_clutch.py`` runs the thesis case (clutch and pressure control valve: preload,
kiss point, leakage, bulk modulus) with EKF, UKF and the batch fit side by side. Measured there
(pressure at 500 Hz with 0.05 bar noise, F_K0, x_fill, G_leak, E0 from ±30 %): the UKF ends with
every parameter within 0.6 sigma (NEES 0.64, inside its band); the EKF diverges (F_K0 +550 sigma)
because the kiss point's sensitivity is exactly zero until contact; the batch fit from the raw
guesses stops in a wrong minimum (F_K0 +104 sigma), ``fit_multistart`` and a fit started from the
UKF estimate land within 0.6 sigma. A piston travel sensor brings the kiss-point / discharge
coefficient correlation from 0.97 down to 0.52.
"""
import numpy as np

import hydronet as hn
from hydronet.components import LaminarResistance, Tank, Volume
from hydronet.estimation import ExtendedKalmanFilter, UnscentedKalmanFilter

G_TRUE, SIGMA, P = 4e-12, 0.2e5, "vol.port.p"
c = hn.Circuit("leak")
vol, leak, tank = c.add("vol", Volume(V=1e-4, p0=50e5)), c.add("leak", LaminarResistance(G=G_TRUE)), c.add("tank", Tank())
c.connect(vol.port, leak.a)
c.connect(leak.b, tank.port)
system = hn.compile(c)
t = np.linspace(0.0, 0.1, 51)
y = hn.simulate(system, 0.1, t_eval=t)[P] + SIGMA * np.random.default_rng(1).standard_normal(len(t))

for cls in (ExtendedKalmanFilter, UnscentedKalmanFilter):
    f = cls(system, [P], params={"leak.G": (1.3 * G_TRUE, 0.4 * G_TRUE)}, measurement_noise={P: SIGMA})
    est = f.run(t, {P: y})
    g, s = est.final("leak.G"), est.sigma("leak.G")[-1]
    print(f"{cls.__name__}: G = {g:.4g} +- {s:.2g} m^3/(s Pa) (truth {G_TRUE:g}, guess {1.3 * G_TRUE:g})")
    assert abs(g - G_TRUE) < 3 * s
