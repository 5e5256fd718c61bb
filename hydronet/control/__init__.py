"""Nonlinear control from the model (thesis chapters 7-8): the input-affine form
``x' = f(x) + g(x) u, y = h(x)`` of a compiled system, Lie derivatives, vector relative degree,
decoupling matrix, normal form and zero dynamics.

>>> from hydronet import control as ctl
>>> m = ctl.affine(hn.compile(circuit), inputs=["src.u"], outputs=["m.a.s"])   # doctest: +SKIP
>>> m.relative_degree(), m.zero_dynamics().eigenvalues                         # doctest: +SKIP
"""
from .affine import AffineModel, affine, extension_input, extension_state
from .relative_degree import RelativeDegree
from .zero_dynamics import NormalForm, ZeroDynamics

__all__ = ["affine", "AffineModel", "NormalForm", "ZeroDynamics", "RelativeDegree", "extension_state",
           "extension_input"]
