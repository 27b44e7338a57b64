"""Convergence in dx of the v(r) = g r / 2 pile (docs/open_questions.md, section 2).

Runs :func:`open_questions.study_velocity_convergence` (v(r) with g = 2 v / r0, and
constant v for reference, t_end = 60) at halving cell sizes and prints two Markdown
tables, one row per run as it finishes:

1. h(0, t_end), the rolling mass at t_end and its min / max / time mean on
   [t_end / 2, t_end], beta, alpha, the slope at t_end, and the L1 distance of
   h(t_end) to the previous dx relative to the pile;
2. the front's corners: on t <= 15 (count, median spacing) with the front's
   undulation there, and on [20, t_end] (count, median spacing in x and t, where).

Run:  python examples/open_questions_vr.py          (dx = 0.01 ... 0.000625)
      python examples/open_questions_vr.py --fast   (dx = 0.02, 0.01, 0.005)
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

CONVERGENCE = (
    "| model | dx | h(0, 60) | rolling mass at 60 | rolling mass on [30, 60]: "
    "min / max / mean | beta | alpha | slope at 60 | L1(h(60)) to previous dx |\n"
    "|---|---|---|---|---|---|---|---|---|"
)
CORNERS = (
    "| model | dx | corners on t <= 15 | median spacing | of which the front "
    "speeds up | undulation on [4, 15] | corners on [20, 60] | median spacing in x "
    "| in t | where |\n"
    "|---|---|---|---|---|---|---|---|---|---|"
)


#: How the tables name the two models of the study.
LABELS = {"linear": "v(r)", "constant": "constant v"}


def _l1(value: float) -> str:
    return "-" if value != value else f"{value:.2e}"  # NaN: the first dx


def convergence_row(key: str, row: dict) -> str:
    """Row of table 1."""
    return (
        f"| {LABELS[key]} | {row['dx']:g} | {row['wall_height']:.4f} "
        f"| {row['rolling_mass']:.4f} | {row['rolling_min']:.4f} / "
        f"{row['rolling_max']:.4f} / {row['rolling_mean']:.4f} "
        f"| {row['front_exponent']:.4f} | {row['slope_exponent']:.2f} "
        f"| {row['final_slope']:.6f} | {_l1(row['l1_to_previous'])} |"
    )


def corners_row(key: str, row: dict) -> str:
    """Row of table 2."""
    where = ", ".join(f"{x:.3f}" for x in row["late_corners"])
    return (
        f"| {LABELS[key]} | {row['dx']:g} | {len(row['early_corners'])} "
        f"| {row['layer_period']:.3f} | {row['early_speedups']:.2f} "
        f"| {row['undulation']:.2e} "
        f"| {len(row['late_corners'])} | {row['late_spacing']:.4f} "
        f"| {row['late_interval']:.2f} | {where} |"
    )


def main(argv: list[str] | None = None) -> dict:
    """Run the study (coarse with --fast) and print its tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="coarse dx (the tests)")
    args = ap.parse_args(argv)
    if args.fast:
        os.environ["HEAPFLOW_FAST"] = "1"
    import open_questions as oq

    rows = []

    def report(key, row):
        rows.append((key, row))
        print(convergence_row(key, row), flush=True)

    print(CONVERGENCE, flush=True)
    res = oq.study_velocity_convergence(report=report)
    print("\n" + CORNERS)
    for key, row in rows:
        print(corners_row(key, row))
    if not args.fast:
        figure(res)
    return res


def figure(res: dict) -> Path:  # pragma: no cover - drawn by the full run only
    """docs/img/oq_vr_convergence.png: the v(r) front (less 0.43 sqrt(t)) and the
    rolling mass at each dx, constant v at the finest for reference."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out = Path(__file__).resolve().parent.parent / "docs" / "img"
    out.mkdir(parents=True, exist_ok=True)
    fig, axs = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    rows = [("linear", r) for r in res["linear"]] + [("constant", res["constant"][-1])]
    for key, row in rows:
        ls = "k:" if key == "constant" else "-"
        label = f"{'v(r)' if key == 'linear' else 'constant v'}, dx = {row['dx']:g}"
        t = row["record_t"]
        axs[0].plot(t, row["record_front"] + 0.43 * np.sqrt(t), ls, lw=0.8, label=label)
        axs[1].plot(row["rolling_t"], row["rolling"], ls, lw=0.8, label=label)
    axs[0].set(ylabel="x_f + 0.43 sqrt(t) [L]", title="front, less its sqrt(t) trend")
    axs[1].set(xlabel="t [T]", ylabel="rolling mass [L^2]", xlim=(0, 60))
    axs[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path = out / "oq_vr_convergence.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
