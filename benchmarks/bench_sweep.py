"""Sweep benchmark: parallel efficiency on 2 workers, and the per-run overhead.

1. Parallel efficiency: a 200-run sweep of grid runs sized to ~1 s each, run on
   the serial path (1 worker) and on a LocalCluster of 2 worker processes;
   efficiency = T_1 / (2 T_2), wall times including the cluster start.
2. Per-run overhead for tiny runs (exact solver, ~1 ms each): the sweep's wall
   time per run minus the mean time of the run itself (``elapsed`` of each row,
   measured around solve + metrics on the worker), serially and on 2 workers.

Usage: ``python benchmarks/bench_sweep.py [--runs 200] [--t-end 25]``. Prints a
Markdown table; the figures go into benchmarks/RESULTS.md, section "Sweeps".
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time

import numpy as np

import heapflow as hf

BASE = {
    "material": {"v": 1.0, "v_u": 1.0 / 0.3, "theta_f": 0.5},
    "inflow": {"kind": "constant", "r0": 0.1},
    "initial": {"kind": "empty"},
    "solver": {"method": "grid"},
    "output": {"t_end": 25.0, "n_eval": 201},
}


def timed_sweep(base, vary, workers, metrics=("layer_period", "cpu_time")):
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = hf.sweep(base, vary, list(metrics), out=out, workers=workers)
        wall = time.perf_counter() - t0
    assert res.complete and res.failed == 0, res.summary()
    return wall, res.table


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--t-end", type=float, default=25.0)
    args = parser.parse_args(argv)
    n = args.runs
    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"{len(os.sched_getaffinity(0))} cores, Python {platform.python_version()}, "
        f"heapflow {hf.__version__}"
    )

    # Warm the numba cache once, so neither timing pays for compilation.
    hf.solve(hf.Problem(), 0.5)

    rows = []
    base = dict(BASE, output={"t_end": args.t_end, "n_eval": 201})
    vary = {"material.v_u": list(np.linspace(3.0, 3.6, n))}
    load = [os.getloadavg()[0]]
    t1, tab1 = timed_sweep(base, vary, workers=1)
    load.append(os.getloadavg()[0])
    t2, tab2 = timed_sweep(base, vary, workers=2)
    load.append(os.getloadavg()[0])
    # Same code, same numbers: a mismatch means the source changed in between.
    np.testing.assert_array_equal(tab1["layer_period"], tab2["layer_period"])
    run_1 = float(tab1["elapsed"].mean())
    run_2 = float(tab2["elapsed"].mean())
    # Occupancy: the fraction of the 2 workers' wall time spent inside runs; the
    # rest is Dask's overhead (cluster start, scheduling, transfers). It does not
    # depend on how fast each run is, so it is robust to other jobs on the host.
    busy = float(tab2["elapsed"].sum()) / (2 * t2)
    rows.append(
        f"| {n} grid runs | {run_1:.2f} / {run_2:.2f} | {t1:.1f} | {t2:.1f} | "
        f"{t1 / t2:.2f} | {t1 / (2 * t2):.0%} | {busy:.0%} | "
        + " / ".join(f"{x:.1f}" for x in load)
        + " |"
    )

    tiny = dict(BASE, solver={"method": "exact"}, output={"t_end": 1.0, "n_eval": 11})
    vary_tiny = {"material.v_u": list(np.linspace(1.0, 4.0, n))}
    over = []
    for workers in (1, 2):
        wall, tab = timed_sweep(tiny, vary_tiny, workers, metrics=("front",))
        per_run = wall / n
        work = float(tab["elapsed"].mean())
        over.append(
            f"| {workers} | {n} | {work * 1e3:.2f} | {wall:.2f} | "
            f"{per_run * 1e3:.2f} | {(per_run * workers - work) * 1e3:.2f} |"
        )

    print()
    print(
        "| sweep | mean run [s] (1 w / 2 w) | T_1 [s] | T_2 [s] | speed-up | "
        "efficiency | occupancy (2 w) | load avg (start / mid / end) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print()
    print(
        "| workers | runs | mean run [ms] | sweep wall [s] | wall per run [ms] | "
        "overhead per run x workers [ms] |"
    )
    print("|---|---|---|---|---|---|")
    print("\n".join(over))


if __name__ == "__main__":
    main()
