"""The model options beyond the paper: validation, config, and the grid solver
against the closed forms of heapflow.beyond (derived in docs/beyond.md).

Order thresholds are the measured orders minus a margin of about 0.1 (measured
values in the comments and in docs/beyond.md); errors are printed on failure.
"""

from __future__ import annotations

import numpy as np
import pytest

import heapflow as hf
from _models_cases import MAT, R0, fitted_order, l1_errors, uniform_deposit
from heapflow import beyond, io
from heapflow.config import ConfigError, default_config_text, loads_config, to_toml
from heapflow.physics import deposit_slope, riemann_weight


# ------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"geometry": "axisymmetric"}, "feed_radius is required"),
        ({"geometry": "axisymmetric", "feed_radius": 0.0}, "feed_radius = 0.0"),
        ({"far_wall": 0.0}, "far_wall = 0.0"),
        ({"far_wall": -2.0}, "far_wall = -2.0"),
        ({"exchange": "thin"}, "gamma is required"),
        ({"velocity": "linear"}, "g is required"),
        ({"gamma": 1.0}, "only used with Model.exchange = 'thin'"),
        ({"exchange": "thinner"}, "allowed: 'thick', 'thin'"),
    ],
)
def test_bad_models_are_clear_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        hf.Model(**kw)


@pytest.mark.parametrize(
    ("model", "match"),
    [
        (hf.Model(velocity="linear", g=2.0), "grid-only"),
        (hf.Model(exchange="thin", gamma=2.0), "grid-only"),
        (hf.Model(geometry="axisymmetric", feed_radius=1.0), "grid-only"),
    ],
)
def test_exact_method_refuses_model_options(model, match):
    with pytest.raises(ValueError, match=match):
        hf.solve(hf.Problem(model=model), 1.0, method="exact")


def test_problem_rejects_non_model():
    with pytest.raises(ValueError, match=r"heapflow\.Model"):
        hf.Problem(model={"exchange": "thin"})


def test_model_config_and_json_round_trip():
    text = default_config_text("empty") + (
        '\n[model]\nexchange = "thin"\ngamma = 3.0\nvelocity = "linear"\ng = 4.0\n'
        'geometry = "axisymmetric"\nfeed_radius = 0.5\nfar_wall = 2.0\n'
    )
    cfg = loads_config(text)
    assert cfg.model == hf.Model(
        exchange="thin", gamma=3.0, velocity="linear", g=4.0,
        geometry="axisymmetric", feed_radius=0.5, far_wall=2.0,
    )  # fmt: skip
    assert loads_config(to_toml(cfg)) == cfg
    assert loads_config(to_toml(cfg, comments=True)) == cfg
    assert cfg.problem.model == cfg.model
    assert io.problem_from_json(io.problem_to_json(cfg.problem)) == cfg.problem
    # The paper's model writes no [model] table, so older files are unchanged.
    assert "[model]" not in to_toml(loads_config(default_config_text("empty")))
    with pytest.raises(ConfigError, match=r"unknown key 'bogus'.*far_wall"):
        loads_config(default_config_text("empty") + "\n[model]\nbogus = 1\n")
    with pytest.raises(ConfigError, match=r"\[model\].*gamma is required"):
        loads_config(default_config_text("empty") + '\n[model]\nexchange = "thin"\n')
    cfg = loads_config(default_config_text("empty"), ["model.far_wall=1.5"])
    assert cfg.model.far_wall == 1.5


def test_grid_rejects_a_scheme_the_model_lacks():
    p = hf.Problem(model=hf.Model(far_wall=1.0))
    with pytest.raises(ValueError, match="'characteristic'"):
        hf.solve(p, 0.5, scheme="muscl")


# ----------------------------------------------------------------- conservation
ALL = [
    hf.Model(exchange="thin", gamma=20.0),
    hf.Model(velocity="linear", g=20.0),
    hf.Model(geometry="axisymmetric", feed_radius=0.3),
    hf.Model(far_wall=0.5),
    hf.Model(
        exchange="thin", gamma=20.0, velocity="linear", g=20.0,
        geometry="axisymmetric", feed_radius=0.3, far_wall=0.8,
    ),
]  # fmt: skip


@pytest.mark.parametrize("model", ALL, ids=lambda m: repr(m)[6:40])
@pytest.mark.parametrize(
    "inflow", [hf.ConstantInflow(r0=0.1), hf.LinearInflow(v0=0.05)]
)
def test_grains_are_conserved(model, inflow):
    """Area-weighted for the cone: 2 pi int rho (h + r) d rho = poured, to 1e-10."""
    p = hf.Problem(
        material=MAT, inflow=inflow, initial=hf.CriticalPile(d=0.2), model=model
    )
    sol = hf.solve(p, 2.0, dx=0.01, n_record=101)
    d = sol.diagnostics
    rel = np.abs(d["mass_defect"]) / np.maximum(d["poured"], 1e-300)
    assert rel.max() < 1e-10, rel.max()
    assert sol.r.min() >= 0.0 and sol.h.min() >= 0.0
    if model.far_wall is not None:
        assert sol.x[0] > -model.far_wall


def test_cone_totals_are_volumes():
    a = 0.4
    p = hf.Problem(material=MAT, model=hf.Model(geometry="axisymmetric", feed_radius=a))
    sol = hf.solve(p, 1.0, dx=0.01, n_record=11)
    poured = 2.0 * np.pi * a * MAT.v * R0 * sol.t
    np.testing.assert_allclose(sol.diagnostics["poured"], poured, rtol=1e-12)


# ---------------------------------------------------------------- convergence
NS = (0.01, 0.005, 0.0025, 0.00125)
# Measured orders h / r: thick 1.00/0.98, thin 1.00/0.98, thick+linear 0.92/0.98,
# thin+linear 1.01/1.05 (dx = 0.02 ... 0.0025).
UD_MIN = {
    ("thick", "constant"): (0.9, 0.9),
    ("thin", "constant"): (0.9, 0.9),
    ("thick", "linear"): (0.8, 0.8),
    ("thin", "linear"): (0.9, 0.9),
}


@pytest.mark.parametrize(("exchange", "velocity"), sorted(UD_MIN))
def test_uniform_deposit_converges(exchange, velocity):
    """Jump front over a pile shaped for uniform deposition (docs/beyond.md, sec. 2):
    exact for thick and thin exchange, constant v and v(r) = g r / 2 (a shock)."""
    p, ex, t = uniform_deposit(exchange, velocity)
    errs = []
    for dx in NS:
        sol = hf.solve(p, t, t_eval=[t], dx=dx, n_record=11)
        errs.append(l1_errors(sol, ex, t))
    errs = np.array(errs)
    fit = [fitted_order(errs[:, k]) for k in range(2)]
    msg = f"{exchange}/{velocity}: L1(h) {errs[:, 0]}, L1(r) {errs[:, 1]}, orders {fit}"
    print(msg)
    assert fit[0] >= UD_MIN[(exchange, velocity)][0], msg
    assert fit[1] >= UD_MIN[(exchange, velocity)][1], msg


def test_cone_first_stage_converges():
    """Cone from an empty plane before t1: h as in 1D, r = [a r0 - A(rho^2-a^2)/2]/rho.
    Measured orders (area-weighted L1 of h, r; foot radius): 1.00, 1.15, 1.00."""
    a = 0.5
    ex = beyond.ConeFirstStage(material=MAT, r0=R0, feed_radius=a)
    t = 0.9 * ex.t1
    p = hf.Problem(material=MAT, model=hf.Model(geometry="axisymmetric", feed_radius=a))
    errs = []
    for dx in NS[:3]:
        sol = hf.solve(p, t, t_eval=[t], dx=dx, n_record=11)
        eh, er = l1_errors(sol, ex, t, weights=a - sol.x)
        errs.append((eh, er, abs(sol.front[-1] - float(ex.front(t)))))
    errs = np.array(errs)
    fit = [fitted_order(errs[:, k]) for k in range(3)]
    msg = f"cone: errors {errs.tolist()}, orders {fit}"
    print(msg)
    assert min(fit) >= 0.9, msg
    # The 1D first stage would end at t1 = r0 / (A v): the cone's ends sooner.
    assert ex.t1 < R0 / (deposit_slope(MAT) * MAT.v)


@pytest.mark.parametrize(("big_l", "order_min"), [(1.0, 0.85), (0.3, 0.4)])
def test_silo_converges_to_closed_form(big_l, order_min):
    """Case (i) in a silo (docs/beyond.md, sec. 4), up to t_F + 1.6 P. L = 1: the
    front arrives continuous (measured order 0.97); L = 0.3: it arrives as a jump and
    an h-step of height J/k bounces between the walls for ever, which the grid smears
    like sqrt(dx) (measured 0.5-0.65)."""
    ex = beyond.Silo(material=MAT, r0=R0, far_wall=big_l)
    t = ex.t_fill + 1.6 * ex.period
    p = hf.Problem(material=MAT, model=hf.Model(far_wall=big_l))
    errs = []
    for n in (40, 80, 160):
        sol = hf.solve(p, t, t_eval=[t], dx=big_l / n, n_record=1001)
        errs.append(l1_errors(sol, ex, t))
    errs = np.array(errs)
    fit = [fitted_order(errs[:, k]) for k in range(2)]
    msg = f"silo L = {big_l}: {errs.tolist()}, orders {fit}"
    print(msg)
    assert min(fit) >= order_min, msg


def test_silo_wall_events_exact_against_grid():
    """The step raises h(0, t) by J/k at t_F + n P (closed form) on the grid too."""
    big_l = 0.3
    ex = beyond.Silo(material=MAT, r0=R0, far_wall=big_l)
    k = riemann_weight(MAT)
    assert ex.jump == pytest.approx((R0 - deposit_slope(MAT) * big_l) / k, rel=1e-9)
    assert ex.t_wall == pytest.approx(big_l / MAT.v, rel=1e-12)
    want = ex.wall_times(3)
    p = hf.Problem(material=MAT, model=hf.Model(far_wall=big_l))
    errs = []
    for n in (40, 80, 160):
        sol = hf.solve(p, want[-1] + 0.2 * ex.period, dx=big_l / n, n_record=8001)
        tr, hw = sol.stats["record_t"], sol.stats["record_wall"]
        found = []
        for te in want:
            win = np.abs(tr - te) < 0.25 * ex.period
            # mid-line of the jump: exact branch -/+ half the jump either side
            mid = ex.wall_height(tr[win]) + np.where(tr[win] < te, 0.5, -0.5) * ex.jump
            above = np.flatnonzero(hw[win] > mid)
            found.append(tr[win][above[0]] if above.size else np.inf)
        errs.append(np.abs(np.array(found) - want))
    errs = np.array(errs)
    msg = f"wall events {want}: |grid - exact| = {errs.tolist()}"
    print(msg)
    assert np.all(errs[-1] < 0.02 * ex.period), msg
    assert errs[-1].mean() < 0.6 * errs[0].mean(), msg


def test_silo_long_time_mean_state():
    """The mean rise v r0 / L and the mean slope theta_f - v r0 / (v_u L)."""
    big_l = 1.0
    ex = beyond.Silo(material=MAT, r0=R0, far_wall=big_l)
    t_end = ex.t_fill + 6 * ex.period
    p = hf.Problem(material=MAT, model=hf.Model(far_wall=big_l))
    sol = hf.solve(p, t_end, t_eval=np.linspace(t_end - ex.period, t_end, 21),
                   dx=0.01, n_record=2001)  # fmt: skip
    slope = np.mean([np.polyfit(sol.x, h, 1)[0] for h in sol.h])
    law = MAT.theta_f - MAT.v * R0 / (MAT.v_u * big_l)
    tr, hw = sol.stats["record_t"], sol.stats["record_wall"]
    late = tr > t_end - 2 * ex.period
    rise = np.polyfit(tr[late], hw[late], 1)[0]
    msg = f"slope {slope} vs {law}; rise {rise} vs {MAT.v * R0 / big_l}"
    assert slope == pytest.approx(law, rel=0.01), msg
    assert rise == pytest.approx(MAT.v * R0 / big_l, rel=0.01), msg
    r_rise, _ = beyond.silo_rising_state(MAT, R0, big_l, sol.x)
    assert np.mean(np.abs(sol.r - r_rise)) < 0.05 * R0, msg


def test_thin_silo_approaches_log_rising_state():
    """Thin flow in a silo: r -> r0 (1 + x/L) and
    h - H(t) -> theta_f x - (v / gamma) ln(1 + x/L) (docs/beyond.md, sec. 4)."""
    big_l, gamma = 0.5, 10.0
    p = hf.Problem(
        material=MAT, model=hf.Model(exchange="thin", gamma=gamma, far_wall=big_l)
    )
    sol = hf.solve(p, 40.0, t_eval=[40.0], dx=0.005, n_record=101)
    r_ex, h_ex = beyond.silo_rising_state(MAT, R0, big_l, sol.x, gamma=gamma)
    h_rel = sol.h[-1] - sol.diagnostics["wall_height"][-1]
    mid = sol.x > -0.8 * big_l
    err_r = np.max(np.abs(sol.r[-1] - r_ex)) / R0
    err_h = np.max(np.abs(h_rel[mid] - h_ex[mid])) / (MAT.theta_f * big_l)
    assert err_r < 0.05 and err_h < 0.05, (err_r, err_h)


# ----------------------------------------------------------------- cone's law
def test_cone_foot_follows_the_cube_root_law():
    """R ~ (6 a v r0 t / theta_f)^(1/3) from conservation; fitted exponent within 1 %
    of 1/3 (measured 0.33328), and the paper's 1D law (exponent 1/2) fails."""
    a, r0 = 0.2, 0.05
    p = hf.Problem(
        material=MAT,
        inflow=hf.ConstantInflow(r0=r0),
        model=hf.Model(geometry="axisymmetric", feed_radius=a),
    )
    t_end = 4000.0
    sol = hf.solve(p, t_end, t_eval=np.geomspace(20.0, t_end, 40), dx=0.025,
                   n_record=101)  # fmt: skip
    late = sol.t >= t_end / 8
    beta = np.polyfit(np.log(sol.t[late]), np.log(sol.front[late]), 1)[0]
    assert abs(beta - 1.0 / 3.0) < 0.01 / 3.0, beta
    law = beyond.cone_radius(MAT, r0, a, sol.t[late])
    np.testing.assert_allclose(sol.front[late], law, rtol=0.01)
    one_d = a + np.sqrt(2.0 * MAT.v * r0 * sol.t[late] / MAT.theta_f)
    assert np.all(one_d > 2.5 * sol.front[late])  # the 1D law is far off
    assert abs(beta - 0.5) > 0.15


@pytest.mark.parametrize("callable_inflow", [False, True])
def test_linear_velocity_pours_exactly_what_the_problem_says(callable_inflow):
    # v(r) = g r / 2 pours g r0^2 / 2: the boundary value must be the RMS of r0 over
    # a step, not its mean (whose square is short by the variance: 2.5e-7 here).
    inflow = hf.TableInflow(t=(0.0, 1.0, 2.0), r0=(0.0, 0.2, 0.0))
    p = hf.Problem(inflow=inflow, model=hf.Model(velocity="linear", g=10.0))
    kw = {"inflow": lambda t: inflow.thickness(t)} if callable_inflow else {}
    sol = hf.solve(p, 2.0, dx=0.01, t_eval=[1.0, 2.0], **kw)
    want = p.initial_mass() + np.asarray(p.poured(sol.t))
    np.testing.assert_allclose(sol.diagnostics["total"], want, rtol=1e-12)


@pytest.mark.parametrize("n_record", [11, 3])
def test_godunov_step_does_not_depend_on_the_record_times(n_record):
    """A steep pile under v(r) = g r / 2, the inflow paused and restarted.

    The Godunov step used to be fixed for each record interval from the layer at
    its start; erosion then thickened the layer within it, and a coarse n_record
    (or, with the default 2001, a long t_end: 400 here) ended in "the rolling layer
    outgrew the step (g max(r) dt/dx = nan > 1); use a smaller cfl". Now each batch
    of steps chooses dt afresh (and is redone if erosion outgrew it): the run goes
    through, conserves grains, and agrees with the finely recorded run to within
    the scheme's error (measured L1(h) 0.010 / 0.0019 at t = 1 / 8, dx = 0.005; the
    difference between dx = 0.01 and 0.005 is 0.0073 at t = 1).
    """
    inflow = hf.TableInflow(
        t=(0.0, 1.0, 1.0001, 5.0, 5.0001), r0=(0.05, 0.05, 0.0, 0.0, 0.05)
    )
    p = hf.Problem(
        material=MAT,
        inflow=inflow,
        initial=hf.TablePile(x=(-1.0, 0.0), h=(0.0, 1.0)),
        model=hf.Model(velocity="linear", g=40.0),
    )
    te = [0.0, 1.0, 8.0]
    ref = hf.solve(p, 8.0, t_eval=te, dx=0.005)
    sol = hf.solve(p, 8.0, t_eval=te, dx=0.005, n_record=n_record)
    for s in (ref, sol):
        scale = float(np.max(s.diagnostics["total"]))
        assert np.max(np.abs(s.diagnostics["mass_defect"])) < 1e-12 * scale
        assert s.r.min() >= 0.0
    n = min(ref.x.size, sol.x.size)
    for j, tol in ((1, 0.02), (2, 0.005)):
        diff = float(np.sum(np.abs(sol.h[j, -n:] - ref.h[j, -n:])) * 0.005)
        assert diff < tol, (j, diff)


def test_work_estimate_counts_the_thin_flow_substeps():
    """Thin flow with a fast exchange: h_substeps takes up to 4096 sub-steps per
    step (gamma r0 dt/dx / 0.8), which the work estimate used to leave out, so
    max_cell_updates did not stop a run of hours (gamma = 1e5: 25 s to t = 0.2)."""
    p = hf.Problem(
        material=MAT,
        inflow=hf.ConstantInflow(r0=0.05),
        model=hf.Model(exchange="thin", gamma=1e5),
    )
    with pytest.raises(ValueError, match="4096 sub-steps each"):
        hf.solve(p, 20.0, max_cell_updates=1e10)
