"""Ripples of the grid solver's r behind the jump front of Fig. 1 (a, b).

Case (i) at the instants of Fig. 1(a) (t1/2) and (b) (t1): the grid run at the
default cell dx0 of ``heapflow paper`` (and ``heapflow run``) and at dx0/2, dx0/4,
against the closed form :func:`heapflow.exact.empty_constant`. Printed per dx and
instant, for e = r_grid - r_exact on the cells behind the front x_f:

- peak: max |e| / r0, the first two cells behind x_f (the jump itself) left out;
- band: how far behind x_f |e| still exceeds 1 % of r0 [L], and that in cells;
- flips: how often the sign of r's cell slope changes behind x_f;
- L1: the integral of |e| over the pile, over r0 |x_f| [-].

    PYTHONPATH=src python benchmarks/ripples_fig1.py
"""

from __future__ import annotations

import numpy as np

import heapflow as hf
from heapflow import exact
from heapflow.config import SolverSpec
from heapflow.figures.data import PAPER, figure_1_data
from heapflow.figures.report import paper_problems


def ripple(sol, cf, t: float, r0: float) -> dict[str, float]:
    """Ripple measures of the grid run ``sol`` against the closed form ``cf`` at t.

    Returns peak (max |e| / r0 past the first two cells), band [L], band_cells,
    flips and L1, as described in the module docstring.
    """
    i = int(np.argmin(np.abs(np.asarray(sol.t) - t)))
    t = float(sol.t[i])
    x, r = np.asarray(sol.x), np.asarray(sol.r[i])
    dx = float(np.median(np.diff(x)))
    xf = float(cf.front(t))
    behind = (x > xf) & (x < 0.0)
    xs = x[behind]
    e = r[behind] - np.asarray(cf.r(xs, t))
    past = xs > xf + 2.0 * dx
    big = np.flatnonzero(np.abs(e) > 0.01 * r0)
    band = float(xs[big[-1]] - xf) if big.size else 0.0
    s = np.sign(np.diff(r[behind]))
    s = s[s != 0]
    return {
        "peak": float(np.max(np.abs(e[past]))) / r0,
        "band": band,
        "band_cells": band / dx,
        "flips": int(np.count_nonzero(s[1:] != s[:-1])),
        "L1": float(np.sum(np.abs(e)) * dx) / (r0 * abs(xf)),
    }


def main() -> None:
    problem, t_end = paper_problems(PAPER)["i"]
    cf = exact.empty_constant(PAPER.material, PAPER.r0)
    times = [p.t for p in figure_1_data(PAPER).panels[:2]]
    opts = SolverSpec(method="grid").options()
    # The default cell of the paper's run (it follows t_end).
    dx0 = float(hf.solve(problem, t_end, t_eval=[0.0, t_end], **opts).options["dx"])
    for k in (1, 2, 4):
        sol = hf.solve(problem, 1.01 * max(times), t_eval=times, dx=dx0 / k, **opts)
        for label, t in zip(("(a)", "(b)"), times, strict=True):
            m = ripple(sol, cf, t, PAPER.r0)
            print(
                f"dx0/{k} = {dx0 / k:.5g}  {label} t = {t:.4g}: "
                f"peak {m['peak']:.3f} r0, "
                f"band {m['band']:.4f} ({m['band_cells']:.1f} cells), "
                f"flips {m['flips']}, L1 {m['L1']:.4f}"
            )


if __name__ == "__main__":
    main()
