"""Plain-NumPy twins of :mod:`heapflow.grid._kernels_models`, same signatures.

Vectorised array expressions, checked against the compiled kernels on random input
(tests/test_grid_models_kernels.py). They share :func:`settle` with every other
kernel. The grid layout is drawn in :mod:`heapflow.grid._kernels_models`.
"""

from __future__ import annotations

import math

import numpy as np

from ._reference import settle

__all__ = [
    "h_substeps",
    "model_char_advance",
    "model_char_step",
    "model_flux_advance",
    "model_flux_step",
]

_S_MAX = 0.8
_K_CAP = 4096


def h_substeps(r_out, h_out, tmp, vu, gam, dt_dx, theta_dx, k) -> None:
    """Twin of :func:`heapflow.grid._kernels_models.h_substeps`."""
    if k <= 0:
        smax = float(np.max((vu + gam * r_out) * dt_dx)) if r_out.size else 0.0
        k = max(1, min(_K_CAP, math.ceil(smax / _S_MAX)))
    idx = np.arange(r_out.size)
    for _ in range(k):
        hh = h_out.copy()
        s = (vu + gam * r_out) * dt_dx / k
        m = np.floor(s).astype(np.int64)
        w = s - m
        a = hh[np.maximum(idx - m, 0)]
        b = hh[np.maximum(idx - m - 1, 0)]
        ex = hh - ((1.0 - w) * a + w * b + s * theta_dx)
        r_out[:], h_out[:] = settle(r_out, hh, ex)
    tmp[:] = h_out


def _wall_deposit(r_out, h_out, wall) -> None:
    if wall == 1:
        r_out[0], h_out[0] = settle(r_out[0], h_out[0], -r_out[0] - 1.0)


def model_char_step(
    r, h, r_in, frac, v, vu, gam, theta_dx, k, wc, wall, r_out, h_out, tmp
) -> None:
    """Twin of :func:`heapflow.grid._kernels_models.model_char_step`."""
    content = wc[:-1] * r
    right = np.append(content[1:], wc[-1] * r_in)
    keep = np.full(r.size, 1.0 - frac)
    if wall == 1 and r.size:
        keep[0] = 1.0
    r_out[:] = (keep * content + frac * right) / wc[:-1]
    h_out[:] = h
    _wall_deposit(r_out, h_out, wall)
    h_substeps(r_out, h_out, tmp, vu, gam, frac / v, theta_dx, k)


def model_char_advance(
    r, h, r_in, v, vu, gam, theta_dx, k, wc, wall, r1, h1, tmp
) -> None:
    """Twin of :func:`heapflow.grid._kernels_models.model_char_advance`."""
    for value in r_in:
        model_char_step(
            r, h, value, 1.0, v, vu, gam, theta_dx, k, wc, wall, r1, h1, tmp
        )
        r[:], h[:] = r1, h1


def model_flux_step(
    r, h, r_in, dt_dx, g, vu, gam, theta_dx, wc, wf, wall, r_out, h_out, tmp
) -> None:
    """Twin of :func:`heapflow.grid._kernels_models.model_flux_step`."""
    flux = wf * 0.5 * g * np.append(r, r_in) ** 2  # F at faces i-1/2, i = 0..N
    if wall == 1:
        flux[0] = 0.0
    r_out[:] = np.maximum(r + dt_dx * (flux[1:] - flux[:-1]) / wc[:-1], 0.0)
    h_out[:] = h
    _wall_deposit(r_out, h_out, wall)
    h_substeps(r_out, h_out, tmp, vu, gam, dt_dx, theta_dx, 0)


def model_flux_advance(
    r, h, r_in, dt_dx, g, vu, gam, theta_dx, wc, wf, wall, r1, h1, tmp
) -> None:
    """Twin of :func:`heapflow.grid._kernels_models.model_flux_advance`."""
    courant = 0.0
    for value in r_in:
        rmax = max(float(np.max(r)), 0.0) if r.size else 0.0
        if np.isnan(rmax) or not g * rmax * dt_dx <= 1.0e300:
            return math.inf
        courant = max(courant, g * rmax * dt_dx)
        if courant > 1.0:
            return courant
        model_flux_step(
            r, h, value, dt_dx, g, vu, gam, theta_dx, wc, wf, wall, r1, h1, tmp
        )
        r[:], h[:] = r1, h1
    return courant
