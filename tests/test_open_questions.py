"""The claims of docs/open_questions.md, measured by examples/open_questions.py.

The script runs in fast mode (HEAPFLOW_FAST=1: coarse grids, shorter runs, no
figures); every number quoted in the page is checked here at that resolution.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "examples" / "open_questions.py"


@pytest.fixture(scope="module")
def oq(monkeypatch_module):
    spec = importlib.util.spec_from_file_location("open_questions", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.fast()
    return mod


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    mp.setenv("HEAPFLOW_FAST", "1")
    yield mp
    mp.undo()


@pytest.fixture(scope="module")
def exchange(oq):
    return oq.study_exchange()


def test_thick_layers_thin_does_not(exchange):
    thick, thin = exchange["thick"], exchange["thin"]
    # Thick flow lays layers of width L = (v + v_u) r0 / (v_u theta_f) (Eq. e8).
    assert thick["layer_period"] == pytest.approx(thick["layer_width"], rel=0.05)
    # Thin flow: no corners on the front trajectory at all.
    assert np.isnan(thin["layer_period"])


def test_front_and_slope_laws_thick_vs_thin(exchange):
    thick, thin = exchange["thick"], exchange["thin"]
    assert thick["front_exponent"] == pytest.approx(0.5, abs=0.01)
    assert thick["slope_exponent"] == pytest.approx(-0.5, abs=0.05)
    # Thin flow: the jump at the front decays like exp(-gamma theta_f t) and never
    # vanishes; a veneer of rolling grains runs on at v ...
    assert thin["veneer_speed"] == pytest.approx(1.0, rel=0.01)
    assert thick["veneer_speed"] < 0.05
    # ... while the bulk of the pile spreads more slowly than sqrt(t) and stays
    # gentler than the thick pile at the same time.
    assert thin["front_exponent"] < 0.4
    assert thin["final_slope"] < thick["final_slope"] - 0.05
    for s in (thick, thin):
        assert s["mass_defect"] < 1e-10


def test_velocity_law(oq):
    res = oq.study_velocity()
    const, lin = res["constant"], res["linear"]
    # v(r) = g r / 2: the front law is still the square root of conservation ...
    assert lin["front_exponent"] == pytest.approx(0.5, abs=0.02)
    # ... but the slope relaxes much faster and layering survives.
    assert lin["slope_exponent"] < const["slope_exponent"] - 0.5
    assert abs(lin["final_slope"] - 0.5) < abs(const["final_slope"] - 0.5) / 5
    assert np.isfinite(lin["layer_period"])


def test_cone_against_1d(oq):
    geo = oq.study_geometry()
    assert geo["front_exponent"] == pytest.approx(1.0 / 3.0, rel=0.01)
    assert geo["radius_end"] == pytest.approx(geo["radius_law"], rel=0.01)
    assert geo["radius_1d_law"] > 3.0 * geo["radius_end"]
    # The slope deficit decays like t^(-2/3) (1/R^2), not t^(-1/2).
    assert geo["slope_exponent"] == pytest.approx(-2.0 / 3.0, abs=0.05)


def test_silo(oq):
    silo = oq.study_silo()
    assert silo["rise_rate"] == pytest.approx(silo["rise_rate_law"], rel=0.05)
    assert silo["mean_slope"] == pytest.approx(silo["mean_slope_law"], rel=0.02)
    # The sawtooth: the grid keeps the closed-form wall height to half a jump.
    assert silo["wall_error"] < 0.6 * silo["jump"]


def test_script_runs_fast():
    res = subprocess.run(
        [sys.executable, str(SCRIPT)],
        env={**__import__("os").environ, "HEAPFLOW_FAST": "1"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert "silo" in res.stdout
