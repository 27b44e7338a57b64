"""The claims of docs/open_questions.md, measured by examples/open_questions.py.

The script runs in fast mode (HEAPFLOW_FAST=1: coarse grids, shorter runs, no
figures); each claim of the page is checked here at that resolution, against a
closed form or between two resolutions (no stored expected outputs).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPT = EXAMPLES / "open_questions.py"
VR_SCRIPT = EXAMPLES / "open_questions_vr.py"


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


def test_thin_exponents_are_transients(oq):
    """Thin flow: beta depends on t_end, not on dx, and rises towards 1/2 while the
    slope at t_end climbs towards theta_f (docs/open_questions.md 1)."""
    rows = {(r["t_end"], r["dx"]): r for r in oq.study_thin_transient()}
    (t_a, dx_coarse), (_, dx_fine), (t_b, _) = oq.thin_runs()
    short, short_fine, long = (
        rows[t_a, dx_coarse],
        rows[t_a, dx_fine],
        rows[t_b, dx_coarse],
    )
    assert abs(short["front_exponent"] - short_fine["front_exponent"]) < 0.01
    assert long["front_exponent"] > short["front_exponent"] + 0.02
    assert long["late_front_exponent"] > long["front_exponent"]
    assert short["final_slope"] < long["final_slope"] < 0.5


@pytest.fixture(scope="module")
def velocity(oq):
    return oq.study_velocity_convergence()


def test_velocity_convergence(velocity):
    """v(r) = g r / 2: only what converges is claimed (docs/open_questions.md 2).

    Checked between the two finest coarse cell sizes, not against stored numbers;
    the front's corners (layers) are reported by the script, not asserted.
    """
    lin, const = velocity["linear"], velocity["constant"]
    assert [r["dx"] for r in lin] == sorted(velocity["dx"], reverse=True)
    coarse, fine = lin[-2], lin[-1]
    # The front law is the square root of conservation, and does not move with dx.
    for row in (coarse, fine):
        assert row["front_exponent"] == pytest.approx(0.5, abs=0.02)
    assert abs(fine["front_exponent"] - coarse["front_exponent"]) < 0.01
    # The slope at t_end is theta_f to well within what constant v reaches ...
    assert abs(fine["final_slope"] - coarse["final_slope"]) < 1e-3
    deficit = 0.5 - fine["final_slope"]
    assert abs(deficit) < (0.5 - const[-1]["final_slope"]) / 50
    # ... and the pile converges in L1, if slowly: each halving of dx moves h(t_end)
    # less than the one before, and so does h(0, t_end).
    assert fine["l1_to_previous"] < coarse["l1_to_previous"] < 0.05
    steps = np.abs(np.diff([r["wall_height"] for r in lin]))
    assert steps[-1] < steps[-2]
    # Constant v (the reference): h(t_end) agrees to 1e-3 of the pile between runs.
    assert const[-1]["l1_to_previous"] < 1e-3
    for row in (*lin, *const):
        assert row["mass_defect"] < 1e-10


def test_velocity_script_tables(velocity):
    """examples/open_questions_vr.py prints one row per run in each table."""
    spec = importlib.util.spec_from_file_location("open_questions_vr", VR_SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    tables = ((mod.CONVERGENCE, mod.convergence_row), (mod.CORNERS, mod.corners_row))
    for key in ("linear", "constant"):
        for row in velocity[key]:
            for header, fmt in tables:
                text = fmt(key, row)
                assert text.startswith(f"| {mod.LABELS[key]} | {row['dx']:g} |")
                assert text.count("|") == header.splitlines()[0].count("|")


def test_cone_against_1d(oq):
    geo = oq.study_geometry()
    assert geo["front_exponent"] == pytest.approx(1.0 / 3.0, rel=0.01)
    assert geo["radius_end"] == pytest.approx(geo["radius_law"], rel=0.01)
    assert geo["radius_1d_law"] > 3.0 * geo["radius_end"]
    # The slope deficit decays like t^(-2/3) (1/R^2), not t^(-1/2).
    assert geo["slope_exponent"] == pytest.approx(-2.0 / 3.0, abs=0.05)


@pytest.fixture(scope="module")
def silo(oq):
    return oq.study_silo()


def test_silo_exact_means(silo):
    """The exact solver's mean rise and mean slope over a period are the closed
    form's, v r0 / L and theta_f - v r0 / (v_u L) (docs/beyond.md 3.4)."""
    assert silo["rise_rate"] == pytest.approx(silo["rise_rate_law"], abs=1e-6)
    assert silo["mean_slope"] == pytest.approx(silo["mean_slope_law"], abs=1e-6)
    assert silo["rise_rate_closed_form"] == pytest.approx(
        silo["rise_rate_law"], abs=1e-12
    )
    # Gain 1: H0(t) = H0(t - P) + r0 / k, and the exact h is the closed form's.
    assert silo["delay_error"] < 1e-12
    assert silo["exact_vs_closed_form"] < 1e-10
    # A least-squares line through the sawtooth is not the mean rise.
    assert abs(silo["rise_fit_closed_form"] - silo["rise_rate_law"]) > 1e-3


def test_silo_grid_converges_to_exact(silo):
    """The grid's means tend to the exact ones, and its sawtooth's damping to 0."""
    grid = silo["grid"]
    assert [g["n_cells"] for g in grid] == sorted(g["n_cells"] for g in grid)
    err_slope = [abs(g["mean_slope"] - silo["mean_slope"]) for g in grid]
    err_rise = [abs(g["rise_rate"] - silo["rise_rate"]) for g in grid]
    ratio = [g["sawtooth_ratio"] for g in grid]
    assert err_slope[-1] < err_slope[0] / 2 and err_slope[-1] < 1e-3
    assert err_rise[-1] < err_rise[0] / 2 and err_rise[-1] < 1e-3
    assert ratio[0] < ratio[-1] < 1.0
    # The grid keeps the closed-form wall height to half a jump (a smeared step).
    for g in grid:
        assert g["wall_error"] < 0.6 * silo["jump"]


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
