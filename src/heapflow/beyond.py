"""Closed forms of the model options beyond the paper (derived in ``docs/beyond.md``).

The paper's own closed forms live in :mod:`heapflow.exact` and are not touched;
these are the exact solutions the grid solver's model options are tested against:

- :class:`UniformDeposit`: a jump front running over a static pile shaped so that,
  behind it, r is steady and h rises at a uniform rate c0. One family covers thick
  and thin exchange, constant and linear v(r) = g r / 2 (planar).
- :class:`ConeFirstStage`: the first stage of a conical pile poured at the edge of a
  disk of radius a, from an empty plane (jump front at v).
- :class:`Silo`: case (i) in a silo closed at x = -L, for all times (thick flow):
  the uphill step that leaves the far wall, and the periodic wall height.
- :func:`silo_rising_state`: the rising state of a silo (thick or thin).
- :func:`cone_radius`: the foot of a cone of critical slope holding what was poured,
  the long-time law R ~ (6 a v r0 t / theta_f)^(1/3).

Core module: NumPy and SciPy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .exact import empty_constant
from .params import Material
from .physics import deposit_slope, riemann_weight

__all__ = [
    "ConeFirstStage",
    "Silo",
    "UniformDeposit",
    "cone_radius",
    "silo_rising_state",
]


# ------------------------------------------------------------- uniform deposition
@dataclass(frozen=True, slots=True, kw_only=True)
class UniformDeposit:
    """Jump front over a pile shaped for uniform deposition behind it (planar).

    Behind the front, r = r_s(x) is steady and h = H(x) + c0 t; ahead, the static pile
    h_init(x) = H(x) + c0 t_a(x), t_a the time the front passes x. With the exchange
    rate c_u(x) (h_x - theta_f), c_u = v_u (thick) or gamma r_s (thin):

    - h equation: c0 = -c_u (H' - theta_f), so H' = theta_f - c0 / c_u;
    - r equation: (flux)' = c0, flux = v r (constant v) or g r^2 / 2 (linear v);
    - front: speed v (constant v) or g r_f / 2 (the shock speed for v = g r / 2).

    Parameters
    ----------
    material : Material
        v [L/T] (constant v), v_u [L/T] (thick), theta_f [-].
    r0 : float
        Inflow thickness [L].
    c0 : float
        Deposition rate behind the front [L/T], > 0.
    gamma : float or None
        Thin-flow rate [1/T]; None for thick flow.
    g : float or None
        v(r) = g r / 2 [1/T]; None for constant v.
    base : float
        Height added to h_init so that the pile is >= 0 [L].
    """

    material: Material
    r0: float
    c0: float
    gamma: float | None = None
    g: float | None = None
    base: float = 0.0

    @property
    def x_min(self) -> float:
        """Where r_s reaches zero [L]: the solution holds while the front is right
        of it."""
        if self.g is None:
            return -self.material.v * self.r0 / self.c0
        return -self.g * self.r0**2 / (2.0 * self.c0)

    def r_steady(self, x):
        """r_s(x) [L] behind the front."""
        x = np.asarray(x, dtype=float)
        if self.g is None:
            return np.maximum(self.r0 + self.c0 * x / self.material.v, 0.0)
        return np.sqrt(np.maximum(self.r0**2 + 2.0 * self.c0 * x / self.g, 0.0))

    def arrival(self, x):
        """Time t_a(x) the front passes x [T]."""
        x = np.asarray(x, dtype=float)
        if self.g is None:
            return -x / self.material.v
        return 2.0 * (self.r0 - self.r_steady(x)) / self.c0

    def front(self, t):
        """Front position x_f(t) [L]."""
        t = np.asarray(t, dtype=float)
        if self.g is None:
            return -self.material.v * t
        rf = self.r0 - 0.5 * self.c0 * t
        return self.g * (rf * rf - self.r0**2) / (2.0 * self.c0)

    def big_h(self, x):
        """H(x) [L], with H(0) = base (h = H + c0 t behind the front)."""
        x = np.asarray(x, dtype=float)
        th, c0 = self.material.theta_f, self.c0
        if self.gamma is None:
            return self.base + (th - c0 / self.material.v_u) * x
        rs = self.r_steady(x)
        if self.g is None:  # int c0 / (gamma (r0 + c0 x / v)) dx
            return (
                self.base + th * x - self.material.v / self.gamma * np.log(rs / self.r0)
            )
        return self.base + th * x - self.g / self.gamma * (rs - self.r0)

    def h_init(self, x):
        """The initial static pile h(x, 0) [L]."""
        return self.big_h(x) + self.c0 * self.arrival(x)

    def r(self, x, t):
        """r(x, t) [L]."""
        x = np.asarray(x, dtype=float)
        return np.where(x > self.front(t), self.r_steady(x), 0.0)

    def h(self, x, t):
        """h(x, t) [L]."""
        x = np.asarray(x, dtype=float)
        return np.where(
            x > self.front(t),
            self.big_h(x) + self.c0 * t,
            self.h_init(np.minimum(x, 0)),
        )


# --------------------------------------------------------------------------- cone
@dataclass(frozen=True, slots=True, kw_only=True)
class ConeFirstStage:
    """First stage of the cone from an empty plane (thick flow, constant v).

    With rho = a - x, behind the jump front rho_f = a + v t (``docs/beyond.md``)::

        h = A (v t - (rho - a)),  A = v_u theta_f / (v + v_u)  (as in Eq. e3)
        r = [a r0 - A (rho^2 - a^2) / 2] / rho

    valid until the jump vanishes at t1 = (sqrt(a^2 + 2 a r0 / A) - a) / v.

    Parameters
    ----------
    material : Material
    r0 : float
        Rolling thickness at the disk edge [L].
    feed_radius : float
        Disk radius a [L].
    """

    material: Material
    r0: float
    feed_radius: float

    @property
    def t1(self) -> float:
        """Time the jump at the front vanishes [T]."""
        a, big_a = self.feed_radius, deposit_slope(self.material)
        return (math.sqrt(a * a + 2.0 * a * self.r0 / big_a) - a) / self.material.v

    def front(self, t):
        """Radius of the foot, a + v t [L] (t <= t1)."""
        return self.feed_radius + self.material.v * np.asarray(t, dtype=float)

    def r(self, x, t):
        """r at x = a - rho [L]."""
        a, big_a = self.feed_radius, deposit_slope(self.material)
        rho = a - np.asarray(x, dtype=float)
        rs = (a * self.r0 - 0.5 * big_a * (rho * rho - a * a)) / rho
        return np.where(rho < self.front(t), rs, 0.0)

    def h(self, x, t):
        """h at x = a - rho [L]."""
        big_a = deposit_slope(self.material)
        x = np.asarray(x, dtype=float)
        return np.maximum(big_a * (x + self.material.v * np.asarray(t)), 0.0)


def cone_radius(material: Material, r0: float, feed_radius: float, t):
    """Foot radius R(t) of a cone at slope theta_f holding all that was poured [L].

    2 pi theta_f [R^3/6 - a^2 R/2 + a^3/3] = 2 pi a v r0 t, so R ~ (6 a v r0 t /
    theta_f)^(1/3) once R >> a: the long-time law of the conical pile.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    a, th = feed_radius, material.theta_f
    rhs = a * material.v * r0 * t / th
    out = np.empty_like(t)
    for i, c in enumerate(rhs):
        roots = np.roots([1.0 / 6.0, 0.0, -0.5 * a * a, a**3 / 3.0 - c])
        real = roots[np.abs(roots.imag) < 1e-9].real
        out[i] = real[real >= a].min() if np.any(real >= a) else a
    return out


# --------------------------------------------------------------------------- silo
@dataclass(frozen=True, slots=True, kw_only=True)
class Silo:
    """Case (i) in a silo closed at x = -L (thick flow, constant v), for all times.

    Write k = v_u / (v + v_u), a = k theta_f and q = r + k h (``docs/method.md``):
    q is carried downhill, q(x, t) = q(0, t + x/v) + a x, and h uphill,
    h(x, t) = h(-L, t - (x + L)/v_u) + theta_f (x + L). The pouring wall gives
    q(0, t) = r0 + k H0(t) (H0 = h(0, t)); the far wall, where no grains pass,
    r(-L, t) = 0, i.e. h(-L, t) = q(-L, t) / k, once the front has reached it at
    t_L. Hence, with P = L / v + L / v_u,

        H0(t) = H0(t - P) + r0 / k     for t > t_F = t_L + L / v_u:

    the open pile's wall height on [t_F - P, t_F) repeats for ever, raised by r0 / k
    per period (mean rise v r0 / L). The h-discontinuity that leaves the far wall at
    t_L (height J / k, J the jump of r at the front on arrival) climbs at v_u,
    raises h(0) at t_F + n P, comes back down as a jump of r at v, and is reflected
    again: the reflections have gain 1, so nothing damps it.

    Parameters
    ----------
    material : Material
    r0 : float
        Inflow thickness [L].
    far_wall : float
        L [L].
    """

    material: Material
    r0: float
    far_wall: float

    @property
    def _open(self):
        return empty_constant(self.material, self.r0)

    @property
    def t_wall(self) -> float:
        """t_L: the open front reaches x = -L [T]."""
        from scipy.optimize import brentq

        ex = self._open
        hi = 1.0
        while float(ex.front(hi)) > -self.far_wall:
            hi *= 2.0
        return float(
            brentq(lambda t: float(ex.front(t)) + self.far_wall, 0.0, hi, xtol=1e-14)
        )

    @property
    def period(self) -> float:
        """P = L / v + L / v_u [T]."""
        m = self.material
        return self.far_wall / m.v + self.far_wall / m.v_u

    @property
    def t_fill(self) -> float:
        """t_F = t_L + L / v_u: the first step reaches the pouring wall [T]."""
        return self.t_wall + self.far_wall / self.material.v_u

    @property
    def jump(self) -> float:
        """Height J / k of the step that bounces between the walls [L]."""
        ex, t = self._open, self.t_wall
        x = -self.far_wall * (1.0 - 1e-12)
        return float(ex.r(x, t)) / riemann_weight(self.material)

    def wall_times(self, n: int) -> np.ndarray:
        """t_F + j P, j = 0..n-1: the step raises h(0, t) [T]."""
        return self.t_fill + self.period * np.arange(n)

    def wall_height(self, t):
        """H0(t) = h(0, t) [L]."""
        t = np.asarray(t, dtype=float)
        k = riemann_weight(self.material)
        n = np.maximum(np.floor((t - self.t_fill) / self.period) + 1.0, 0.0)
        s = t - n * self.period
        return self._open.wall_height(np.maximum(s, 0.0)) + n * self.r0 / k

    def _h_far(self, s):
        m = self.material
        k, a = riemann_weight(m), deposit_slope(m)
        big_l = self.far_wall
        return (self.r0 + k * self.wall_height(s - big_l / m.v) - a * big_l) / k

    def h(self, x, t):
        """h(x, t) [L]."""
        x, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(t, float))
        big_l, m = self.far_wall, self.material
        tau = t - (x + big_l) / m.v_u
        behind = tau > self.t_wall
        hb = self._h_far(np.where(behind, tau, self.t_wall)) + m.theta_f * (x + big_l)
        return np.where(behind, hb, self._open.h(x, np.minimum(t, self.t_fill)))

    def r(self, x, t):
        """r(x, t) [L]."""
        x, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(t, float))
        m = self.material
        k, a = riemann_weight(m), deposit_slope(m)
        tau = t - (x + self.far_wall) / m.v_u
        behind = tau > self.t_wall
        q = self.r0 + k * self.wall_height(np.maximum(t + x / m.v, 0.0)) + a * x
        rb = q - k * self.h(x, t)
        return np.where(behind, rb, self._open.r(x, np.minimum(t, self.t_fill)))


def silo_rising_state(
    material: Material,
    r0: float,
    far_wall: float,
    x,
    *,
    gamma: float | None = None,
):
    """Long-time state of a silo: r(x) and h(x) - H(t), with H' = v r0 / L.

    Thick: r = r0 (1 + x/L), h = H(t) + (theta_f - v r0 / (v_u L)) (x + L): a
    uniform slope below critical. Thin: same r, h = H(t) + theta_f (x + L) -
    (v / gamma) ln((x + L) / L), steepening logarithmically at the far wall where
    r -> 0. Returned with the additive constant set so that h(0) - H = 0.

    Returns
    -------
    r, h_rel : ndarray
        [L], [L].
    """
    x = np.asarray(x, dtype=float)
    v, vu, th = material.v, material.v_u, material.theta_f
    big_l = far_wall
    r = r0 * (1.0 + x / big_l)
    if gamma is None:
        h = (th - v * r0 / (vu * big_l)) * x
    else:
        with np.errstate(divide="ignore"):
            h = th * x - v / gamma * np.log((x + big_l) / big_l)
    return r, h
