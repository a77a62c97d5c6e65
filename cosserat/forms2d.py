"""Pieces of the 2D weak forms that the isotropic (:mod:`cosserat.fem2d`) and the anisotropic
field (:mod:`cosserat.field`) media share, written once. ``u``, ``v`` are scikit-fem vector
basis values; ``w`` carries the coefficients at the quadrature points (α, β in units of K_N)."""

from __future__ import annotations


def curl(u):
    """∂x u_y − ∂y u_x (dimensionless: displacement over length)."""
    return u.grad[1][0] - u.grad[0][1]


def div(u):
    """∂x u_x + ∂y u_y (dimensionless)."""
    return u.grad[0][0] + u.grad[1][1]


def couple_uu(u, v, w):
    """The displacement-block terms of the couple modulus α and of β:
    α curl u curl v − β/2 (div u curl v + div v curl u)."""
    return w.alpha * curl(u) * curl(v) - 0.5 * w.beta * (div(u) * curl(v) + div(v) * curl(u))
