"""The pieces of an exact state: linear fields, moving nodes, the static pile.

Inside a rolling region Eq. (e1) is linear with constant coefficients, so a field that
is linear in x at one time stays linear in (x, t): h with h_t = v_u (theta_f - h_x)
and q = r + k h with q_t = v q_x - a v (k = v_u/(v+v_u), a = k theta_f). A state is
a static pile on the left, a rolling region [x_e, 0] cut into segments, each with its
own linear h and q, and the nodes between them:

- an h node (a break of h) moves uphill at v_u, Eq. (e2), w(x - v_u t);
- a q node (a break of q, hence of r only) moves downhill at v, Eq. (e2), u(x + v t);
- the edge x_e, where rolling meets static, moves as the front conditions say.

Core module: NumPy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Lin:
    """A field linear in x and t: c + sx (x - x0) + st (t - t0) [L]."""

    c: float
    sx: float
    st: float
    x0: float
    t0: float

    def __call__(self, x, t):
        return (
            self.c
            + self.sx * (np.asarray(x) - self.x0)
            + self.st * (np.asarray(t) - self.t0)
        )

    def at(self, x: float, t: float) -> float:
        return self.c + self.sx * (x - self.x0) + self.st * (t - self.t0)

    def same_as(self, other: Lin, x: float, t: float, tol: float) -> bool:
        """Equal as functions (value at one point and both slopes), to ``tol``."""
        if self is other:
            return True
        scale = 1.0 + abs(self.sx) + abs(other.sx)
        return (
            abs(self.at(x, t) - other.at(x, t)) <= tol
            and abs(self.sx - other.sx) <= 1e-11 * scale
            and abs(self.st - other.st) <= 1e-11 * (1.0 + abs(self.st) + abs(other.st))
        )


def rolling_h(
    value: float, slope: float, x: float, t: float, v_u: float, theta_f: float
):
    """h through (x, t) with slope h_x where grains roll: h_t = -v_u (h_x - theta_f).

    Eq. (e1), second line.
    """
    return Lin(value, slope, v_u * (theta_f - slope), x, t)


def rolling_q(value: float, slope: float, x: float, t: float, v: float, a: float):
    """q through (x, t) with slope q_x in a rolling region: q_t = v q_x - a v."""
    return Lin(value, slope, v * slope - a * v, x, t)


@dataclass(frozen=True, slots=True)
class Node:
    """A break between two rolling segments, at x0 + speed (t - t0) [L]."""

    x0: float
    t0: float
    speed: float
    kind: str  # "h" (moves at +v_u) or "q" (moves at -v)

    def x(self, t: float) -> float:
        return self.x0 + self.speed * (t - self.t0)


@dataclass(frozen=True, slots=True)
class Segment:
    """A stretch of the rolling region with linear h and q."""

    h: Lin
    q: Lin


@dataclass(frozen=True, slots=True)
class Edge:
    """Where the rolling region meets the static pile on its left.

    mode: "jump" (r jumps from 0; moves at -v), "advancing" (r = 0, moves downhill),
    "receding" (r = 0, moves uphill, freezing grains behind it) or "still".
    """

    x0: float
    t0: float
    speed: float
    mode: str

    def x(self, t: float) -> float:
        return self.x0 + self.speed * (t - self.t0)


@dataclass(frozen=True, slots=True)
class Static:
    """The static pile, h(x) piecewise linear on nodes, then a straight tail.

    The tail starts at the last node with slope ``tail``: it is the stretch that a
    receding edge freezes while it climbs (0 when nothing is being frozen).
    """

    x: tuple[float, ...]
    h: tuple[float, ...]
    tail: float = 0.0

    def value(self, xq: float) -> float:
        xs, hs = self.x, self.h
        if xq >= xs[-1]:
            return hs[-1] + self.tail * (xq - xs[-1])
        if xq <= xs[0]:
            return hs[0]
        return float(np.interp(xq, xs, hs))

    def slope_left_of(self, xq: float) -> float:
        """Slope of the static piece just downhill of ``xq`` [-]."""
        xs, hs = self.x, self.h
        if xq > xs[-1]:
            return self.tail
        i = int(np.searchsorted(xs, xq, side="left"))  # xs[i-1] < xq <= xs[i]
        if i == 0:
            return 0.0
        return (hs[i] - hs[i - 1]) / (xs[i] - xs[i - 1])

    def truncated(self, xq: float, tail: float = 0.0) -> Static:
        """Nodes downhill of ``xq``, then a node at ``xq``, then the given tail."""
        hq = self.value(xq)
        keep = [(x, h) for x, h in zip(self.x, self.h, strict=True) if x < xq]
        xs = (*tuple(p[0] for p in keep), xq)
        hs = (*tuple(p[1] for p in keep), hq)
        return Static(xs, hs, tail)

    def foot(self, tol: float) -> float | None:
        """Leftmost x where h > 0 starts, or None if the static pile is empty."""
        for i, h in enumerate(self.h):
            if h > tol:
                return self.x[i - 1] if i > 0 else self.x[0]
        if self.tail > 0:
            return self.x[-1]
        return None
