"""Shared set-up of the sweep tests: a base sweep document and user metrics that
count their calls or kill their own worker process (picklable: module-level
classes, so Dask workers import them by reference)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np

BASE = {
    "material": {"v": 1.0, "v_u": 1.0 / 0.3, "theta_f": 0.5},
    "inflow": {"kind": "constant", "r0": 0.1},
    "initial": {"kind": "empty"},
    "solver": {"method": "exact"},
    "output": {"t_end": 6.0, "n_eval": 121},
}

# 6 x 4 = 24 runs, exact method: milliseconds each.
VARY_24 = {
    "material.v_u": [0.5, 1.0, 1.5, 2.0, 3.0, 4.0],
    "inflow.r0": [0.05, 0.1, 0.15, 0.2],
}

METRICS = [
    # The exact front is piecewise linear: a narrow corner fit resolves every layer.
    {"name": "layer_period", "window": 4},
    "slope_exponent",
    "mass_defect",
    "wall_height",
    {"name": "front_at", "times": [1.0, 3.0, 6.0]},
    {"name": "event_time", "n": 4},
    "n_events",
]


def metric_columns(table) -> list[str]:
    """The columns that must agree between two sweeps (cpu time excepted)."""
    skip = {"cpu_time", "kill_once", "count_calls"}
    start = list(table.columns).index("inflow.r0") + 1
    stop = list(table.columns).index("status")
    return [c for c in table.columns[start:stop] if c not in skip]


def sweep_text(vary_lines: str, metrics: str = '["layer_period"]', extra: str = ""):
    """A sweep file: the base config as TOML, then a [sweep] table."""
    return (
        "[material]\nv = 1.0\nv_u = 3.3333333333333335\ntheta_f = 0.5\n\n"
        '[inflow]\nkind = "constant"\nr0 = 0.1\n\n'
        '[initial]\nkind = "empty"\n\n'
        '[solver]\nmethod = "exact"\n\n'
        "[output]\nt_end = 4.0\nn_eval = 81\n\n"
        f"[sweep]\nmetrics = {metrics}\n{extra}\n"
        f"[sweep.vary]\n{vary_lines}\n"
    )


class CountCalls:
    """A metric that appends one line per call to a file: counts computed runs."""

    __name__ = "count_calls"

    def __init__(self, path: Path):
        self.path = str(path)

    def __call__(self, solution) -> float:
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(
                f"{solution.problem.material.v_u!r} {solution.problem.inflow.r0!r}\n"
            )
        return 0.0

    def count(self) -> int:
        if not os.path.exists(self.path):
            return 0
        with open(self.path, encoding="utf-8") as fh:
            return len(fh.read().splitlines())


def _claim(marker: str) -> bool:
    """Create ``marker`` atomically with this process's pid; False if it exists."""
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return False
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
    return True


class KillOnce:
    """A metric that kills its own worker process (SIGKILL) the first time it runs
    on a run with v_u >= v_u_min; the marker file, created atomically, holds the pid
    of the killed worker and keeps it from happening twice."""

    __name__ = "kill_once"

    def __init__(self, marker: Path, v_u_min: float):
        self.marker = str(marker)
        self.v_u_min = v_u_min

    def __call__(self, solution) -> float:
        if solution.problem.material.v_u >= self.v_u_min:
            if not _claim(self.marker):
                return 0.0
            os.kill(os.getpid(), signal.SIGKILL)
        return float(np.float64(1.0))


class KillSoonAfter:
    """A metric that, the first time it runs on a run with v_u >= v_u_min, has its
    worker process SIGKILLed ``delay`` seconds later, from a thread: the run itself
    finishes, and its result may still sit on the dying worker, unfetched (the
    scheduler then computes it again elsewhere). The marker holds the pid."""

    __name__ = "kill_soon_after"

    def __init__(self, marker: Path, v_u_min: float, delay: float):
        self.marker = str(marker)
        self.v_u_min = v_u_min
        self.delay = delay

    def __call__(self, solution) -> float:
        import threading
        import time

        if solution.problem.material.v_u >= self.v_u_min:
            if not _claim(self.marker):
                return 0.0

            def kill():
                time.sleep(self.delay)
                os.kill(os.getpid(), signal.SIGKILL)

            threading.Thread(target=kill, daemon=True).start()
        return float(np.float64(1.0))
