"""Parameter and state estimation on compiled systems (thesis chapter 10, reconstructed [R]).

* :class:`ExtendedKalmanFilter`, :class:`UnscentedKalmanFilter`: recursive estimation of the
  states and of unknown parameters (augmented as random walks) from sampled noisy outputs;
  prediction by the compiled CVODES integrator, the EKF with its exact forward sensitivities.
* :class:`IteratedExtendedKalmanFilter`: the EKF with Gauss-Newton iterations over each sample
  interval (re-integrating from the previous sample), same signature.
* :func:`fit_parameters`: batch least squares over a whole record, exact Jacobian from the
  same sensitivities; standard errors from the Fisher information and the correlation matrix
  that shows which parameters the measurements identify; :func:`fit_multistart` runs it from the
  best of a small design of starts (records whose cost has local minima).
* :mod:`~hydronet.estimation.thesis_case`: the clutch identification case of the thesis.
"""
from .batch import FitResult, fit_parameters
from .estimate import Estimate
from .iterated import IteratedExtendedKalmanFilter
from .kalman import ExtendedKalmanFilter, UnscentedKalmanFilter
from .multistart import fit_multistart
from .stats import chi2_band

__all__ = ["ExtendedKalmanFilter", "IteratedExtendedKalmanFilter", "UnscentedKalmanFilter", "Estimate",
           "fit_parameters", "fit_multistart", "FitResult", "chi2_band"]
