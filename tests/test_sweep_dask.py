"""Sweeps on a real Dask LocalCluster over loopback with two worker processes."""

from __future__ import annotations

import collections
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

distributed = pytest.importorskip("distributed")

from _sweep_helpers import (  # noqa: E402
    BASE,
    METRICS,
    VARY_24,
    KillOnce,
    KillSoonAfter,
    metric_columns,
    sweep_text,
)
from heapflow.sweeps import sweep  # noqa: E402


def _same_numbers(a: pd.DataFrame, b: pd.DataFrame) -> None:
    cols = metric_columns(a)
    assert len(cols) >= 10, cols
    assert list(a["hash"]) == list(b["hash"])
    for c in cols:
        np.testing.assert_array_equal(a[c].to_numpy(), b[c].to_numpy(), err_msg=c)


@pytest.fixture(scope="module")
def serial_24(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return sweep(BASE, VARY_24, METRICS, out=out, workers=1).table


def test_local_cluster_gives_the_serial_numbers(tmp_path, serial_24):
    res = sweep(BASE, VARY_24, METRICS, out=tmp_path / "o", workers=2)
    assert res.computed == 24 and res.complete and res.failed == 0
    _same_numbers(serial_24, res.table)
    pids = {w.split(":")[-1] for w in res.table["worker"]}
    assert len(pids) == 2 and str(os.getpid()) not in pids  # two worker processes


@pytest.mark.parametrize("delay", [0.0, 0.01, 0.05])
def test_a_worker_killed_just_after_a_run_still_gives_all_24_results(
    tmp_path, serial_24, delay
):
    """The run finishes and its worker dies before the client has fetched the
    result: the scheduler recomputes it elsewhere, and the sweep must wait for that
    rather than count the run as lost (CI once saw a run reported lost so)."""
    marker = tmp_path / "killed.pid"
    res = sweep(
        BASE,
        VARY_24,
        [*METRICS, KillSoonAfter(marker, v_u_min=3.0, delay=delay)],
        out=tmp_path / "o",
        workers=2,
    )
    assert marker.exists()
    bad = res.table[res.table["status"] != "ok"]
    msg = bad[[c for c in ("run", "status", "error") if c in bad]].to_string()
    assert res.complete and res.computed == 24 and bad.empty, msg
    assert len(list((tmp_path / "o" / "runs").glob("*.json"))) == 24


def test_a_killed_worker_still_gives_all_24_results_once(tmp_path, serial_24):
    marker = tmp_path / "killed.pid"
    seen = collections.Counter()
    res = sweep(
        BASE,
        VARY_24,
        [*METRICS, KillOnce(marker, v_u_min=3.0)],
        out=tmp_path / "o",
        workers=2,
        on_result=lambda run, record: seen.update([run.hash]),
    )
    killed = int(marker.read_text())  # the kill did happen, in a worker
    assert killed != os.getpid()
    bad = res.table[res.table["status"] != "ok"]
    msg = bad[[c for c in ("run", "status", "error") if c in bad]].to_string()
    assert res.complete and res.computed == 24 and bad.empty, msg
    assert sorted(seen) == sorted(res.table["hash"]) and set(seen.values()) == {1}
    assert len(list((tmp_path / "o" / "runs").glob("*.json"))) == 24
    # The killed worker died on its first run with v_u >= 3: every such run was
    # recorded by another worker process.
    late = res.table[res.table["material.v_u"] >= 3.0]
    assert str(killed) not in {w.split(":")[-1] for w in late["worker"]}
    _same_numbers(serial_24, res.table)


def test_existing_scheduler_interrupt_then_resume(tmp_path, serial_24):
    from distributed import LocalCluster

    out = tmp_path / "o"
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        done = []

        def stop_after_8(run, record):
            done.append(run.hash)
            if len(done) == 8:
                raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            sweep(
                BASE,
                VARY_24,
                METRICS,
                out=out,
                scheduler=address,
                on_result=stop_after_8,
            )
        partial = pd.read_parquet(out / "results.parquet")
        assert (partial["status"] == "ok").sum() == 8
        assert (partial["status"] == "missing").sum() == 16
        res = sweep(BASE, VARY_24, METRICS, out=out, scheduler=address)
        assert res.reused == 8 and res.computed == 16 and res.complete
        assert set(res.table["hash"][res.table["hash"].isin(done)]) == set(done)
        _same_numbers(serial_24, res.table)


def test_ctrl_c_stops_cleanly_and_keeps_what_was_done(tmp_path):
    # Grid runs of ~0.3 s, so that Ctrl-C arrives mid-sweep.
    text = (
        sweep_text(
            '"material.v_u" = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5]\n'
            '"inflow.r0" = [0.05, 0.1, 0.15, 0.2, 0.25]'
        )
        .replace('method = "exact"', 'method = "grid"')
        .replace("t_end = 4.0", "t_end = 20.0")
    )
    path = tmp_path / "grid.toml"
    path.write_text(text)
    out = tmp_path / "o"
    code = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "from heapflow.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    args = [sys.executable, "-c", code, "sweep", str(path), "--workers", "2"]
    proc = subprocess.Popen(
        [*args, "--out", str(out), "--no-progress"],
        start_new_session=True,  # its own process group, like a terminal's job
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        runs = out / "runs"
        if runs.is_dir() and len(list(runs.glob("*.json"))) >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert "interrupted" in stderr and "run the same sweep again to resume" in stderr
    table = pd.read_parquet(out / "results.parquet")
    n_ok = int((table["status"] == "ok").sum())
    assert 3 <= n_ok < 40 and n_ok == len(list((out / "runs").glob("*.json")))
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".")]
