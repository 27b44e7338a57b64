"""Checks shared by the closed-form tests: PDE residual, continuity, conservation."""

from __future__ import annotations

import numpy as np


def pde_residuals(sol, material, t_max, n=4000, seed=0, delta=1e-6):
    """Residuals of Eq. (e1) at random points of the pile, by central differences.

    A closed form is linear in every region, so central differences are exact up to
    round-off wherever the whole stencil lies in one region. Points whose stencil
    straddles a break line (a non-zero second difference) are left out and counted.

    Returns (res_r, res_h, res_static, skipped): residuals of the r and h equations
    where grains roll, h_t where they do not, and the fraction of points left out.
    """
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.02 * t_max, t_max, n)
    xf = sol.front(t)
    x = xf + (0.0 - xf) * rng.uniform(0.001, 0.999, n)
    dt = delta * t_max
    dx = delta * max(float(np.max(-xf)), 1e-12)

    def f(field, ddx, ddt):
        return field(np.minimum(x + ddx, 0.0), t + ddt)

    out = {}
    for name in ("r", "h"):
        field = getattr(sol, name)
        c = f(field, 0, 0)
        xp, xm = f(field, dx, 0), f(field, -dx, 0)
        tp, tm = f(field, 0, dt), f(field, 0, -dt)
        scale = np.max(np.abs(c)) + 1e-300
        linear = (
            (np.abs(xp - 2 * c + xm) < 1e-9 * scale)
            & (np.abs(tp - 2 * c + tm) < 1e-9 * scale)
            & (np.abs(f(field, dx, dt) - xp - tp + c) < 1e-9 * scale)
        )
        out[name] = (c, (xp - xm) / (2 * dx), (tp - tm) / (2 * dt), linear)
    r, r_x, r_t, lin_r = out["r"]
    _, h_x, h_t, lin_h = out["h"]
    ok = lin_r & lin_h & (x + dx < 0.0)
    rolling = ok & (r > 0) & (np.abs(r) > 1e-9)
    static = ok & (r == 0)
    v, v_u, th = material.v, material.v_u, material.theta_f
    res_r = (r_t - v * r_x - v_u * (h_x - th))[rolling]  # Eq. (e1), first line
    res_h = (h_t + v_u * (h_x - th))[rolling]  # Eq. (e1), second line
    res_static = h_t[static]
    return res_r, res_h, res_static, 1.0 - ok.mean()


def assert_pde_holds(sol, material, t_max, **kw):
    res_r, res_h, res_static, skipped = pde_residuals(sol, material, t_max, **kw)
    scale = material.v_u * material.theta_f
    assert res_r.size > 30, "too few rolling points sampled"
    assert skipped < 0.15, f"{skipped:.1%} of the points straddle a break"
    assert np.max(np.abs(res_r)) < 1e-6 * scale, np.max(np.abs(res_r))
    assert np.max(np.abs(res_h)) < 1e-6 * scale, np.max(np.abs(res_h))
    if res_static.size:
        assert np.max(np.abs(res_static)) < 1e-6 * scale
    return res_r.size, res_static.size


def jumps(profile):
    """Positions where the profile has a jump (a repeated node)."""
    x = profile.x
    return x[1:][np.diff(x) == 0]


def assert_conserved(sol, times, initial_mass=0.0, rtol=1e-12):
    worst = 0.0
    for t in times:
        r, h = sol.profiles(t)
        total = r.integral() + h.integral()
        expected = float(sol.poured(t)) + initial_mass
        worst = max(worst, abs(total - expected) / expected)
    assert worst < rtol, (
        f"grain conservation, Eq. (e2001): worst relative defect {worst:.3e}"
    )


def grid_l1_h_against(h_exact, problem, t_end, dxs, x_min=-np.inf):
    """L1 errors of the grid's h at t_end against an exact profile, one per dx, and
    their fitted order. The exact profile is cell-averaged exactly (from x_min, a
    far wall, on)."""
    import heapflow as hf

    errors = []
    for dx in dxs:
        sol = hf.solve(problem, t_end, t_eval=[t_end], dx=dx)
        edges = np.concatenate((sol.x - 0.5 * dx, [0.0]))
        lo = max(edges[0], x_min)
        cum = np.array([h_exact.integral(lo, e) for e in edges])
        errors.append(float(np.abs(sol.h[-1] - np.diff(cum) / dx).sum() * dx))
    order = float(np.polyfit(np.log2(dxs), np.log2(errors), 1)[0])
    return errors, order
