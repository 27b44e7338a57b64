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


@pytest.mark.parametrize(
    ("x", "u"), [([], []), ([-0.5, 0.5], [1.0]), ([[-0.5, 0.5]], [[1.0, 1.0]])]
)
def test_foot_refuses_arrays_that_are_not_one_profile(x, u):
    with pytest.raises(ValueError, match=r"same length >= 1.*got shapes"):
        D.foot(np.array(x), np.array(u))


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


def test_kinks_of_an_exact_solution_find_every_event():
    """Case (i) from the exact solver, 3001 samples to t = 30: the front bends at
    every odd event and the wall height at every even one (Eqs. e6, e7, e11), even
    the late corners where the speed changes by only about 1/m, and the first ones
    that lie within a default fit window of the start. (The old defaults, a window
    of n // 50 samples and rel_tol 0.3, returned one corner, at t = 0.6, for each.)
    """
    ex = exact.empty_constant(hf.Material(), 0.1)
    t_end = 30.0
    sol = hf.solve(
        hf.Problem(), t_end, method="exact", t_eval=np.linspace(0, t_end, 3001)
    )
    times = {e.label: float(e.t) for e in ex.events(t_end)}
    odd = [times[f"t{k}"] for k in range(1, 60, 2) if times.get(f"t{k}", 99) < t_end]
    even = [times[f"t{k}"] for k in range(2, 60, 2) if times.get(f"t{k}", 99) < t_end]
    front = [tk for tk, _ in D.front_kinks(sol)]
    wall = [tk for tk, _ in D.wall_kinks(sol)]
    np.testing.assert_allclose(front, odd, atol=1e-9)
    np.testing.assert_allclose(wall, even, atol=1e-9)
    assert D.layer_period(sol) == pytest.approx(ex.layer_width, rel=1e-9)


def test_kinks_near_the_ends_of_a_clean_signal():
    t = np.linspace(0.0, 1.0, 201)
    y = np.minimum(-t, -2.0 * t + 0.0123) + np.maximum(0.0, t - 0.991)
    found = [tk for tk, _ in D.kinks(t, y)]
    np.testing.assert_allclose(found, [0.0123, 0.991], atol=1e-12)


@pytest.mark.parametrize("spacing", ["geometric", "random"])
def test_kinks_of_an_exact_solution_on_uneven_t_eval(spacing):
    """Uneven output times: a straight line has non-zero second differences there,
    so the old noise test (on y's second differences) took the exact front for a
    noisy one and found 2 of the 13 front corners (and 2 of 12 wall corners)."""
    mat = hf.Material(v_u=3.3)
    ex = exact.empty_constant(mat, 0.1)
    t_end = 28.0
    if spacing == "geometric":
        te = np.concatenate(([0.0], np.geomspace(1e-3, t_end, 500)))
    else:
        rng = np.random.default_rng(0)
        te = np.sort(np.concatenate(([0.0, t_end], rng.uniform(0, t_end, 798))))
    sol = hf.solve(hf.Problem(material=mat), t_end, method="exact", t_eval=te)
    times = {e.label: float(e.t) for e in ex.events(t_end)}
    odd = [times[f"t{k}"] for k in range(1, 80, 2) if f"t{k}" in times]
    even = [times[f"t{k}"] for k in range(2, 80, 2) if f"t{k}" in times]
    np.testing.assert_allclose([tk for tk, _ in D.front_kinks(sol)], odd, atol=1e-9)
    np.testing.assert_allclose([tk for tk, _ in D.wall_kinks(sol)], even, atol=1e-9)
    assert D.layer_period(sol) == pytest.approx(ex.layer_width, rel=1e-9)


def test_kinks_of_a_piecewise_linear_signal_on_uneven_times():
    t = np.sort(np.random.default_rng(1).uniform(0.0, 10.0, 400))
    y = np.minimum(-t, -0.25 * t - 3.0) + 0.5 * np.maximum(0.0, t - 7.3)
    found = [tk for tk, _ in D.kinks(t, y)]
    np.testing.assert_allclose(found, [4.0, 7.3], atol=1e-9)


@pytest.mark.parametrize(
    ("problem", "t_end", "dx"),
    [
        # The wall height grows straight to about 1e-10 and wobbles by ~1e-6:
        # the old test called it clean and reported 231 / 391 / 315 wall corners.
        (hf.Problem(material=hf.Material(v_u=0.5), inflow=hf.LinearInflow(v0=0.05)),
         10.0, None),
        (hf.Problem(material=hf.Material(v_u=0.5), model=hf.Model(far_wall=1.0)),
         10.0, 0.02),
        (hf.Problem(material=hf.Material(v_u=0.5),
                    model=hf.Model(geometry="axisymmetric", feed_radius=0.5)),
         5.0, None),
    ],
)  # fmt: skip
def test_nearly_straight_grid_wall_is_not_taken_for_clean(problem, t_end, dx):
    sol = hf.solve(problem, t_end, dx=dx)
    rec_t, rec_wall = sol.stats["record_t"], sol.stats["record_wall"]
    assert len(D.kinks(rec_t, rec_wall)) <= 3
    walls = [e for e in sol.events if e.kind.name == "WALL_KINK"]
    assert len(walls) <= 3


@pytest.mark.parametrize("m", [2, 4, 7, 41])
def test_window_slopes_are_the_least_squares_lines_of_each_window(m):
    """kinks fits all its full windows at once (_window_slopes); each slope is the
    one _line fits to that window alone, on uneven times and a rough signal."""
    rng = np.random.default_rng(m)
    t = np.sort(rng.uniform(0.0, 50.0, 300))
    y = np.cumsum(rng.normal(size=t.size))
    s = D._window_slopes(t, y, m)
    assert s.shape == (t.size - m + 1,)
    want = np.array([D._line(t[i : i + m], y[i : i + m])[0] for i in range(s.size)])
    np.testing.assert_allclose(s, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
    # A window of one repeated time has no slope: 0, as _line gives.
    assert D._window_slopes(np.zeros(5), np.arange(5.0), 3).tolist() == [0.0] * 3


@pytest.mark.parametrize("m", [5, 65, 301])
def test_window_slopes_from_running_sums_are_the_least_squares_lines(m, monkeypatch):
    """Beyond _DIRECT_WORK elements the window slopes come from running sums (O(n)
    work and memory); forced here on a short signal, they are _line's slopes to
    1e-9 of the largest, on uneven times and a rough signal with a trend."""
    monkeypatch.setattr(D, "_DIRECT_WORK", 0)
    rng = np.random.default_rng(m)
    t = 100.0 + np.sort(rng.uniform(0.0, 50.0, 6000))
    y = 5.0 * t + np.cumsum(rng.normal(size=t.size))
    s = D._window_slopes(t, y, m)
    assert s.shape == (t.size - m + 1,)
    idx = np.unique(np.linspace(0, s.size - 1, 400).astype(int))
    want = np.array([D._line(t[i : i + m], y[i : i + m])[0] for i in idx])
    np.testing.assert_allclose(s[idx], want, rtol=0, atol=1e-9 * np.abs(want).max())
    assert D._window_slopes(np.zeros(2 * m), np.arange(2.0 * m), m).tolist() == [
        0.0
    ] * (m + 1)


@pytest.mark.parametrize("m", [5, 41, 301])
def test_a_noisy_signal_s_window_slopes_are_the_least_squares_lines(m):
    """A noisy signal's fits (direct=False) come from running sums over longer
    blocks once the job exceeds _SMALL_WORK: _line's slopes to 1e-9 of the largest
    all the same."""
    rng = np.random.default_rng(m + 1)
    t = 100.0 + np.sort(rng.uniform(0.0, 50.0, 20_000))
    y = 5.0 * t + np.cumsum(rng.normal(size=t.size))
    assert (t.size - m + 1) * m > D._SMALL_WORK
    s = D._window_slopes(t, y, m, direct=False)
    idx = np.unique(np.linspace(0, s.size - 1, 400).astype(int))
    want = np.array([D._line(t[i : i + m], y[i : i + m])[0] for i in idx])
    np.testing.assert_allclose(s[idx], want, rtol=0, atol=1e-9 * np.abs(want).max())


def _noisy_corners(n: int):
    t = np.linspace(0.0, 10.0, n)
    y = np.minimum(-t, -0.25 * t - 3.0) + 0.5 * np.maximum(0.0, t - 7.3)
    return t, y + 1e-4 * np.random.default_rng(n).normal(size=n)


def test_kinks_memory_is_linear_in_the_number_of_samples():
    """The fits of kinks (windows of n // 50 samples) once held n x n/50 arrays:
    30k samples took 305 MB, 200k would take 6 GB per array. Now the peak of
    Python-side allocations is a few dozen floats per sample, and 4x the samples
    take about 4x the memory (not 16x); the corners are still found."""
    import tracemalloc

    peaks = {}
    for n in (50_000, 200_000):
        t, y = _noisy_corners(n)
        tracemalloc.start()
        found = D.kinks(t, y)
        peaks[n] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        np.testing.assert_allclose([k[0] for k in found], [4.0, 7.3], atol=0.01)
        assert peaks[n] < 40 * 8 * n, (n, peaks[n] / (8 * n))
    assert peaks[200_000] < 6 * peaks[50_000], peaks


@pytest.mark.parametrize("w", [0, 1, 3, 17, 250])
def test_sliding_max_is_the_window_maximum_cut_at_the_ends(w):
    rng = np.random.default_rng(w)
    for n in (1, 2, 5, 40, 501):
        a = rng.integers(0, 4, n).astype(float)  # ties on purpose
        brute = [a[max(0, j - w) : min(n, j + w + 1)].max() for j in range(n)]
        np.testing.assert_array_equal(D.sliding_max(a, w), brute)
