"""Shared set-up of the grid-solver convergence tests: the exact cases and errors."""

from __future__ import annotations

import numpy as np

import heapflow as hf
from heapflow import exact
from heapflow.params import Problem
from heapflow.solve import solve

R0 = 0.1
THETA = 0.5
V_US = {"vu<v": 0.5, "vu=v": 1.0, "vu>v": 1.0 / 0.3}


def case(name: str, vu: float):
    """(problem, exact solution, t, length scale L) for a named case."""
    mat = hf.Material(v=1.0, v_u=vu, theta_f=THETA)
    if name == "i":
        ex = exact.empty_constant(mat, R0)
        p = Problem(material=mat, inflow=hf.ConstantInflow(r0=R0))
        return p, ex, float(ex.event_time(8)), ex.layer_width
    if name == "i'":
        ex = exact.empty_linear(mat, R0)
        p = Problem(material=mat, inflow=hf.LinearInflow(v0=R0))
        t = 5.0
        return p, ex, t, abs(float(ex.front(t))) / 4.3
    if name in ("ii-big", "ii-small"):
        d_star = exact.critical_pile(mat, R0, 0.0).critical_d
        d = 3.0 * d_star if name == "ii-big" else 0.5 * d_star
        ex = exact.critical_pile(mat, R0, d)
        p = Problem(
            material=mat, inflow=hf.ConstantInflow(r0=R0), initial=hf.CriticalPile(d=d)
        )
        return p, ex, float(ex.event_time("t8")), ex.layer_width
    raise ValueError(name)


def errors(
    name: str,
    vu: float,
    n: int,
    scheme: str,
    n_record: int = 401,
    t: float | None = None,
):
    """L1 errors of h and r [L^2] and the front error [L] with dx = L / n, at the
    case's own time or at ``t``."""
    p, ex, t_case, length = case(name, vu)
    t = t_case if t is None else t
    sol = solve(p, t, t_eval=[t], dx=length / n, scheme=scheme, n_record=n_record)
    x = sol.x
    dx = float(x[1] - x[0])
    eh = float(np.abs(sol.h[-1] - ex.h(x, t)).sum() * dx)
    er = float(np.abs(sol.r[-1] - ex.r(x, t)).sum() * dx)
    # The front error is the mean over the recorded trajectory on [t/2, t]: a single
    # instant samples the cell-by-cell advance of the foot at one arbitrary phase.
    tr = sol.stats["record_t"]
    keep = tr >= 0.5 * t
    ef = float(np.mean(np.abs(sol.stats["record_front"][keep] - ex.front(tr[keep]))))
    return eh, er, ef, sol


def orders(errs) -> np.ndarray:
    """Observed orders log2(e_k / e_{k+1}) between successive halvings of dx."""
    e = np.asarray(errs, dtype=float)
    return np.log2(e[:-1] / np.maximum(e[1:], 1e-300))


def fitted_order(errs) -> float:
    """Least-squares slope of log2(e) against -log2(dx) over all resolutions."""
    e = np.log2(np.asarray(errs, dtype=float))
    k = np.arange(e.size, dtype=float)
    return float(-np.polyfit(k, e, 1)[0])
