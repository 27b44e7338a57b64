"""The paper's open questions, answered with the grid solver's model options.

Four comparisons from the same material and inflow (``docs/open_questions.md``):

1. thick (BRdG) against thin (BCRE) exchange, from an empty bed;
2. a constant rolling speed v against v(r) = g r / 2 (Aradian-Raphael-de Gennes);
3. the 1D pile against the cone poured at the edge of a disk;
4. the open pile against a silo closed at x = -L.

Each ``study_*`` function returns the numbers quoted in the docs page (exponents,
layer periods, slopes, event times), computed from a run; tests/test_open_questions.py
checks every claim against them. ``main`` also draws docs/img/oq_*.png.

Run:  python examples/open_questions.py          (full resolution, figures)
      HEAPFLOW_FAST=1 python examples/open_questions.py   (coarse, no figures)
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

import heapflow as hf
from heapflow import beyond
from heapflow.diagnostics import foot, kinks
from heapflow.physics import layer_width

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


def _run(model: hf.Model, t_end: float, dx: float, n: int = 80) -> hf.Solution:
    p = hf.Problem(material=MAT, inflow=hf.ConstantInflow(r0=R0), model=model)
    t_eval = np.geomspace(t_end / 200.0, t_end, n)
    return hf.solve(
        p, t_end, t_eval=t_eval, dx=dx, n_record=min(int(t_end * 40), 4000) + 1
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
    tr, fr = sol.stats["record_t"], sol.stats["record_front"]
    keep = tr <= t_max
    tr, fr = tr[keep], fr[keep]
    xs = np.array(
        [x for _, x in kinks(tr, fr, rel_tol=0.05, window=max(4, tr.size // 40))]
    )
    return float(np.median(np.abs(np.diff(xs)))) if xs.size >= 3 else float("nan")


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


def study_velocity() -> dict[str, dict[str, float]]:
    """Constant v against v(r) = g r / 2 from the same empty start."""
    t_end, dx = (60.0, 0.01) if fast() else (200.0, 0.005)
    return {
        "constant": _summary(_run(hf.Model(), t_end, dx)),
        "linear": _summary(_run(hf.Model(velocity="linear", g=G), t_end, dx)),
    }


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


def study_silo() -> dict[str, float]:
    """Open pile against a silo of width L = WALL: the wall's sawtooth, the slope."""
    ex = beyond.Silo(material=MAT, r0=R0, far_wall=WALL)
    n_per = 4 if fast() else 8
    t_end = ex.t_fill + (n_per + 0.5) * ex.period
    dx = WALL / (100 if fast() else 400)
    p = hf.Problem(
        material=MAT, inflow=hf.ConstantInflow(r0=R0), model=hf.Model(far_wall=WALL)
    )
    sol = hf.solve(p, t_end, t_eval=np.linspace(0, t_end, 201), dx=dx, n_record=4001)
    tr, hw = sol.stats["record_t"], sol.stats["record_wall"]
    late = tr > t_end - 2.0 * ex.period
    rise = float(np.polyfit(tr[late], hw[late], 1)[0])
    # Mean slope over the last two periods, from the stored profiles.
    keep = sol.t > t_end - 2.0 * ex.period
    slopes = [np.polyfit(sol.x, sol.h[j], 1)[0] for j in np.flatnonzero(keep)]
    return {
        "t_wall": ex.t_wall,
        "t_fill": ex.t_fill,
        "period": ex.period,
        "jump": ex.jump,
        "rise_rate": rise,
        "rise_rate_law": MAT.v * R0 / WALL,
        "mean_slope": float(np.mean(slopes)),
        "mean_slope_law": MAT.theta_f - MAT.v * R0 / (MAT.v_u * WALL),
        "wall_error": float(np.max(np.abs(hw - ex.wall_height(tr)))),
        "t_rec": tr,
        "wall_rec": hw,
        "wall_exact": ex.wall_height(tr),
        "solution": sol,
    }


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
    ax.plot(silo["t_rec"], silo["wall_rec"], "k-", lw=1, label="grid, dx = L/400")
    ax.plot(silo["t_rec"], silo["wall_exact"], "C1--", lw=1, label="closed form")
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
    """Run the four studies; print their numbers; draw the figures unless fast."""
    res = {
        "exchange": study_exchange(),
        "velocity": study_velocity(),
        "geometry": study_geometry(),
        "silo": study_silo(),
    }
    for key, val in res.items():
        shown = {k: v for k, v in val.items() if isinstance(v, float | dict)}
        print(key, shown)
    if not fast():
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
