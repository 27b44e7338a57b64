"""Short inflow pulses: the default dx resolves them, a coarse given dx warns.

A pulse of duration tau pours a packet v tau long; the static sheet it leaves
behind is the deposit slope times that length (Eq. e3), which the grid knows
only to a cell. The case is the reliability review's probe 2d.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import heapflow as hf
from heapflow.resolution import inflow_pulses
from heapflow.tracking import run_exact

PULSE = hf.TableInflow(t=(0.0, 0.1, 0.1001, 0.1002, 5.0), r0=(0.0, 0.0, 1.0, 0.0, 0.0))


def _share(inflow, t_end=5.0):
    return inflow_pulses(inflow, t_end, float(inflow.cumulative(t_end)))


def test_pulses_of_a_table():
    (p,) = _share(PULSE)
    assert p.start == pytest.approx(0.1, abs=1e-12)
    assert p.duration == pytest.approx(2e-4, rel=1e-9)
    assert p.grains == pytest.approx(1e-4, rel=1e-9)
    # Constant, rising, and a step up: nothing falls back, no pulse.
    assert _share(hf.TableInflow(t=(0.0, 1.0), r0=(0.1, 0.1))) == []
    assert _share(hf.TableInflow(t=(0.0, 1.0, 1.001), r0=(0.1, 0.1, 0.2))) == []
    # An inflow that starts high and stops: one pulse from t = 0 (nothing is
    # poured before).
    (p,) = _share(hf.TableInflow(t=(0.0, 1.0, 1.2), r0=(0.1, 0.1, 0.0)))
    assert (p.start, p.duration) == (0.0, pytest.approx(1.2))
    # Two maxima with a shallow dip between them are one pulse (prominence).
    (p,) = _share(hf.TableInflow(t=(0, 0.25, 0.5, 0.75, 1), r0=(0, 1, 0.9, 1, 0)))
    assert p.duration == pytest.approx(1.0)
    # A spike holding 0.03 % of the grains does not count.
    spike = hf.TableInflow(t=(0, 1, 1.0001, 1.0002, 3), r0=(0.1, 0.1, 1, 0.1, 0.1))
    assert _share(spike) == []
    # A pulse after t_end does not count.
    assert inflow_pulses(PULSE, 0.05, 1.0) == []


def _rel_l1_h(sol, run, t):
    j = int(np.argmin(np.abs(sol.t - t)))
    dx = sol.options["dx"]
    _, h = run.state(t)
    edges = np.concatenate((sol.x - 0.5 * dx, [0.0]))
    cum = np.array([h.integral(edges[0], e) for e in edges])
    hm = np.diff(cum) / dx
    return float(np.abs(sol.h[j] - hm).sum() / hm.sum())


@pytest.mark.parametrize("scheme", ["characteristic", "richardson"])
def test_the_default_dx_resolves_a_short_pulse(scheme):
    # Before: dx = 8.6e-5 (2.3 cells across the packet), L1(h) / M_h = 0.61 at
    # t = 0.3 with no warning. Measured now: 0.030 (characteristic, dx = 1e-5)
    # and 0.025 (richardson, dx = 1.25e-5).
    p = hf.Problem(inflow=PULSE)
    run = run_exact(p, 0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", hf.ResolutionWarning)
        sol = hf.solve(p, 0.3, t_eval=[0.3], scheme=scheme)
    err = _rel_l1_h(sol, run, 0.3)
    assert sol.options["dx"] <= 2e-4 / 16 * (1 + 1e-9)
    assert err < 0.05, (scheme, sol.options["dx"], err)


@pytest.mark.parametrize("scheme", ["characteristic", "richardson", "upwind", "muscl"])
def test_a_dx_that_cannot_resolve_the_pulse_warns(scheme):
    p = hf.Problem(inflow=PULSE)
    with pytest.warns(hf.ResolutionWarning, match=r"lasts 0\.0002.*dx <= "):
        hf.solve(p, 0.12, dx=1e-4, scheme=scheme)


@pytest.mark.parametrize("scheme", ["upwind", "muscl"])
def test_the_courant_limited_schemes_warn_at_their_default(scheme):
    # They smear the packet over about sqrt(dx v t): no practical dx resolves it,
    # and the warning points to scheme "characteristic".
    p = hf.Problem(inflow=PULSE)
    with pytest.warns(hf.ResolutionWarning, match="'characteristic' resolves it"):
        hf.solve(p, 0.12, scheme=scheme)


@pytest.mark.parametrize("scheme", ["characteristic", "richardson", "upwind", "muscl"])
def test_the_paper_cases_and_slow_tables_are_silent(scheme):
    mat = hf.Material(v=1.0, v_u=1.0, theta_f=0.5)
    problems = [
        hf.Problem(material=mat),
        hf.Problem(material=mat, inflow=hf.LinearInflow(v0=0.1)),
        hf.Problem(material=mat, initial=hf.CriticalPile(d=1.0)),
        hf.Problem(
            material=mat, inflow=hf.TableInflow(t=(0, 1, 1.2), r0=(0.1, 0.1, 0))
        ),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error", hf.ResolutionWarning)
        for p in problems:
            hf.solve(p, 1.5, scheme=scheme)
            hf.solve(p, 1.5, dx=0.02, scheme=scheme)


@pytest.mark.parametrize("scheme", ["characteristic", "richardson", "upwind", "muscl"])
@pytest.mark.parametrize("r0", [0.0, 0.1])
def test_the_front_of_an_empty_bed_is_exactly_the_wall(scheme, r0):
    # Before: +4e-18 / -2.7e-17 (the wall recomputed from cell centres).
    p = hf.Problem(inflow=hf.ConstantInflow(r0=r0))
    sol = hf.solve(p, 0.5, scheme=scheme)
    assert sol.front[0] == 0.0
    assert sol.stats["record_front"][0] == 0.0
    if r0 == 0.0:
        assert np.all(sol.front == 0.0)


def test_a_default_capped_by_the_work_ceiling_warns():
    # The dx that resolves the pulse would need more than max_cell_updates: the
    # default is the finest dx that fits, and it says so.
    p = hf.Problem(inflow=PULSE)
    with pytest.warns(hf.ResolutionWarning, match="the largest that fits"):
        sol = hf.solve(p, 0.12, max_cell_updates=1e7)
    assert sol.options["dx"] > 2e-4 / 5
