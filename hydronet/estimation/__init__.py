"""Parameter and state estimation on compiled systems (thesis chapter 10, reconstructed [R]).

* :class:`ExtendedKalmanFilter`, :class:`UnscentedKalmanFilter`: recursive estimation of the
  states and of unknown parameters (augmented as random walks) from sampled noisy outputs;
  prediction by the compiled CVODES integrator, the EKF with its exact forward sensitivities.
* :func:`fit_parameters`: batch least squares over a whole record, exact Jacobian from the
  same sensitivities; standard errors from the Fisher information and the correlation matrix
  that shows which parameters the measurements identify.
"""
from .batch import FitResult, fit_parameters
from .estimate import Estimate
from .kalman import ExtendedKalmanFilter, UnscentedKalmanFilter
from .stats import chi2_band

__all__ = ["ExtendedKalmanFilter", "UnscentedKalmanFilter", "Estimate", "fit_parameters", "FitResult", "chi2_band"]
