"""The grid solver's ripples behind the jump front of Fig. 1(a, b) narrow with dx.

The characteristic scheme overshoots at the jump of r at the front (case i, before
t1) by a peak of about 6-12 % of r0 that does not shrink with dx (as at any jump
captured on cells), but the rippled band behind the front narrows and the L1
error of r falls about in proportion to dx (benchmarks/ripples_fig1.py).
"""

from __future__ import annotations

import numpy as np

import heapflow as hf
from heapflow import exact
from heapflow.figures.data import PAPER
from heapflow.figures.report import paper_problems


def _ripple(dx: float, t: float) -> tuple[float, float, float]:
    """(L1 of r - r_exact over r0 |x_f|, band where |e| > 1 % r0 [L], peak / r0)."""
    problem, _ = paper_problems(PAPER)["i"]
    cf = exact.empty_constant(PAPER.material, PAPER.r0)
    sol = hf.solve(problem, t, t_eval=[t], dx=dx, scheme="characteristic")
    x, r = np.asarray(sol.x), np.asarray(sol.r[-1])
    xf = float(cf.front(t))
    behind = (x > xf) & (x < 0.0)
    e = r[behind] - np.asarray(cf.r(x[behind], t))
    big = np.flatnonzero(np.abs(e) > 0.01 * PAPER.r0)
    band = float(x[behind][big[-1]] - xf) if big.size else 0.0
    l1 = float(np.sum(np.abs(e)) * dx) / (PAPER.r0 * abs(xf))
    return l1, band, float(np.max(np.abs(e))) / PAPER.r0


def test_ripples_behind_the_jump_front_narrow_with_dx():
    cf = exact.empty_constant(PAPER.material, PAPER.r0)
    t = 0.5 * float(cf.event_time(1))  # Fig. 1(a): the jump runs downhill
    coarse, fine = _ripple(0.0065, t), _ripple(0.00325, t)
    # There are ripples: a jump of r is captured on cells.
    assert coarse[2] > 0.01 and fine[2] > 0.01
    # First order in L1: halving dx about halves the error (ratio 1.8-1.9).
    assert fine[0] < 0.65 * coarse[0]
    # The rippled band behind the front narrows.
    assert fine[1] < 0.75 * coarse[1]
