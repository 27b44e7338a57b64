"""Sweeps on the serial path: metrics against direct solves and the closed form,
failing runs recorded, resume computes only what is missing, the files written."""

from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import heapflow as hf
from _sweep_helpers import BASE, METRICS, VARY_24, CountCalls, sweep_text
from heapflow import diagnostics, exact
from heapflow.cli import main
from heapflow.config import from_dict, loads_config
from heapflow.sweeps import execute, sweep


def test_metrics_equal_direct_diagnostics_and_closed_form(tmp_path):
    vary = {"material.v_u": [1.0, 3.0], "inflow.r0": [0.05, 0.1]}
    res = sweep(BASE, vary, METRICS, out=tmp_path / "o", workers=1)
    assert list(res.table.columns[:3]) == ["run", "material.v_u", "inflow.r0"]
    assert (res.table["status"] == "ok").all() and res.computed == 4
    for _, row in res.table.iterrows():
        cfg = loads_config(row["config"])
        assert (cfg.material.v_u, cfg.inflow.r0) == (
            row["material.v_u"],
            row["inflow.r0"],
        )
        times = [1.0, 3.0, 6.0]
        te = np.unique(np.concatenate((cfg.output.t_eval(), times)))
        sol = hf.solve(cfg.problem, cfg.output.t_end, method="exact", t_eval=te)
        assert row["layer_period"] == diagnostics.layer_period(sol, window=4)
        assert row["mass_defect"] == np.max(np.abs(diagnostics.mass_defect(sol)))
        assert row["wall_height"] == diagnostics.wall_height(sol)[-1]
        for t in times:
            assert row[f"front_at(t={t!r})"] == sol.front[np.searchsorted(te, t)]
        ev = sorted(e.t for e in sol.events)
        assert [row[f"event_time(k={k})"] for k in (1, 2, 3)] == ev[:3]
        assert row["n_events"] == len(sol.events)
        # Eq. (e8): the layer width (v + v_u) r0 / (v_u theta_f).
        width = exact.empty_constant(cfg.material, cfg.inflow.r0).layer_width
        assert row["layer_period"] == pytest.approx(width, rel=1e-9)
        # Eq. (e13): 1 - theta_h / theta_f ~ t^(-1/2).
        assert row["slope_exponent"] == pytest.approx(0.5, abs=0.1)


def test_failing_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    # A pile that starts with a vertical step is one the exact solver refuses.
    base = dict(BASE, initial={"kind": "table", "x": [-1.0, 0.0], "h": [0.0, 0.3]})
    vary = {
        "initial.h": [[0.0, 0.3], [0.3, 0.3], [0.0, 0.5]],
        "material.theta_f": [0.4, 0.5],
    }
    res = sweep(base, vary, ["layer_period", "front"], out=tmp_path / "o", workers=1)
    t = res.table
    stopped = t["initial.h"].map(lambda h: h[0] > 0.0)
    assert (t.loc[stopped, "status"] == "failed").all() and stopped.sum() == 2
    assert (t.loc[~stopped, "status"] == "ok").all()
    assert t.loc[stopped, "error"].str.contains("ValueError: method='exact'").all()
    assert t.loc[stopped, "front"].isna().all()
    assert t.loc[~stopped, "front"].notna().all()
    assert res.failed == 2 and res.missing == 0 and res.computed == 6
    # The failure is a record: a rerun does not redo it unless asked to.
    again = sweep(base, vary, ["layer_period", "front"], out=tmp_path / "o", workers=1)
    assert again.computed == 0 and again.reused == 6 and again.failed == 2
    retry = sweep(
        base,
        vary,
        ["layer_period", "front"],
        out=tmp_path / "o",
        workers=1,
        retry_failed=True,
    )
    assert retry.computed == 2


def test_a_raising_metric_fails_its_run_only(tmp_path):
    def broken(solution):
        raise RuntimeError("boom")

    res = sweep(BASE, {"inflow.r0": [0.1]}, ["layer_period", broken], workers=1)
    row = res.table.iloc[0]
    assert (
        row["status"] == "failed"
        and "metric 'broken': RuntimeError: boom" in row["error"]
    )
    assert np.isfinite(row["layer_period"]) and np.isnan(row["broken"])


def test_interrupted_sweep_resumes_computing_only_the_missing(tmp_path):
    counter = CountCalls(tmp_path / "calls.txt")
    out = tmp_path / "o"
    metrics = ["layer_period", counter]

    def stop_after_10(run, record):
        if counter.count() == 10:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(BASE, VARY_24, metrics, out=out, workers=1, on_result=stop_after_10)
    assert len(list((out / "runs").glob("*.json"))) == 10
    partial = pd.read_parquet(out / "results.parquet")
    assert (partial["status"] == "ok").sum() == 10
    assert (partial["status"] == "missing").sum() == 14
    res = sweep(BASE, VARY_24, metrics, out=out, workers=1)
    assert counter.count() == 24  # 10 before the interrupt, 14 after it
    assert res.computed == 14 and res.reused == 10 and res.complete
    full = sweep(BASE, VARY_24, metrics, out=tmp_path / "fresh", workers=1)
    cols = ["layer_period", "hash", "inflow.r0", "material.v_u"]
    pd.testing.assert_frame_equal(res.table[cols], full.table[cols])
    # Asking for another metric recomputes (the records lack it).
    more = sweep(BASE, VARY_24, [*metrics, "front"], out=out, workers=1)
    assert more.computed == 24


def test_cut_off_write_leaves_no_record(tmp_path, monkeypatch):
    out = tmp_path / "o"
    real = execute.os.replace
    calls = {"n": 0}

    def flaky(src, dst):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError("disk full")
        return real(src, dst)

    monkeypatch.setattr(execute.os, "replace", flaky)
    with pytest.raises(OSError, match="disk full"):
        sweep(BASE, {"inflow.r0": [0.05, 0.1, 0.15, 0.2]}, out=out, workers=1)
    monkeypatch.undo()
    files = sorted(p.name for p in (out / "runs").iterdir())
    assert len(files) == 2 and all(not f.startswith(".") for f in files)
    for f in files:
        json.loads((out / "runs" / f).read_text())
    res = sweep(BASE, {"inflow.r0": [0.05, 0.1, 0.15, 0.2]}, out=out, workers=1)
    assert res.computed == 2 and res.reused == 2


def test_files_dataset_and_fields(tmp_path):
    vary = {"material.v_u": [1.0, 2.0, 3.0], "inflow.r0": [0.05, 0.1]}
    metrics = ["layer_period", {"name": "front_at", "times": [2.0, 4.0]}]
    out = tmp_path / "o"
    res = sweep(BASE, vary, metrics, out=out, workers=1, keep_fields=True, csv=True)
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 6 and table["hash"].is_unique
    assert set(table["version"]) == {hf.__version__}
    csv = pd.read_csv(out / "results.csv")
    np.testing.assert_array_equal(csv["layer_period"], table["layer_period"])
    ds = xr.open_dataset(out / "results.nc")
    assert ds["layer_period"].dims == ("material.v_u", "inflow.r0")
    assert ds["front_at"].dims == ("material.v_u", "inflow.r0", "front_at.t")
    assert ds["layer_period"].attrs["units"] == "1"  # the model's length unit
    for _, row in table.iterrows():
        cell = ds.sel(
            {"material.v_u": row["material.v_u"], "inflow.r0": row["inflow.r0"]}
        )
        assert float(cell["layer_period"]) == row["layer_period"]
        assert (
            float(cell["front_at"].sel({"front_at.t": 4.0})) == row["front_at(t=4.0)"]
        )
        assert str(cell["hash"].values) == row["hash"]
    assert loads_config(res.dataset.attrs["base_config"]) == from_dict(BASE)
    sol = res.fields(5)
    cfg = loads_config(table["config"].iloc[5])
    assert sol.problem == cfg.problem
    assert sol.front[np.searchsorted(sol.t, 4.0)] == table["front_at(t=4.0)"].iloc[5]
    assert len(list((out / "fields").glob("*.nc"))) == 6


def test_cli_serial_sweep_then_resume(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(
        sweep_text('"material.v_u" = [1.0, 2.0]\n"inflow.r0" = [0.05, 0.1]')
    )
    out = tmp_path / "o"
    args = ["sweep", str(path), "--workers", "1", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    assert "4 runs: 4 computed, 0 reused" in capsys.readouterr().out
    assert (out / "sweep.toml").read_text() == path.read_text()
    assert main([*args, "--csv"]) == 0
    assert "4 runs: 0 computed, 4 reused" in capsys.readouterr().out
    assert (out / "results.csv").exists()


def test_without_dask_the_serial_path_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(execute, "dask_available", lambda: False)
    vary = {"inflow.r0": [0.05, 0.1]}
    res = sweep(BASE, vary, ["layer_period"], workers=2, progress=True)
    assert "dask.distributed is not installed; running serially" in (
        capsys.readouterr().err
    )
    assert {w.split(":")[-1] for w in res.table["worker"]} == {str(os.getpid())}
    ref = sweep(BASE, vary, ["layer_period"], workers=1)
    np.testing.assert_array_equal(res.table["layer_period"], ref.table["layer_period"])
    with pytest.raises(execute.SweepError, match=r"dask\.distributed is not installed"):
        sweep(BASE, vary, scheduler="tcp://127.0.0.1:8786")
