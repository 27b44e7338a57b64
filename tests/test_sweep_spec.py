"""Sweep files: parsing, expansion, and the one-line errors before anything runs."""

from __future__ import annotations

import time

import pytest

import heapflow as hf
from _sweep_helpers import BASE, sweep_text
from heapflow.cli import main
from heapflow.config import loads_config, to_toml
from heapflow.sweeps import SweepError, load_sweep, make_spec
from heapflow.sweeps.spec import config_hash


def _write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ----------------------------------------------------------------- expansion


def test_product_order_paths_and_hashes(tmp_path):
    path = _write(
        tmp_path,
        sweep_text('"material.v_u" = [0.5, 1.0, 2.0]\ninflow.r0 = [0.05, 0.1]'),
    )
    spec = load_sweep(path)
    assert spec.fields == ("material.v_u", "inflow.r0")
    assert spec.cartesian and spec.shape == (3, 2) and len(spec) == 6
    pairs = [(r.config.material.v_u, r.config.inflow.r0) for r in spec.runs_resolved]
    assert pairs == [(a, b) for a in (0.5, 1.0, 2.0) for b in (0.05, 0.1)]
    for run in spec.runs_resolved:
        # The record key is the hash of the canonical resolved config.
        assert loads_config(run.toml) == run.config
        assert run.hash == config_hash(to_toml(run.config))
    assert len({r.hash for r in spec.runs_resolved}) == 6


def test_zip_and_explicit_runs():
    spec = make_spec(
        BASE,
        {"material.v_u": [1.0, 2.0], "inflow.r0": [0.05, 0.1]},
        mode="zip",
        runs=[{"material.theta_f": 0.4}, {"material": {"theta_f": 0.6}}],
    )
    got = [
        (r.config.material.theta_f, r.config.material.v_u, r.config.inflow.r0)
        for r in spec.runs_resolved
    ]
    assert got == [(0.4, 1.0, 0.05), (0.4, 2.0, 0.1), (0.6, 1.0, 0.05), (0.6, 2.0, 0.1)]
    assert not spec.cartesian
    assert spec.fields == ("material.v_u", "inflow.r0", "material.theta_f")


def test_problem_as_base_and_kind_change():
    spec = make_spec(
        hf.Problem(),
        {"solver.method": ["exact"], "inflow.kind": ["linear"], "inflow.v0": [0.2]},
        runs=[{"inflow.kind": "linear"}],
    )
    (run,) = spec.runs_resolved
    assert run.config.inflow == hf.LinearInflow(v0=0.2)
    assert run.config.solver.method == "exact"


def test_metric_options_resolved_and_columns():
    spec = make_spec(
        BASE,
        {"inflow.r0": [0.1]},
        ["layer_period", {"name": "front_at", "times": [1.0, 2.5]}, ("event_time", {})],
    )
    cols = [c for m in spec.metrics for c in m.columns()]
    assert cols[:3] == ["layer_period", "front_at(t=1.0)", "front_at(t=2.5)"]
    assert cols[3:] == [f"event_time(k={k})" for k in range(1, 9)]


# --------------------------------------------------------------- bad sweeps

BAD = {
    "unknown field": (
        '"material.vu" = [1.0]',
        "['\"]?material\\.vu['\"]?.*valid fields: .*material\\.v_u",
    ),
    "unknown table": ('"grains.size" = [1.0]', "unknown field 'grains.size'"),
    "empty list": ('"material.v_u" = []', "material.v_u = \\[\\]: the list of values"),
    "type mismatch": (
        '"material.v_u" = [1.0, "fast"]',
        "material.v_u\\[1\\] = 'fast' must be a number",
    ),
    "not a list": ('"inflow.r0" = 0.1', "inflow.r0 = 0.1 must be a list"),
    "invalid value": ('"material.v_u" = [1.0, -2.0]', "run 1 .*v_u.*must be > 0"),
    "duplicate": ('"inflow.r0" = [0.1, 0.1]', "runs 0 and 1 have the same"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_sweep_file_one_line_exit_2_no_output(tmp_path, capsys, case):
    vary, pattern = BAD[case]
    path = _write(tmp_path, sweep_text(vary))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("heapflow: error: s.toml: "), err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    import re

    assert re.search(pattern, err), err
    assert not out.exists()


@pytest.mark.parametrize(
    ("metrics", "pattern"),
    [
        ('["layer_width"]', "unknown metric 'layer_width'; valid metrics: front"),
        ('[{ name = "front_at" }]', "front_at needs the option 'times'"),
        ('[{ name = "front_at", times = [9.0] }]', "reaches 9.0 but run 0"),
        ('[{ name = "event_time", n = 2, k = 1 }]', "has no option 'k'"),
    ],
)
def test_bad_metrics(tmp_path, capsys, metrics, pattern):
    path = _write(tmp_path, sweep_text('"inflow.r0" = [0.1]', metrics=metrics))
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert pattern in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


def test_bad_sweep_table(tmp_path, capsys):
    path = _write(tmp_path, sweep_text('"inflow.r0" = [0.1]', extra="modes = 'zip'"))
    assert main(["sweep", str(path)]) == 2
    assert "[sweep] unknown key 'modes'; valid keys: vary" in capsys.readouterr().err
    plain = _write(tmp_path, "[material]\n", "plain.toml")
    assert main(["sweep", str(plain)]) == 2
    assert "missing table [sweep]" in capsys.readouterr().err


def test_unreachable_scheduler_names_the_address(tmp_path, capsys):
    path = _write(tmp_path, sweep_text('"inflow.r0" = [0.1, 0.2]'))
    out = tmp_path / "out"
    t0 = time.perf_counter()
    code = main(
        ["sweep", str(path), "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)]
    )
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert code == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:1" in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()
    assert elapsed < 15.0  # a short connect timeout, not distributed's 30 s


def test_bad_scheduler_and_workers(tmp_path, capsys):
    path = _write(tmp_path, sweep_text('"inflow.r0" = [0.1]'))
    assert main(["sweep", str(path), "--scheduler", "http://x:1"]) == 2
    assert "expected tcp://host:port" in capsys.readouterr().err
    assert main(["sweep", str(path), "--workers", "0"]) == 2
    assert "--workers 0" in capsys.readouterr().err


def test_api_errors_are_sweep_errors():
    with pytest.raises(SweepError, match=r"unknown field 'material\.vu'"):
        make_spec(BASE, {"material.vu": [1.0]})
    with pytest.raises(SweepError, match="nothing to vary"):
        make_spec(BASE, {})
    with pytest.raises(SweepError, match="needs equal lengths"):
        make_spec(BASE, {"inflow.r0": [0.1, 0.2], "material.v": [1.0]}, mode="zip")
    with pytest.raises(SweepError, match="keep_fields = true needs an output"):
        hf.sweep(BASE, {"inflow.r0": [0.1]}, keep_fields=True, workers=1)
