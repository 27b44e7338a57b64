"""The paper's open questions, answered with the grid solver's model options.

Four comparisons from the same material and inflow (``docs/open_questions.md``):

1. thick (BRdG) against thin (BCRE) exchange, from an empty bed;
2. a constant rolling speed v against v(r) = g r / 2 (Aradian-Raphael-de Gennes),
   at a sequence of cell sizes (:func:`study_velocity_convergence`, run and
   printed by ``examples/open_questions_vr.py``);
3. the 1D pile against the cone poured at the edge of a disk;
4. the open pile against a silo closed at x = -L, with the exact solver and the
   grid.

Each ``study_*`` function returns the numbers quoted in the docs page (exponents,
layer periods, slopes, event times), computed from a run; tests/test_open_questions.py
checks the claims against closed forms or between resolutions. ``main`` runs 1, 3
and 4 and draws docs/img/oq_*.png.

Run:  python examples/open_questions.py          (full resolution, figures)
      HEAPFLOW_FAST=1 python examples/open_questions.py   (coarse, no figures)
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np

import heapflow as hf
from heapflow import beyond
from heapflow.diagnostics import foot, kinks
from heapflow.physics import layer_width
from heapflow.profiles import PiecewiseLinear

MAT = hf.Material(v=1.0, v_u=1.0, theta_f=0.5)
R0 = 0.05
GAMMA = MAT.v_u / R0  # thin flow with gamma r0 = v_u: the same rate at the inflow
G = 2.0 * MAT.v / R0  # v(r0) = g r0 / 2 = v: the same speed at the inflow
FEED = 0.2  # radius of the feeding disk [L]
WALL = 0.15  # silo width [L]: < v t1, so the front arrives as a jump
IMG = Path(__file__).resolve().parent.parent / "docs" / "img"


def fast() -> bool:
    """True when HEAPFLOW_FAST is set: coarse grids, short runs (the tests)."""
    return os.environ.get("HEAPFLOW_FAST", "") not in ("", "0")


def _run(
    model: hf.Model, t_end: float, dx: float, n: int = 80, extra=()
) -> hf.Solution:
    """Pour on an empty bed; output at n times spaced geometrically on
    [t_end / 200, t_end] (those the exponents are fitted on), plus ``extra``."""
    p = hf.Problem(material=MAT, inflow=hf.ConstantInflow(r0=R0), model=model)
    t_eval = np.union1d(np.geomspace(t_end / 200.0, t_end, n), np.asarray(extra))
    return hf.solve(
        p, t_end, t_eval=t_eval, dx=dx, n_record=min(int(t_end * 40), 4000) + 1
    )


def _at(sol: hf.Solution, keep: np.ndarray) -> hf.Solution:
    """The solution at the output times selected by the boolean mask ``keep``."""
    diag = {k: np.asarray(v)[keep] for k, v in sol.diagnostics.items()}
    return replace(
        sol,
        t=sol.t[keep],
        r=sol.r[keep],
        h=sol.h[keep],
        front=sol.front[keep],
        diagnostics=diag,
    )


def _power(t, y, tmin) -> float:
    """Exponent of y ~ t^beta fitted on t >= tmin (log-log least squares)."""
    keep = (t >= tmin) & (y > 0)
    return float(np.polyfit(np.log(t[keep]), np.log(y[keep]), 1)[0])


def _mean_slope(sol: hf.Solution, cone: bool = False) -> np.ndarray:
    """Slope of h fitted over the middle half of the pile at each time [-].

    The middle half (between 1/4 and 3/4 of the way from the wall, or the disk's
    edge, to the foot) leaves out the wall's and the foot's boundary layers.
    """
    front = _bulk_front(sol, cone)
    out = np.full(sol.t.size, np.nan)
    for j in range(sol.t.size):
        ext = front[j] - FEED if cone else -front[j]
        d = -sol.x  # distance from the wall / the disk's edge
        sel = (d > 0.25 * ext) & (d < 0.75 * ext)
        if np.count_nonzero(sel) >= 4:
            out[j] = -np.polyfit(d[sel], sol.h[j][sel], 1)[0]
    return out


TINY = 1e-9 * R0  # thinner than this counts as bare bed (the thin-flow veneer)


def _bulk_front(sol: hf.Solution, cone: bool = False) -> np.ndarray:
    """Foot of the pile where h + r first exceeds TINY [L] (radius for the cone)."""
    xf = np.array([foot(sol.x, sol.r[j] + sol.h[j], TINY) for j in range(sol.t.size)])
    return FEED - xf if cone else xf


def _layer_period(sol: hf.Solution, t_max: float = 15.0) -> float:
    """Median spacing of the corners of the recorded front on t <= t_max [L].

    For thick flow these are the layers, at -m L (Eq. e8); NaN if fewer than 3.
    """
    return _spacing(_corners(sol, 0.0, t_max))


def _corners(
    sol: hf.Solution, t_min: float = 0.0, t_max: float = 15.0
) -> list[tuple[float, float]]:
    """Corners (t [T], x [L]) of the recorded front on t_min <= t <= t_max.

    :func:`heapflow.diagnostics.kinks` with a window of 1/40 of the samples and
    rel_tol = 0.05: the detector that finds the thick-flow layers.
    """
    tr, fr = sol.stats["record_t"], sol.stats["record_front"]
    keep = (tr >= t_min) & (tr <= t_max)
    tr, fr = tr[keep], fr[keep]
    return kinks(tr, fr, rel_tol=0.05, window=max(4, tr.size // 40))


def _speedups(sol: hf.Solution, corners: list[tuple[float, float]]) -> float:
    """Fraction of the corners at which the front speeds up [-] (NaN if none).

    The speeds are least-squares lines through the recorded front over 0.4 T on
    each side of the corner. At the thick-flow layers the front slows down at
    every corner (0); an undulation speeds up at about half of them.
    """
    if not corners:
        return float("nan")
    tr, fr = sol.stats["record_t"], sol.stats["record_front"]
    ups = 0
    for tc, _ in corners:
        before = (tr > tc - 0.4) & (tr < tc)
        after = (tr > tc) & (tr < tc + 0.4)
        s_before = abs(np.polyfit(tr[before], fr[before], 1)[0])
        s_after = abs(np.polyfit(tr[after], fr[after], 1)[0])
        ups += s_after > s_before
    return ups / len(corners)


def _spacing(corners: list[tuple[float, float]], axis: int = 1) -> float:
    """Median spacing of the corners in x (axis 1) or t (axis 0); NaN if < 3."""
    c = np.array([c[axis] for c in corners])
    return float(np.median(np.abs(np.diff(c)))) if c.size >= 3 else float("nan")


def _undulation(sol: hf.Solution, t_min: float = 4.0, t_max: float = 15.0) -> float:
    """Root-mean-square wobble of the recorded front on [t_min, t_max] [L].

    The front is averaged over 0.5 T (which removes the grid's cell-by-cell
    advance) and compared with a cubic in sqrt(t) fitted to it.
    """
    tr, fr = sol.stats["record_t"], sol.stats["record_front"]
    keep = (tr >= t_min) & (tr <= t_max)
    tr, fr = tr[keep], fr[keep]
    m = max(1, int(np.rint(0.5 / (tr[1] - tr[0]))))
    tr = np.convolve(tr, np.ones(m) / m, mode="valid")
    fr = np.convolve(fr, np.ones(m) / m, mode="valid")
    fit = np.polyval(np.polyfit(np.sqrt(tr), fr, 3), np.sqrt(tr))
    return float(np.sqrt(np.mean((fr - fit) ** 2)))


def _summary(sol: hf.Solution, cone: bool = False) -> dict[str, float]:
    t = sol.t
    late = t[-1] / 8.0
    front = _bulk_front(sol, cone)
    extent = front if cone else -front  # the foot's radius R for the cone
    deficit = MAT.theta_f - _mean_slope(sol, cone)
    md = np.abs(sol.diagnostics["mass_defect"]) / np.maximum(
        sol.diagnostics["poured"], 1e-300
    )
    return {
        "front_exponent": _power(t, extent, late),
        "veneer_speed": float(-np.diff(sol.front[-2:])[0] / np.diff(t[-2:])[0])
        * (-1.0 if cone else 1.0),
        "slope_exponent": _power(t, np.abs(deficit), late),
        "final_slope": float(_mean_slope(sol, cone)[-1]),
        "layer_period": _layer_period(sol),
        "mass_defect": float(md.max()),
    }


def study_exchange() -> dict[str, dict[str, float]]:
    """Thick against thin flow from the same empty start."""
    t_end, dx = (60.0, 0.01) if fast() else (200.0, 0.005)
    out = {}
    for name, model in (
        ("thick", hf.Model()),
        ("thin", hf.Model(exchange="thin", gamma=GAMMA)),
    ):
        out[name] = _summary(_run(model, t_end, dx))
    out["thick"]["layer_width"] = layer_width(MAT, R0)
    return out


def thin_runs() -> tuple[tuple[float, float], ...]:
    """(t_end [T], dx [L]) of the thin-flow transient study (coarse in fast mode)."""
    if fast():
        return ((60.0, 0.02), (60.0, 0.01), (200.0, 0.02))
    return ((60.0, 0.01), (60.0, 0.0025), (200.0, 0.01), (600.0, 0.01))


def study_thin_transient() -> list[dict[str, float]]:
    """Thin flow at several t_end and dx: its exponents are transients.

    One row per (t_end, dx) of :func:`thin_runs`: the :func:`_summary` numbers and
    ``late_front_exponent``, beta fitted over the last factor of 2 in time only.
    """
    out = []
    for t_end, dx in thin_runs():
        sol = _run(hf.Model(exchange="thin", gamma=GAMMA), t_end, dx)
        row = _summary(sol)
        row.update(
            t_end=t_end,
            dx=dx,
            late_front_exponent=_power(sol.t, -_bulk_front(sol), t_end / 2.0),
        )
        out.append(row)
    return out


def rolling_mass(sol: hf.Solution, j: int = -1) -> float:
    """Grains rolling at output time j: the integral of r over x [L^2]."""
    return float(np.sum(sol.r[j]) * (sol.x[1] - sol.x[0]))


def _l1_between(coarse: hf.Solution, fine: hf.Solution, j: int = -1) -> float:
    """L1 distance of h at output j between two runs, fine = coarse dx / 2, divided by
    the pile's grains int h dx [-]. The fine cells 2i, 2i+1 nest in coarse cell i
    (cell i is [-(i + 1) dx, -i dx] from the wall), so the fine h is averaged onto
    the coarse cells exactly; cells one run lacks count as bare bed."""
    dxc = coarse.x[1] - coarse.x[0]
    hc = coarse.h[j][::-1]  # from the wall outwards
    hf_ = fine.h[j][::-1]
    m = min(hc.size, hf_.size // 2)
    hf_avg = 0.5 * (hf_[0 : 2 * m : 2] + hf_[1 : 2 * m : 2])
    rest = abs(np.sum(hc[m:])) * dxc + abs(np.sum(hf_[2 * m :])) * dxc / 2.0
    diff = float(np.sum(np.abs(hc[:m] - hf_avg)) * dxc + rest)
    return diff / float(np.sum(hc) * dxc)


def vr_dxs() -> tuple[float, ...]:
    """Cell sizes of the v(r) convergence study [L] (coarse ones in fast mode)."""
    if fast():
        return (0.02, 0.01, 0.005)
    return (0.01, 0.005, 0.0025, 0.00125, 0.000625)


#: Start of the late window of the v(r) study [T], where its front goes stop-and-go.
LATE = 20.0


def study_velocity_convergence(
    dxs: tuple[float, ...] | None = None, t_end: float = 60.0, report=None
) -> dict[str, list]:
    """v(r) = g r / 2 (and constant v for reference) at a sequence of halving dx.

    For each dx, a row with: ``wall_height`` h(0, t_end), ``rolling_mass`` at
    t_end, the :func:`_summary` numbers (beta, alpha, the slope at t_end, ...),
    the front's corners on t <= 15 (``early_corners``, their median spacing
    ``layer_period``) and on [LATE, t_end] (``late_corners``, ``late_spacing`` in x,
    ``late_interval`` in t), the fraction ``early_speedups`` of the early corners
    where the front speeds up, the front's ``undulation`` on [4, 15], the rolling
    mass's min, max and time mean on [t_end / 2, t_end] (``rolling_min``, ...), and
    from the second dx on ``l1_to_previous``, the L1 distance of h(t_end) to the
    run before it relative to the pile; and the series ``record_t``,
    ``record_front`` (the recorded front) and ``rolling_t``, ``rolling`` (the rolling
    mass on [t_end / 2, t_end]). ``report(key, row)`` is called after each run.

    Returns
    -------
    dict
        ``"dx"``, and ``"linear"`` and ``"constant"``: lists of rows, one per dx.
    """
    dxs = vr_dxs() if dxs is None else tuple(dxs)
    models = {"linear": hf.Model(velocity="linear", g=G), "constant": hf.Model()}
    out: dict[str, list] = {"dx": list(dxs), "linear": [], "constant": []}
    late_t = np.linspace(t_end / 2.0, t_end, 121)
    for key, model in models.items():
        prev = None
        for dx in dxs:
            sol = _run(model, t_end, dx, extra=late_t)
            fits = _at(sol, np.isin(sol.t, np.geomspace(t_end / 200.0, t_end, 80)))
            late = _at(sol, sol.t >= t_end / 2.0)
            rolling = np.array([rolling_mass(late, j) for j in range(late.t.size)])
            early, late_c = _corners(sol, 0.0, 15.0), _corners(sol, LATE, t_end)
            row = _summary(fits)
            row.update(
                dx=dx,
                wall_height=float(sol.diagnostics["wall_height"][-1]),
                rolling_mass=rolling_mass(sol),
                rolling_min=float(rolling.min()),
                rolling_max=float(rolling.max()),
                rolling_mean=float(np.trapezoid(rolling, late.t) / np.ptp(late.t)),
                early_corners=[x for _, x in early],
                early_speedups=_speedups(sol, early),
                late_corners=[x for _, x in late_c],
                late_spacing=_spacing(late_c),
                late_interval=_spacing(late_c, axis=0),
                undulation=_undulation(sol),
                l1_to_previous=float("nan") if prev is None else _l1_between(prev, sol),
                cpu_time=float(sol.stats["cpu_time"]),
                record_t=sol.stats["record_t"],
                record_front=sol.stats["record_front"],
                rolling_t=late.t,
                rolling=rolling,
            )
            out[key].append(row)
            if report is not None:
                report(key, row)
            prev = sol
    return out


def study_geometry() -> dict[str, float]:
    """The 1D pile against the cone: front law and slope relaxation."""
    t_end, dx = (4000.0, 0.025) if fast() else (8000.0, 0.01)
    cone = _run(hf.Model(geometry="axisymmetric", feed_radius=FEED), t_end, dx)
    s = _summary(cone, cone=True)
    t = cone.t
    s["radius_end"] = float(cone.front[-1])
    s["radius_law"] = float(beyond.cone_radius(MAT, R0, FEED, t[-1])[0])
    s["radius_1d_law"] = FEED + float(np.sqrt(2.0 * MAT.v * R0 * t[-1] / MAT.theta_f))
    s["t"] = t
    s["radius"] = cone.front
    s["solution"] = cone
    return s


def lsq_slope(h: PiecewiseLinear, big_l: float) -> float:
    """Least-squares slope h_x of a piecewise-linear h over [-L, 0] [-].

    12 / L^3 int (x + L/2) h dx, exact (Simpson's rule on each linear piece, whose
    integrand is quadratic), so a step in h counts at its true position.
    """
    x, y = h.x, h.y
    a, b, ya, yb = x[:-1], x[1:], y[:-1], y[1:]
    keep = (b > a) & (b > -big_l) & (a < 0.0)
    a, b, ya, yb = a[keep], b[keep], ya[keep], yb[keep]
    if np.any(a < -big_l) or np.any(b > 0.0):
        raise ValueError(f"lsq_slope: h has nodes outside [-{big_l}, 0]")
    m, ym = 0.5 * (a + b), 0.5 * (ya + yb)
    c = 0.5 * big_l
    f = (a + c) * ya + 4.0 * (m + c) * ym + (b + c) * yb
    return float(12.0 * np.sum((b - a) / 6.0 * f) / big_l**3)


def period_mean(f, t0: float, period: float, n: int) -> float:
    """(1 / P) int_{t0}^{t0 + P} f(t) dt by Romberg's first step: the trapezoid sums
    on n and n / 2 intervals, extrapolated (f is evaluated at n + 1 times)."""
    ts = np.linspace(t0, t0 + period, n + 1)
    y = np.array([f(t) for t in ts])
    fine = np.trapezoid(y, ts)
    coarse = np.trapezoid(y[::2], ts[::2])
    return float((4.0 * fine - coarse) / 3.0 / period)


def _sawtooth_ratio(t, hw, ex: beyond.Silo, n: int) -> float:
    """Peak-to-peak of the wall height in period n (between its n-th and
    (n + 1)-th rise, t_F + (n - 1) P ... t_F + n P) after removing the mean rise,
    divided by the closed form's in the same period [-]: 1 without damping."""
    lo, hi = ex.t_fill + (n - 1) * ex.period, ex.t_fill + n * ex.period
    inside = (t > lo + 1e-9) & (t < hi - 1e-9)
    rise = MAT.v * R0 / WALL
    grid = np.ptp(hw[inside] - rise * t[inside])
    law = np.ptp(ex.wall_height(t[inside]) - rise * t[inside])
    return float(grid / law)


def silo_ns() -> tuple[int, ...]:
    """Cells across the silo, N = L / dx, of the grid runs (coarse in fast mode)."""
    return (100, 200) if fast() else (100, 400, 1600)


def study_silo() -> dict:
    """Open pile against a silo of width L = WALL: the wall's sawtooth, the mean
    rise and the mean slope, from the exact solver and from the grid.

    The means are over one whole period P at late times, [t0, t0 + P]: the rise
    (h(0, t0 + P) - h(0, t0)) / P and the period mean of the least-squares slope
    of h over the silo (that of the period-averaged profile). ``grid`` holds one
    dict per N of :func:`silo_ns`.
    """
    ex = beyond.Silo(material=MAT, r0=R0, far_wall=WALL)
    big_p = ex.period
    n_per = 4 if fast() else 8
    t_end = ex.t_fill + (n_per + 0.5) * big_p
    t0 = t_end - 1.3 * big_p  # a period away from the walls' jumps at both ends
    k = MAT.v_u / (MAT.v + MAT.v_u)
    p = hf.Problem(
        material=MAT, inflow=hf.ConstantInflow(r0=R0), model=hf.Model(far_wall=WALL)
    )
    exact = hf.solve(p, t_end, method="exact")

    def h_exact(t: float) -> PiecewiseLinear:
        return exact.sol(t)[1]

    def wall_exact(t: float) -> float:
        return float(h_exact(t)(0.0))

    n_q = 1000 if fast() else 4000
    ts = np.linspace(ex.t_fill + 1e-6, t_end - big_p, 200)
    delay = [wall_exact(t + big_p) - wall_exact(t) - R0 / k for t in ts]
    tf = np.linspace(t_end - 2.0 * big_p, t_end, 4001)
    # Points and times off the rational lattice where the step sits at round times.
    xs = -WALL * ((np.arange(1, 60) * 0.6180339887498949) % 1.0)
    tp = t0 + (t_end - t0) * ((np.arange(1, 40) * 0.7548776662466927) % 1.0)
    out = {
        "t_wall": ex.t_wall,
        "t_fill": ex.t_fill,
        "period": big_p,
        "jump": ex.jump,
        "rise_rate_law": MAT.v * R0 / WALL,
        "mean_slope_law": MAT.theta_f - MAT.v * R0 / (MAT.v_u * WALL),
        "rise_rate_closed_form": float(
            (ex.wall_height(t0 + big_p) - ex.wall_height(t0)) / big_p
        ),
        "rise_rate": (wall_exact(t0 + big_p) - wall_exact(t0)) / big_p,
        "mean_slope": period_mean(
            lambda t: lsq_slope(h_exact(t), WALL), t0, big_p, n_q
        ),
        "delay_error": float(np.max(np.abs(delay))),
        # A least-squares line through the closed form's sawtooth over the last two
        # periods: biased by the sawtooth's shape, not a mean rise.
        "rise_fit_closed_form": float(np.polyfit(tf, ex.wall_height(tf), 1)[0]),
        "exact_vs_closed_form": float(
            max(np.max(np.abs(h_exact(t)(xs) - ex.h(xs, t))) for t in tp)
        ),
        "grid": [],
    }
    for n_cells in silo_ns():
        te = np.linspace(t0, t0 + big_p, 401)
        sol = hf.solve(p, t_end, t_eval=te, dx=WALL / n_cells, n_record=4001)
        inside = sol.x > -WALL
        slopes = np.array(
            [np.polyfit(sol.x[inside], sol.h[j][inside], 1)[0] for j in range(te.size)]
        )
        hw0 = sol.diagnostics["wall_height"]
        tr, hw = sol.stats["record_t"], sol.stats["record_wall"]
        fine = np.trapezoid(slopes, te)
        coarse = np.trapezoid(slopes[::2], te[::2])
        out["grid"].append(
            {
                "n_cells": n_cells,
                "rise_rate": float((hw0[-1] - hw0[0]) / big_p),
                "mean_slope": float((4.0 * fine - coarse) / 3.0 / big_p),
                "sawtooth_ratio": _sawtooth_ratio(tr, hw, ex, n_per),
                "wall_error": float(np.max(np.abs(hw - ex.wall_height(tr)))),
                "t_rec": tr,
                "wall_rec": hw,
                "wall_exact": ex.wall_height(tr),
            }
        )
    return out


def _figures(res: dict) -> None:  # pragma: no cover - drawn by main only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    IMG.mkdir(parents=True, exist_ok=True)
    geo, silo = res["geometry"], res["silo"]

    fig, ax = plt.subplots(figsize=(5.5, 4))
    t = geo["t"]
    ax.loglog(t, geo["radius"] - FEED, "k-", label="cone, grid: R - a")
    ax.loglog(t, beyond.cone_radius(MAT, R0, FEED, t) - FEED, "C1--",
              label=r"cone at $\theta_f$ holding $2\pi a v r_0 t$")  # fmt: skip
    ax.loglog(t, np.sqrt(2 * MAT.v * R0 * t / MAT.theta_f), "C0:",
              label=r"1D law $\sqrt{2 v r_0 t/\theta_f}$")  # fmt: skip
    ax.set(xlabel="t [T]", ylabel="extent of the pile [L]",
           title=f"cone: R ~ t^{geo['front_exponent']:.4f}")  # fmt: skip
    ax.legend()
    fig.tight_layout()
    fig.savefig(IMG / "oq_cone_front.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    grid = next(g for g in silo["grid"] if g["n_cells"] == 400)
    ax.plot(grid["t_rec"], grid["wall_rec"], "k-", lw=1, label="grid, dx = L/400")
    ax.plot(grid["t_rec"], grid["wall_exact"], "C1--", lw=1, label="closed form")
    title = f"silo L = {WALL}: sawtooth of period P = {silo['period']:.2f}"
    ax.set(xlabel="t [T]", ylabel="h(0, t) [L]", title=title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(IMG / "oq_silo_wall.png", dpi=120)
    plt.close(fig)

    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for ax, (name, sol) in zip(axs, res["profiles"].items(), strict=True):
        for j in (len(sol.t) // 3, 2 * len(sol.t) // 3, len(sol.t) - 1):
            ax.plot(sol.x, sol.h[j], lw=1, label=f"t = {sol.t[j]:.0f}")
        ax.set(title=name, xlabel="x [L]")
        ax.legend()
    axs[0].set_ylabel("h [L]")
    fig.tight_layout()
    fig.savefig(IMG / "oq_profiles.png", dpi=120)
    plt.close(fig)


def main() -> dict:
    """Run the studies of sections 1, 3 and 4 (the thin-flow transients unless fast);
    print their numbers; draw the figures unless fast. Section 2's convergence
    study: ``examples/open_questions_vr.py``."""
    res = {
        "exchange": study_exchange(),
        "geometry": study_geometry(),
        "silo": study_silo(),
    }
    for key, val in res.items():
        shown = {k: v for k, v in val.items() if isinstance(v, float | dict)}
        print(key, shown)
        for row in val.get("grid", []):
            print(
                "   ", {k: v for k, v in row.items() if not isinstance(v, np.ndarray)}
            )
    if not fast():  # the tests run study_thin_transient themselves
        res["thin_transient"] = {
            f"t_end = {r['t_end']:g}, dx = {r['dx']:g}": r
            for r in study_thin_transient()
        }
        print("thin_transient", res["thin_transient"])
        t_end = 200.0
        res["profiles"] = {
            "thick, constant v": _run(hf.Model(), t_end, 0.005, n=6),
            "thin, v(r) = g r / 2": _run(
                hf.Model(exchange="thin", gamma=GAMMA, velocity="linear", g=G),
                t_end,
                0.005,
                n=6,
            ),
        }
        _figures(res)
    return res


if __name__ == "__main__":
    main()
