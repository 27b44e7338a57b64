"""The exact event-driven solver in a silo (Model(far_wall=L)): against the closed form
of heapflow.beyond.Silo, against the grid, and on random piles."""

from __future__ import annotations

import numpy as np
import pytest

import heapflow as hf
from exact_checks import assert_pde_holds, grid_l1_h_against
from heapflow import EventKind, beyond
from heapflow.tracking import run_exact
from test_tracking import Dense, _harsh_problem, _run_checked, _total

R0 = 0.1


@pytest.mark.parametrize("v_u", [0.5, 1.0, 1 / 0.3])
@pytest.mark.parametrize("big_l", [0.3, 1.0, 2.0])
def test_silo_reproduces_the_closed_form(v_u, big_l):
    """r and h everywhere, the arrival at the far wall (t_L) and the step's returns
    to the pouring wall (t_F + n P), through four periods, to 1e-10. L = 0.3 (and
    v_u <= v): the front arrives as a jump, and the h step J/k bounces for ever."""
    material = hf.Material(v=1.0, v_u=v_u, theta_f=0.5)
    closed = beyond.Silo(material=material, r0=R0, far_wall=big_l)
    t_end = closed.t_fill + 4 * closed.period
    prob = hf.Problem(material=material, model=hf.Model(far_wall=big_l))
    run = run_exact(prob, t_end)
    xs = np.linspace(-big_l, 0.0, 1001)
    for t in np.linspace(0.01, t_end, 60):
        r, h = run.state(float(t))
        np.testing.assert_allclose(r(xs), closed.r(xs, t), rtol=0, atol=1e-10 * R0)
        np.testing.assert_allclose(h(xs), closed.h(xs, t), rtol=0, atol=1e-10 * R0)
        assert _total(run, t) == pytest.approx(float(prob.poured(t)), rel=1e-12)
        assert run.front(float(t)) >= -big_l
    arrivals = [e.t for e in run.events if e.kind is EventKind.FRONT_REACHES_FAR_WALL]
    assert arrivals == [pytest.approx(closed.t_wall, rel=1e-10)]
    if closed.jump > 1e-9:
        at_wall = [e.t for e in run.events if e.kind is EventKind.BREAK_REACHES_WALL]
        for t_n in closed.wall_times(4):
            assert min(abs(np.asarray(at_wall) - t_n)) <= 1e-10 * t_n
        # The wall height jumps by J/k there.
        for t_n in closed.wall_times(3):
            _, before = run.state(float(t_n) - 1e-9)
            _, after = run.state(float(t_n) + 1e-9)
            assert after(0.0) - before(0.0) == pytest.approx(closed.jump, rel=1e-6)


def test_silo_exact_and_grid_agree():
    """The grid converges to the exact silo at first order (L = 1, continuous
    arrival, t = t_F + 1.6 P); an h step (L = 0.3) is smeared like sqrt(dx)."""
    material = hf.Material()
    for big_l, order_min in ((1.0, 0.85), (0.3, 0.4)):
        closed = beyond.Silo(material=material, r0=R0, far_wall=big_l)
        t = closed.t_fill + 1.6 * closed.period
        prob = hf.Problem(material=material, model=hf.Model(far_wall=big_l))
        h_exact = run_exact(prob, t).state(t)[1]
        dxs = tuple(big_l / n for n in (40, 80, 160))
        errs, order = grid_l1_h_against(h_exact, prob, t, dxs, x_min=-big_l)
        print(f"silo L = {big_l}: L1(h) {errs}, order {order:.2f}")
        assert order >= order_min, errs


def test_silo_over_a_pile_with_a_pause():
    """A pile inside the silo, pouring that stops and restarts: grains conserved,
    the PDE holds, nothing passes the far wall."""
    pile = hf.TablePile(x=(-1.5, -0.8, 0.0), h=(0.0, 0.25, 0.45))
    inflow = hf.TableInflow(t=(0.0, 3.0, 3.5, 5.0), r0=(0.1, 0.1, 0.0, 0.1))
    prob = hf.Problem(inflow=inflow, initial=pile, model=hf.Model(far_wall=2.0))
    run = run_exact(prob, 9.0)
    assert EventKind.FRONT_REACHES_FAR_WALL in [e.kind for e in run.events]
    for t in np.linspace(0.0, 9.0, 46):
        r, h = run.state(float(t))
        assert r.x[0] >= -2.0 and h.x[0] >= -2.0
        assert np.all(r.y >= 0.0)
        assert _total(run, t) == pytest.approx(
            prob.initial_mass() + float(prob.poured(t)), rel=1e-12
        )
    assert_pde_holds(Dense(run), prob.material, 9.0, n=300, seed=8, delta=1e-7)


def test_random_silos():
    """Harsh random piles and inflows in silos from just past the pile's foot to 3
    further: grains conserved, r >= 0, and the refusals are named ones."""
    rng = np.random.default_rng(5)
    ran, refused = 0, []
    for _ in range(150):
        base = _harsh_problem(rng)
        extra = float(rng.choice([0.0, 0.3, 1.0, 3.0]))
        big_l = -base.initial_profile()[0][0] + extra
        prob = hf.Problem(
            material=base.material,
            inflow=base.inflow,
            initial=base.initial,
            model=hf.Model(far_wall=big_l),
        )
        ran += _run_checked(prob, 10.0, refused) is not None
    print(f"{ran} of 150 ran; refused: {sorted(set(e[:60] for e in refused))}")
    assert ran >= 142, refused  # measured 147 (the 300-case family of the docs: 297)


def test_pile_beyond_the_far_wall_is_refused():
    with pytest.raises(ValueError, match=r"beyond the far wall at x = -2\.0"):
        hf.Problem(
            initial=hf.TablePile(x=(-3.0, 0.0), h=(0.0, 1.0)),
            model=hf.Model(far_wall=2.0),
        )


def test_a_cliff_climbs_from_the_far_wall():
    """A jump reaches a far wall that the layer cannot fill (q_x < k theta_f there):
    the step climbs at v_u with static grains below it, h jumping by r/k at its foot,
    reaches the pouring wall, and the layer restarts there."""
    material = hf.Material(v_u=1 / 0.3)
    k = material.v_u / (material.v + material.v_u)
    prob = hf.Problem(
        material=material,
        inflow=hf.ConstantInflow(r0=0.18),
        initial=hf.TablePile(x=(-1.0, -0.7, 0.0), h=(0.0, 0.165, 0.6)),
        model=hf.Model(far_wall=1.0),
    )
    t_end = 3.0
    run = run_exact(prob, t_end)
    kinds = [e.kind for e in run.events]
    assert EventKind.FRONT_REACHES_FAR_WALL in kinds
    assert EventKind.ROLLING_OPENS in kinds  # the restart after the cliff
    t = 1.1  # the front arrived at t = 1.0
    x_c = -1.0 + material.v_u * (t - 1.0)
    r, h = run.state(t)
    eps = 1e-9
    assert abs(r(x_c - eps)) <= 1e-12 and r(x_c + eps) > 0.0
    step = h(x_c - eps) - h(x_c + eps)
    assert step == pytest.approx(r(x_c + eps) / k, rel=1e-6)
    for tt in np.linspace(0.0, t_end, 61):
        assert _total(run, tt) == pytest.approx(
            prob.initial_mass() + float(prob.poured(tt)), rel=1e-12
        )
    assert_pde_holds(Dense(run), material, t_end, n=300, seed=9, delta=1e-7)
    # The grid converges to it (measured L1(h) 1.3e-3, 7.0e-4, 4.0e-4).
    errs, order = grid_l1_h_against(
        run.state(t_end)[1], prob, t_end, (0.01, 0.005, 0.0025), x_min=-1.0
    )
    assert order >= 0.7, errs
