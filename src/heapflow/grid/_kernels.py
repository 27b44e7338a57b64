"""Numba kernels of the finite-volume solver: explicit loops into preallocated arrays.

Grid layout (x increases to the right; the wall is the right edge)::

      outflow (domain is sized so nothing leaves)               wall, x = 0
      <--- | cell 0 | cell 1 |  ...  | cell N-2 | cell N-1 || ghost N |
           x_{-1/2}                                   x_{N-1/2} = 0
    centre of cell i:  x_i = -(N - i - 1/2) dx

    r (rolling, Eq. e1) is carried DOWNHILL, to -x, at speed v: the face i-1/2
      takes its value from cell i (upwind = the cell on the right). The ghost cell
      N holds the inflow r0(t); the wall face flux is v * r0 (the grains poured).
    h (static) has no flux; its exchange front climbs UPHILL, to +x, at speed v_u:
      the slope h_x in cell i is taken from cells i-1 and i (upwind = the left).

Each stage is forward Euler on Eq. (e1) in conservation form:
``r* = r + nu (r_{i+1/2} - r_{i-1/2})`` (the face values are r at the faces,
nu = v dt / dx), then the exchange ``v_u (h_x - theta_f) dt`` moves grains between
r* and h through :func:`settle`, only where grains roll.

Nothing here knows about dataclasses: floats and float64 arrays only. Every kernel
has a NumPy twin with the same signature in :mod:`heapflow.grid._reference`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "advance",
    "char_advance",
    "char_step",
    "muscl_stage",
    "settle",
    "upwind_stage",
]


@njit(cache=True)
def settle(r_star, h, ex):
    """Apply the exchange ``ex`` (static -> rolling, [L]) only where grains roll.

    Eq. (e1): the right-hand sides act only where r > 0, so h is frozen where no
    grains roll (ahead of the front and inside the pile alike). Where they roll,
    the deposit (ex < 0) is limited to the rolling grains present, r*, because a
    cell cannot lay down grains that are not there: without the limit r would go
    negative whenever the slope deficit times dt exceeds r* (at the front, where r is
    small). The erosion (ex > 0) is limited to the static grains present, so the
    floor h >= 0 holds. Both limits move grains from one field to the other, so
    h + r is untouched and grains are conserved.

    Written with ``np.minimum``/``np.maximum`` and arithmetic only, so the same
    function serves the numba kernels (scalars) and the NumPy twins (arrays).

    Parameters
    ----------
    r_star : float or ndarray
        Rolling thickness after transport [L], >= 0.
    h : float or ndarray
        Static height [L], >= 0.
    ex : float or ndarray
        Unlimited exchange over the step, v_u (h_x - theta_f) dt [L].

    Returns
    -------
    r_new, h_new : float or ndarray
        r_new >= 0 and h_new >= 0 exactly; r_new + h_new = r_star + h.
    """
    rolling = r_star > 0.0
    ex = np.minimum(np.maximum(ex, -r_star), h) * rolling
    return r_star + ex, h - ex


@njit(cache=True)
def _mc(a, b):
    # Monotonised-central limiter on the two one-sided differences (cell units).
    if a * b <= 0.0:
        return 0.0
    s = min(2.0 * abs(a), 2.0 * abs(b), 0.5 * abs(a + b))
    return s if a > 0.0 else -s


@njit(cache=True)
def upwind_stage(r, h, r_in, nu, nu_u, theta_dx, r_out, h_out):
    """One first-order upwind stage of Eq. (e1), written into ``r_out``, ``h_out``.

    ::

        r:   face i-1/2 <- r[i]   (downhill, v)      wall face <- ghost r_in
        h:   slope_i = h[i] - h[i-1]  (uphill, v_u)  h[-1] := h[0] (flat, empty)

    Parameters
    ----------
    r, h : ndarray, shape (N,)
        Cell averages at the start of the stage [L].
    r_in : float
        Inflow thickness in the ghost cell, mean of r0 over the step [L].
    nu : float
        v dt / dx [-], <= 1.
    nu_u : float
        v_u dt / dx [-], <= 1.
    theta_dx : float
        theta_f dx [L], the rise of a critical slope across one cell.
    r_out, h_out : ndarray, shape (N,)
        Outputs (may not alias the inputs).
    """
    n = r.shape[0]
    for i in range(n):
        r_right = r[i + 1] if i + 1 < n else r_in
        r_star = r[i] + nu * (r_right - r[i])
        h_left = h[i - 1] if i > 0 else h[i]
        ex = nu_u * ((h[i] - h_left) - theta_dx)
        r_out[i], h_out[i] = settle(r_star, h[i], ex)


@njit(cache=True)
def muscl_stage(r, h, r_in, nu, nu_u, theta_dx, r_out, h_out):
    """One limited second-order stage of Eq. (e1), written into ``r_out``, ``h_out``.

    ::

        r: face value at i-1/2 = r[i] - s_i / 2, s_i = MC(r[i]-r[i-1], r[i+1]-r[i])
           (reconstructed in the upwind cell i; the wall face takes the ghost r_in)
        h: slope_i = h_L(i+1/2) - h_L(i-1/2), h_L(i+1/2) = h[i] + t_i / 2 (upwind
           = left), then clipped into [min, max] of (h[i]-h[i-1], h[i+1]-h[i]).

    The clip is what keeps a limited reconstruction of h from overshooting the slope
    at a convex corner (the foot of a critical pile): the cell-mean slope can never
    leave the range of its two one-sided differences, so a critical pile stays at
    exactly theta_f and no spurious erosion starts. MC face values of r lie between
    neighbouring averages, so with nu <= 1/2 r* >= 0 (positivity).

    Parameters are those of :func:`upwind_stage` (here nu <= 1/2).
    """
    n = r.shape[0]
    for i in range(n):
        # --- r: face values at the right face (from cell i+1) and left face (cell i)
        r_m = r[i - 1] if i > 0 else r[i]
        r_p = r[i + 1] if i + 1 < n else r_in
        f_left = r[i] - 0.5 * _mc(r[i] - r_m, r_p - r[i])
        if i + 1 < n:
            r_pp = r[i + 2] if i + 2 < n else r_in
            f_right = r_p - 0.5 * _mc(r_p - r[i], r_pp - r_p)
        else:
            f_right = r_in
        r_star = r[i] + nu * (f_right - f_left)
        # --- h: limited slope on the left-biased faces, clipped (see docstring)
        h_m = h[i - 1] if i > 0 else h[i]
        h_mm = h[i - 2] if i > 1 else h_m
        d_minus = h[i] - h_m
        d_plus = h[i + 1] - h[i] if i + 1 < n else d_minus
        t_i = _mc(d_minus, d_plus)
        t_m = _mc(h_m - h_mm, d_minus)
        slope = d_minus + 0.5 * (t_i - t_m)
        lo = min(d_minus, d_plus)
        hi = max(d_minus, d_plus)
        slope = min(max(slope, lo), hi)
        ex = nu_u * (slope - theta_dx)
        r_out[i], h_out[i] = settle(r_star, h[i], ex)


@njit(cache=True)
def advance(r, h, r_in, nu, nu_u, theta_dx, order, r1, h1, r2, h2):
    """Advance ``r``, ``h`` in place by ``len(r_in)`` steps.

    ``order == 1``: forward Euler with :func:`upwind_stage`. ``order == 2``: the
    SSP Runge-Kutta 2 (Heun) average of two :func:`muscl_stage` s; the average of
    two states with r, h >= 0 keeps r, h >= 0, and h stays frozen where r = 0 in
    both stages.

    Parameters
    ----------
    r, h : ndarray, shape (N,)
        State [L], updated in place.
    r_in : ndarray, shape (n_steps,)
        Mean inflow thickness r0 over each step [L]; the grains poured in step n are
        v dt r_in[n] exactly (both RK stages use the same value).
    nu, nu_u, theta_dx : float
        As in :func:`upwind_stage`.
    order : int
        1 or 2.
    r1, h1, r2, h2 : ndarray, shape (N,)
        Work arrays.
    """
    n = r.shape[0]
    if order == 1:
        # Ping-pong between (r, h) and (r1, h1) instead of copying back after every
        # step: half the memory traffic on grids that do not fit in cache.
        odd = False
        for s in range(r_in.shape[0]):
            if odd:
                upwind_stage(r1, h1, r_in[s], nu, nu_u, theta_dx, r, h)
            else:
                upwind_stage(r, h, r_in[s], nu, nu_u, theta_dx, r1, h1)
            odd = not odd
        if odd:
            for i in range(n):
                r[i] = r1[i]
                h[i] = h1[i]
        return
    for s in range(r_in.shape[0]):
        muscl_stage(r, h, r_in[s], nu, nu_u, theta_dx, r1, h1)
        muscl_stage(r1, h1, r_in[s], nu, nu_u, theta_dx, r2, h2)
        for i in range(n):
            r[i] = 0.5 * (r[i] + r2[i])
            h[i] = 0.5 * (h[i] + h2[i])


@njit(cache=True)
def char_step(r, h, r_in, frac, nu_u, theta_dx, k, r_out, h_out, tmp):
    """One step of the characteristic scheme, of length ``frac`` dx / v.

    ::

        r:  cell i takes (1 - frac) r[i] + frac r[i+1]   (downhill, v; the ghost N
            holds r_in). With frac = 1 this is the exact shift along the r
            characteristics: a jump front stays one face wide for ever.
        h:  in k sub-steps of s = nu_u frac / k cells, h at the foot of its uphill
            characteristic, x_i - s dx (linear interpolation between the two cells
            around it; cells left of the grid hold h[0]), plus the source
            v_u theta_f dt / k, Eq. (e1):  h_t + v_u h_x = v_u theta_f.

    The change of h is the exchange; :func:`settle` applies it only where grains
    roll and limits it to the grains present, one sub-step at a time against what is
    left of r. The driver picks k so that s is never a whole number of cells: two
    exact shifts would split the grid into two interleaved sublattices that never
    exchange information (an odd-even staircase in h and a noisy r).

    Parameters
    ----------
    r, h : ndarray, shape (N,)
        Cell averages at the start of the step [L].
    r_in : float
        Mean inflow thickness r0 over the step [L].
    frac : float
        v dt / dx, in (0, 1]; 1 except for the last, partial step before an output.
    nu_u : float
        v_u dx / (v dx) = v_u / v: cells climbed by h per full step.
    theta_dx : float
        theta_f dx [L].
    k : int
        Number of h sub-steps (>= 1).
    r_out, h_out, tmp : ndarray, shape (N,)
        Outputs and a work array (may not alias the inputs).
    """
    n = r.shape[0]
    for i in range(n):
        r_right = r[i + 1] if i + 1 < n else r_in
        r_out[i] = r[i] + frac * (r_right - r[i])
        h_out[i] = h[i]
    s = nu_u * frac / k
    m = int(np.floor(s))
    w = s - m  # the foot lies between cells i - m - 1 (weight w) and i - m
    src = s * theta_dx
    # Ping-pong between h_out and tmp: each sub-step reads one and writes the other,
    # so no copy pass is needed (one at the end if the result lands in tmp).
    for sub in range(k):
        hs = h_out if sub % 2 == 0 else tmp
        hd = tmp if sub % 2 == 0 else h_out
        # Near the left end the foot may fall off the grid: cells there hold h[0]
        # (bare bed). Further right the stencil is always inside, without branches.
        lead = min(m + 1, n)
        for i in range(lead):
            j = i - m
            a = hs[j] if j >= 0 else hs[0]
            b = hs[j - 1] if j - 1 >= 0 else hs[0]
            ex = hs[i] - ((1.0 - w) * a + w * b + src)
            r_out[i], hd[i] = settle(r_out[i], hs[i], ex)
        for i in range(lead, n):
            ex = hs[i] - ((1.0 - w) * hs[i - m] + w * hs[i - m - 1] + src)
            r_out[i], hd[i] = settle(r_out[i], hs[i], ex)
    if k % 2 == 1:
        for i in range(n):
            h_out[i] = tmp[i]


@njit(cache=True)
def char_advance(r, h, r_in, nu_u, theta_dx, k, r1, h1, tmp):
    """Advance ``r``, ``h`` in place by ``len(r_in)`` full characteristic steps.

    Each step has frac = 1 (dt = dx / v); ``r_in[n]`` is the mean of r0 over step
    n [L]. See :func:`char_step` for the stencil.
    """
    n = r.shape[0]
    odd = False
    for st in range(r_in.shape[0]):
        if odd:
            char_step(r1, h1, r_in[st], 1.0, nu_u, theta_dx, k, r, h, tmp)
        else:
            char_step(r, h, r_in[st], 1.0, nu_u, theta_dx, k, r1, h1, tmp)
        odd = not odd
    if odd:
        for i in range(n):
            r[i] = r1[i]
            h[i] = h1[i]
