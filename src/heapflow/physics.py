"""The BRdG thick-flow model as pure functions: exchange law, speeds, scales, mass.

Eq. (e1) of Dorogovtsev & Mendes::

    r_t - v r_x = v_u (h_x - theta_f)     where r > 0,
    h_t         = -v_u (h_x - theta_f)    where r > 0,

and both right-hand sides vanish where r = 0. The sum is the continuity equation
(h + r)_t - (v r)_x = 0, so grains are conserved (Eq. e2001). Core module.
"""

from __future__ import annotations

import numpy as np

from .params import Material

__all__ = [
    "deposit_slope",
    "exchange_rate",
    "front_slope",
    "layer_thickness",
    "layer_width",
    "riemann_weight",
    "time_scale",
]


def exchange_rate(h_x, material: Material):
    """Rate at which static grains become rolling, v_u (h_x - theta_f) [L/T], Eq. (e1).

    Positive where the slope exceeds the angle of repose (erosion), negative where it
    is gentler (deposition). It applies only where grains roll (r > 0).
    """
    return material.v_u * (np.asarray(h_x, dtype=float) - material.theta_f)


def riemann_weight(material: Material) -> float:
    """The weight k = v_u / (v + v_u) of the invariant q = r + k h [-].

    Inside a rolling region q_t - v q_x = -v v_u theta_f / (v + v_u): q is carried
    downhill at speed v with a constant sink. It follows from Eq. (e1) by adding k
    times the h equation to the r equation; the general solution Eq. (e2) says the same.
    """
    return material.v_u / (material.v + material.v_u)


def deposit_slope(material: Material) -> float:
    """Slope a = v_u theta_f / (v + v_u) laid behind a jump front [-], Eq. (e3)."""
    return material.v_u * material.theta_f / (material.v + material.v_u)


def front_slope(c, material: Material, bed_slope=0.0):
    """Static slope behind a jumpless front moving downhill at speed ``c`` [-].

    Continuity of h at the front and h_t = -v_u (h_x - theta_f) behind it give
    h_x = (v_u theta_f + c h_bed') / (c + v_u); for an empty bed this is the slope of
    Eqs. (e3), (e10) and (i1).
    """
    c = np.asarray(c, dtype=float)
    return (material.v_u * material.theta_f + c * bed_slope) / (c + material.v_u)


def layer_width(material: Material, r0: float) -> float:
    """Horizontal period of the layers, (v + v_u) r0 / (v_u theta_f) [L], Eq. (e8)."""
    return (material.v + material.v_u) * r0 / (material.v_u * material.theta_f)


def layer_thickness(material: Material, r0: float) -> float:
    """Vertical thickness of a layer at the wall, (v + v_u) r0 / v_u [L], Eq. (e11)."""
    return (material.v + material.v_u) * r0 / material.v_u


def time_scale(material: Material, r0: float) -> float:
    """t2 = (v + v_u)^2 r0 / (v v_u^2 theta_f) [T], the time unit of Eq. (e7)."""
    v, vu = material.v, material.v_u
    return (v + vu) ** 2 * r0 / (v * vu**2 * material.theta_f)
