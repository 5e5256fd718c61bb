"""Nonlinear control from the model (thesis chapters 7-8): the input-affine form
``x' = f(x) + g(x) u, y = h(x)`` of a compiled system, Lie derivatives, vector relative degree,
decoupling matrix, normal form and zero dynamics; exact (feedback) linearization, feedforward
linearization and an adaptive law as blocks; observers; ``closed_loop`` wiring.

>>> from hydronet import control as ctl
>>> m = ctl.affine(hn.compile(circuit), inputs=["src.u"], outputs=["m.a.s"])   # doctest: +SKIP
>>> m.relative_degree(), m.zero_dynamics().eigenvalues                         # doctest: +SKIP
>>> law = ctl.FeedbackLinearization(m, poles=[-50, -60, -70])                  # doctest: +SKIP
>>> loop = ctl.closed_loop(circuit, law, reference=Step(height=1e-3))          # doctest: +SKIP
"""
from .affine import AffineModel, affine, extension_input, extension_state
from .adaptive import AdaptiveFeedbackLinearization
from .disturbance import DisturbanceObserver, NominalDisturbance, PIObserver
from .feedback import FeedbackLinearization
from .feedforward import FeedforwardLinearization
from .loop import closed_loop
from .observers import ExtendedLuenberger, HighGainObserver, TrackingObserver
from .observers_multi import PlacedGainObserver, placed_observer_gain
from .trajectories import SmoothStep
from .relative_degree import RelativeDegree
from .zero_dynamics import NormalForm, ZeroDynamics

__all__ = ["affine", "AffineModel", "NormalForm", "ZeroDynamics", "RelativeDegree", "extension_state",
           "extension_input", "FeedbackLinearization", "closed_loop", "SmoothStep",
           "HighGainObserver", "TrackingObserver", "ExtendedLuenberger",
           "FeedforwardLinearization", "AdaptiveFeedbackLinearization",
           "DisturbanceObserver", "NominalDisturbance", "PIObserver", "PlacedGainObserver", "placed_observer_gain"]
