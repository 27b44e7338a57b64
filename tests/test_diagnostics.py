"""Diagnostics: sub-cell foot, kinks, straight pieces, layer period, mass defect."""

from __future__ import annotations

import numpy as np
import pytest

import heapflow as hf
from heapflow import diagnostics as D
from heapflow import exact


def _cells(xf, jump, slope, n=200, length=2.0):
    """Exact cell averages of J + S (x - xf) for x > xf, 0 before."""
    dx = length / n
    faces = -length + dx * np.arange(n + 1)
    a, b = np.maximum(faces[:-1] - xf, 0.0), np.maximum(faces[1:] - xf, 0.0)
    u = (jump * (b - a) + 0.5 * slope * (b * b - a * a)) / dx
    return 0.5 * (faces[1:] + faces[:-1]), u, dx


@pytest.mark.parametrize("xf", [-1.3, -1.2937, -1.2961, -1.2999])
@pytest.mark.parametrize(("jump", "slope"), [(0.0, 0.4), (0.05, 0.2), (0.05, 0.0)])
def test_foot_exact_on_ramp_and_step(xf, jump, slope):
    x, u, dx = _cells(xf, jump, slope)
    assert abs(D.foot(x, u) - xf) < 1e-9 * dx * 1e3


def test_kinks_of_piecewise_linear_signal():
    t = np.linspace(0, 10, 2001)
    corners = [2.0, 5.5, 8.0]
    slopes = [-1.0, -0.5, 0.0, -0.3]
    y = np.zeros_like(t)
    for j, (c0, s) in enumerate(zip([0.0, *corners], slopes, strict=True)):
        y += s * np.clip(t - c0, 0, [*corners, np.inf][j] - c0)
    found = D.kinks(t, y + 1e-5 * np.sin(317 * t))
    assert len(found) == 3
    np.testing.assert_allclose([k[0] for k in found], corners, atol=0.02)


def test_straight_pieces_of_exact_profile():
    mat = hf.Material()
    ex = exact.empty_constant(mat, 0.1)
    t = float(ex.event_time(6)) + 0.1
    x = np.linspace(float(ex.front(t)) + 1e-6, 0.0, 4001)
    pieces = D.straight_pieces(x, ex.h(x, t), tol=1e-6)
    want = [s for *_, s in ex.static_slopes(t)]
    np.testing.assert_allclose(sorted(p[2] for p in pieces), sorted(want), rtol=1e-6)


def test_layer_period_and_mass_defect_of_grid_solution():
    mat = hf.Material()
    ex = exact.empty_constant(mat, 0.1)
    t = float(ex.event_time(12))
    sol = hf.solve(hf.Problem(), t, t_eval=np.linspace(0, t, 801))  # default dx
    assert np.max(np.abs(D.mass_defect(sol))) < 1e-12
    np.testing.assert_allclose(D.wall_height(sol), sol.diagnostics["wall_height"])
    lp = D.layer_period(sol)
    assert abs(lp - ex.layer_width) < 0.1 * ex.layer_width, (lp, ex.layer_width)
