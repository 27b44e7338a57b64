"""Shared set-up of the model-option tests: exact cases and their grid errors."""

from __future__ import annotations

import numpy as np

import heapflow as hf
from heapflow import beyond

MAT = hf.Material(v=1.0, v_u=1.0, theta_f=0.5)
R0 = 0.1


def table_pile(fun, x_left: float, n: int = 4001) -> hf.TablePile:
    """A fine piecewise-linear table of h = fun(x) on [x_left, 0]."""
    x = np.linspace(x_left, 0.0, n)
    return hf.TablePile(x=tuple(x), h=tuple(np.maximum(fun(x), 0.0)))


def uniform_deposit(exchange: str, velocity: str):
    """(problem, exact, t_end) of the uniform-deposition jump front (docs/beyond.md)."""
    gamma = 10.0 if exchange == "thin" else None
    g = 10.0 if velocity == "linear" else None
    kw = {"material": MAT, "r0": R0, "c0": 0.05, "gamma": gamma, "g": g}
    ex = beyond.UniformDeposit(**kw)
    x_left = 0.7 * ex.x_min
    # Lift the pile so that it is >= 0.05 everywhere (h_init may dip below 0).
    low = float(np.min(ex.h_init(np.linspace(x_left, 0.0, 2001))))
    ex = beyond.UniformDeposit(**kw, base=0.05 - min(low, 0.0))
    if velocity == "linear":
        t_end = 0.8 * float(ex.arrival(x_left))
    else:
        t_end = 0.8 * (-x_left / MAT.v)
    model = hf.Model(exchange=exchange, gamma=gamma, velocity=velocity, g=g)
    p = hf.Problem(
        material=MAT,
        inflow=hf.ConstantInflow(r0=R0),
        initial=table_pile(ex.h_init, x_left),
        model=model,
    )
    return p, _Clipped(ex, x_left), t_end


class _Clipped:
    """The exact solution with the pile cut at x_left (h = 0 beyond, as the table)."""

    def __init__(self, ex, x_left):
        self.ex, self.x_left = ex, x_left

    def r(self, x, t):
        return self.ex.r(x, t)

    def h(self, x, t):
        x = np.asarray(x, dtype=float)
        inside = x >= self.x_left
        return np.where(inside, self.ex.h(np.where(inside, x, 0.0), t), 0.0)

    def front(self, t):
        return self.ex.front(t)


def l1_errors(sol, ex, t, weights=None):
    """L1 errors of h and r at time t [L^2] (area-weighted if ``weights``)."""
    x = sol.x
    dx = float(x[1] - x[0])
    w = np.ones_like(x) if weights is None else weights
    eh = float(np.sum(w * np.abs(sol.h[-1] - ex.h(x, t))) * dx)
    er = float(np.sum(w * np.abs(sol.r[-1] - ex.r(x, t))) * dx)
    return eh, er


def fitted_order(errs) -> float:
    """Least-squares slope of log2(e) against the number of halvings of dx."""
    e = np.log2(np.asarray(errs, dtype=float))
    return float(-np.polyfit(np.arange(e.size, dtype=float), e, 1)[0])
