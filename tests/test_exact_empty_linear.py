"""Case (i'), Sec. II B: linearly growing input r0 = v0 t."""

import math

import numpy as np
import pytest

from exact_checks import assert_conserved, assert_pde_holds
from heapflow import Material, exact


@pytest.fixture(params=[0.01, 0.2, 5.0], ids=["slow", "medium", "fast"])
def sol(params, request):
    material, _ = params
    return exact.empty_linear(material, request.param)


def test_pde_and_wall(sol):
    assert_pde_holds(sol, sol.material, 10.0)
    t = np.linspace(0, 10, 101)
    np.testing.assert_allclose(sol.r(np.zeros_like(t), t), sol.v0 * t, rtol=1e-13)


def test_front_speed_solves_the_quadratic_of_eq_i2(sol):
    v, vu, th = sol.material.v, sol.material.v_u, sol.material.theta_f
    vd = sol.front_speed
    a = 1.0 + th * vu / sol.v0
    assert 0.0 < vd < v
    assert a * vd**2 + (vu - v) * vd - v * vu == pytest.approx(0.0, abs=1e-13 * v * vu)


def test_printed_eq_i2_fails_only_where_the_errata_say(sol):
    """ERRATA 6: printed, i2 is the negative root for v_u < v and 0*inf at v_u = v."""
    v, vu, th, v0 = sol.material.v, sol.material.v_u, sol.material.theta_f, sol.v0
    a = 1.0 + th * vu / v0
    if vu == v:
        return  # printed: 0 * inf
    printed = 0.5 * (vu - v) / a * (math.sqrt(1 + 4 * v * vu / (vu - v) ** 2 * a) - 1)
    if vu > v:
        assert printed == pytest.approx(sol.front_speed, rel=1e-12)
    else:
        assert printed < 0 < sol.front_speed


def test_grains_are_conserved(sol):
    assert_conserved(sol, np.linspace(0.01, 50, 200))
    t = np.linspace(0.1, 5, 10)
    np.testing.assert_allclose(
        sol.rolling_amount(t) + sol.static_amount(t), sol.poured(t), rtol=1e-13
    )


def test_limits_eqs_i3_i4(params):
    material, _ = params
    v, vu, th = material.v, material.v_u, material.theta_f
    fast = exact.empty_linear(material, 1e6 * vu * th)
    assert fast.front_speed == pytest.approx(v, rel=1e-5)  # Eq. (i3)
    slow = exact.empty_linear(material, 1e-8 * vu * th)
    assert slow.front_speed == pytest.approx(math.sqrt(slow.v0 * v / th), rel=1e-3)
    assert slow.static_slope == pytest.approx(th, rel=1e-3)  # Eq. (i4)


def test_critical_rate_eq_i5(params):
    material, _ = params
    star = exact.empty_linear(material, 1.0).critical_rate
    sol = exact.empty_linear(material, star)
    assert sol.front_speed == pytest.approx(material.v / 2, rel=1e-13)
    assert sol.rolling_amount(2.0) == pytest.approx(sol.static_amount(2.0), rel=1e-12)
    above = exact.empty_linear(material, 2 * star)
    assert above.rolling_amount(1.0) > above.static_amount(1.0)


def test_no_events_and_one_piece(sol):
    assert sol.events(100.0) == []
    assert len(sol.static_slopes(3.0)) == 1
    assert sol.static_slopes(3.0)[0][2] == pytest.approx(sol.static_slope)


def test_bad_rate():
    with pytest.raises(ValueError, match=r"LinearInflow\.v0 = -1\.0; it must be > 0"):
        exact.empty_linear(Material(), -1.0)
