"""Case (ii), Sec. III: a critical pile of size d fed at the wall."""

import numpy as np
import pytest

from exact_checks import assert_conserved, assert_pde_holds, jumps
from heapflow import EventKind, Material, exact

# d in units of d* = v (v + v_u) r0 / (v_u^2 theta_f): the event order changes at 1
# (ERRATA 12), and at v_u^2/v^2 the order of t_0 and t_1^- changes.
D_FACTORS = [0.2, 0.9, 1.1, 5.0, 30.0]


@pytest.fixture(params=D_FACTORS, ids=[f"d={f}d*" for f in D_FACTORS])
def sol(params, request):
    material, r0 = params
    d_star = exact.critical_pile(material, r0, 0.0).critical_d
    return exact.critical_pile(material, r0, request.param * d_star)


def t_max_of(sol):
    return sol.event_time("t12")


def test_pde_holds_in_every_region(sol):
    assert_pde_holds(sol, sol.material, t_max_of(sol), n=6000)


def test_static_stretch_while_the_front_is_motionless(sol):
    """Between t_{2m+1}^- and t_{2m+1} no grain rolls near the foot; h is frozen there.

    The rolling edge first retreats uphill along x = v_u (t - t_{2m+2}^-), then comes
    back down along x = -v (t - t_{2m}) and restarts the front at t_{2m+1}.
    """
    vu, v, th = sol.material.v_u, sol.material.v, sol.material.theta_f
    for m in range(0, 6):
        a, b = sol.event_time(f"t{2 * m + 1}-"), sol.event_time(f"t{2 * m + 1}")
        t = np.linspace(a, b, 9)[1:-1]
        edge = np.minimum(
            vu * (t - sol.event_time(f"t{2 * m + 2}-")),
            -v * (t - sol.event_time(f"t{2 * m}")),
        )
        xf = sol.front(t)
        assert np.all(edge > xf)
        for frac in (0.1, 0.5, 0.9):
            x = xf + frac * (edge - xf)
            np.testing.assert_array_equal(sol.r(x, t), 0.0)
            dt = 1e-6 * (b - a)
            np.testing.assert_allclose(sol.h(x, t + dt), sol.h(x, t - dt), atol=1e-13)
            np.testing.assert_allclose(
                sol.h(x, t), th * (x + sol.d + (m + 1) * sol.layer_width), atol=1e-13
            )
        above = edge + 1e-3 * (0 - edge)
        assert np.all(sol.r(above, t) > 0)


def test_initial_state_and_wall(sol):
    x = np.linspace(-sol.d, 0, 51)[:-1]
    np.testing.assert_allclose(
        sol.h(x, 0.0), sol.material.theta_f * (x + sol.d), atol=1e-15
    )
    np.testing.assert_allclose(sol.r(x, 0.0), 0.0)
    t = np.linspace(1e-6, t_max_of(sol), 300)
    np.testing.assert_allclose(sol.r(np.zeros_like(t), t), sol.r0, rtol=1e-12)


def test_grains_are_conserved(sol):
    labels = [f"t{n}" for n in range(1, 30)] + [f"t{n}-" for n in range(1, 30)]
    times = np.concatenate(
        (
            np.linspace(1e-3, sol.event_time("t30"), 500),
            [sol.event_time(s) for s in labels],
        )
    )
    assert_conserved(sol, times, initial_mass=sol.initial_mass())


def test_continuity_and_signs(sol):
    t_jump_end = sol.event_time("t1-")
    t_start = sol.event_time("t-1")
    for t in np.linspace(1e-3, t_max_of(sol), 400):
        r, h = sol.profiles(t)
        assert jumps(h).size == 0
        rj = jumps(r)
        if t < t_jump_end:
            # the step of rolling grains: down the pile, then at the moving front
            expected = [-sol.material.v * t] if t > 1e-12 else []
            np.testing.assert_allclose(rj, expected, rtol=1e-9)
        else:
            assert rj.size == 0, (t, rj)
        assert np.all(r.y >= 0) and np.all(h.y >= -1e-15)
        if t > t_start:
            assert float(h(sol.front(t))) == pytest.approx(0.0, abs=1e-12)


def test_event_times_eqs_e13001_e13002(sol):
    """ERRATA 1: e13001 carries r0/theta_f on its second term."""
    v, vu, th, r0, d = (
        sol.material.v,
        sol.material.v_u,
        sol.material.theta_f,
        sol.r0,
        sol.d,
    )
    s = v + vu
    for m in range(1, 12):
        t_even = m * s / (v * vu) * d + (m - 1) * m / 2 * s**2 / (v * vu**2) * r0 / th
        t_minus = m * s / (v * vu) * d + m * (m + 1) / 2 * s**2 / (v * vu**2) * r0 / th
        assert sol.event_time(f"t{2 * m - 2}") == pytest.approx(t_even, rel=1e-13)
        assert sol.event_time(f"t{2 * m}-") == pytest.approx(t_minus, rel=1e-13)
    for m in range(0, 12):
        vm = m * v + (m + 1) * vu
        t_odd = (
            vm / (v * vu) * d
            + m / 2 * s / (v * vu**2) * ((m - 1) * v + (m + 1) * vu) * r0 / th
        )
        t_odd_m = (
            vm / (v * vu) * d
            + (m + 1) / 2 * s / (v * vu**2) * (m * v + (m + 2) * vu) * r0 / th
        )
        assert sol.event_time(f"t{2 * m - 1}") == pytest.approx(t_odd, rel=1e-13)
        assert sol.event_time(f"t{2 * m + 1}-") == pytest.approx(t_odd_m, rel=1e-13)
    # Eq. (e13004): the motionless intervals do not change
    for m in range(1, 12):
        dt = sol.event_time(f"t{2 * m - 1}") - sol.event_time(f"t{2 * m - 1}-")
        assert dt == pytest.approx(s * d / (v * vu), rel=1e-10)


def test_times_scale_with_lengths(sol):
    """With r0, d times k, all times scale by k (ERRATA 1 is a dimension count)."""
    other = exact.critical_pile(sol.material, 3.0 * sol.r0, 3.0 * sol.d)
    for label in ("t-1", "t0", "t1-", "t1", "t2-", "t2", "t7-", "t8"):
        assert other.event_time(label) == pytest.approx(3.0 * sol.event_time(label))


def test_reduces_to_case_i_when_d_is_zero(params):
    material, r0 = params
    ii = exact.critical_pile(material, r0, 0.0)
    i = exact.empty_constant(material, r0)
    for n in range(1, 16):
        assert ii.event_time(f"t{n}") == pytest.approx(
            float(i.event_time(n)), rel=1e-13
        )
        if n >= 1:
            assert ii.event_time(f"t{n}-") == pytest.approx(
                float(i.event_time(n)), rel=1e-13
            )
    rng = np.random.default_rng(5)
    t = rng.uniform(0, float(i.event_time(14)), 3000)
    x = i.front(t) * rng.uniform(0, 1.2, t.size)
    x = np.minimum(x, 0.0)
    np.testing.assert_allclose(ii.front(t), i.front(t), rtol=1e-12)
    np.testing.assert_allclose(ii.h(x, t), i.h(x, t), atol=1e-12)
    np.testing.assert_allclose(ii.r(x, t), i.r(x, t), atol=1e-12)


def line_m(sol, m, t):
    """Eq. (e6): the m-th line of the front of case (i)."""
    v, vu, th = sol.material.v, sol.material.v_u, sol.material.theta_f
    vm = m * v + (m + 1) * vu
    return -m * (m + 1) / 2 * (v + vu) ** 2 / (vu * vm) * sol.r0 / th - v * vu / vm * t


def test_front_eq_e13003(sol):
    assert float(sol.front(0.5 * sol.event_time("t-1"))) == -sol.d
    for m in range(0, 10):
        a, b = sol.event_time(f"t{2 * m - 1}"), sol.event_time(f"t{2 * m + 1}-")
        t = np.linspace(a, b, 7)[1:-1]
        np.testing.assert_allclose(sol.front(t), line_m(sol, m, t), rtol=1e-12)
        c = sol.event_time(f"t{2 * m + 1}")
        t = np.linspace(b, c, 7)[1:-1]
        plateau = -sol.d - (m + 1) * sol.layer_width
        np.testing.assert_allclose(sol.front(t), plateau, rtol=1e-12)
        np.testing.assert_allclose(sol.front_speed(t), 0.0)
    # the foot never moves uphill
    t = np.linspace(0, sol.event_time("t20"), 5000)
    assert np.all(np.diff(sol.front(t)) <= 1e-12)


def test_critical_bands_eq_e13005(sol):
    """ERRATA 2: the band v_u (t - t_{2m+2}) < x < v_u (t - t_{2m+2}^-) is critical."""
    th = sol.material.theta_f
    vu = sol.material.v_u
    for m in range(0, 6):
        a, b = sol.event_time(f"t{2 * m + 2}-"), sol.event_time(f"t{2 * m + 2}")
        t = 0.5 * (a + b)
        lo = max(vu * (t - b), float(sol.front(t)))
        hi = min(vu * (t - a), 0.0)
        pieces = [p for p in sol.static_slopes(t) if abs(p[2] - th) < 1e-12 * th]
        assert any(
            p[0] == pytest.approx(lo, abs=1e-9) and p[1] >= hi - 1e-9 for p in pieces
        ), (m, pieces, lo, hi)
        # and the wall height is on a plateau, theta_f (d + (m + 1) L)
        expected = th * (sol.d + (m + 1) * sol.layer_width)
        assert float(sol.wall_height(t)) == pytest.approx(expected, rel=1e-12)


def test_moving_pieces_match_case_i(sol):
    """e13005, second line, equals e10: the same pieces in shifted strips."""
    i = exact.empty_constant(sol.material, sol.r0)
    v, vu, th, s = (
        sol.material.v,
        sol.material.v_u,
        sol.material.theta_f,
        (sol.material.v + sol.material.v_u),
    )
    for m in range(0, 6):
        slope = (m * v + (m + 1) * vu) / ((m + 1) * s) * th
        assert slope == pytest.approx(float(i.static_slope(m + 1)))
        # piece m is born at the front at t_{2m-1} and sits there until t_{2m+1}^-
        t = 0.5 * (sol.event_time(f"t{2 * m - 1}") + sol.event_time(f"t{2 * m + 1}-"))
        assert any(abs(p[2] - slope) < 1e-11 for p in sol.static_slopes(t))


def test_event_order_depends_on_d(params):
    """ERRATA 12: t_2^- < t_1 iff d > d*; both orders satisfy everything else."""
    material, r0 = params
    d_star = exact.critical_pile(material, r0, 0.0).critical_d
    below = exact.critical_pile(material, r0, 0.5 * d_star)
    above = exact.critical_pile(material, r0, 2.0 * d_star)
    assert below.event_time("t1") < below.event_time("t2-")
    assert above.event_time("t2-") < above.event_time("t1")


def test_events_sorted_and_labelled(sol):
    events = sol.events(sol.event_time("t20"))
    times = [e.t for e in events]
    assert times == sorted(times)
    labels = {e.label for e in events}
    for n in range(-1, 20):
        assert f"t{n}" in labels
    for n in range(1, 20):
        assert f"t{n}-" in labels
    for e in events:
        assert sol.event_time(e.label) == e.t
        if e.kind is EventKind.FRONT_STOPS:
            assert sol.front_speed(e.t + 1e-9 * e.t) == 0
        if e.kind is EventKind.FRONT_RESTARTS:
            assert sol.front_speed(e.t * (1 + 1e-9)) < 0


def test_wall_height_kinks_only_at_wall_events(sol):
    t = np.linspace(1e-3, sol.event_time("t10"), 20001)
    w = sol.wall_height(t)
    slope = np.diff(w) / np.diff(t)
    kinks = t[1:-1][np.abs(np.diff(slope)) > 1e-6 * np.max(np.abs(slope))]
    wall = np.array(
        [
            e.t
            for e in sol.events(sol.event_time("t10"))
            if e.kind is EventKind.BREAK_REACHES_WALL
        ]
    )
    # every detected kink lies within one sample of a wall event
    step = t[1] - t[0]
    assert np.all(np.min(np.abs(kinks[:, None] - wall[None, :]), axis=1) <= 2 * step)


@pytest.mark.parametrize("label", ["t0-", "t-1-", "t-3", "x1", "t"])
def test_bad_labels(label):
    sol = exact.critical_pile(Material(), 0.1, 1.0)
    with pytest.raises(ValueError, match="label"):
        sol.event_time(label)


def test_bad_d():
    with pytest.raises(ValueError, match=r"CriticalPile\.d = -1\.0; it must be >= 0"):
        exact.critical_pile(Material(), 0.1, -1.0)


def test_long_time_asymptotes_are_those_of_case_i():
    """Sec. III: the long-time asymptotes of case (ii) are those of Sec. II; the
    exact solution approaches them (e13, e132 and the square-root front law)."""
    mat = Material()
    cp = exact.critical_pile(mat, 0.1, 1.0)
    ci = exact.empty_constant(mat, 0.1)
    t = float(cp.event_time("t2001"))
    for name in (
        "asymptotic_front",
        "asymptotic_front_speed",
        "asymptotic_static_slope",
        "asymptotic_total_slope",
    ):
        assert getattr(cp, name)(t) == pytest.approx(getattr(ci, name)(t), rel=1e-15)
    assert float(cp.front(t)) == pytest.approx(float(cp.asymptotic_front(t)), rel=2e-3)
    x = np.linspace(0.5 * float(cp.front(t)), 0.0, 5)
    slope = -np.diff(cp.h(x, t))[0] / np.diff(x)[0]
    assert abs(slope) == pytest.approx(float(cp.asymptotic_static_slope(t)), rel=2e-3)
