"""`heapflow exact`: tables, JSON, and one-line errors with exit code 2."""

import json
import subprocess
import sys

import pytest

from heapflow import Material, exact
from heapflow.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_empty_table(capsys):
    code, out, err = run(capsys, "exact", "empty", "--r0", "0.1", "--t-max", "2")
    assert code == 0 and err == ""
    sol = exact.empty_constant(Material(), 0.1)
    for n in range(1, 6):
        assert f"t{n} " in out
        assert f"{float(sol.event_time(n)):.10g}" in out
    assert "layer_width" in out and "v0_star" in out


def test_critical_json_matches_the_library(capsys):
    code, out, _ = run(
        capsys, "exact", "critical", "--r0", "0.1", "--d", "1.0", "--v-u", "2", "--json"
    )
    assert code == 0
    report = json.loads(out)
    sol = exact.critical_pile(Material(v_u=2.0), 0.1, 1.0)
    assert report["headline"]["motionless_interval"] == pytest.approx(
        sol.motionless_interval
    )
    for e in report["events"]:
        assert e["t"] == pytest.approx(sol.event_time(e["label"]))
    assert [f["kind"] for f in report["front"]][:3] == [
        "motionless front",
        "jump front, speed v",
        "critical-slope step climbing uphill at v_u",
    ]


def test_linear_json(capsys):
    code, out, _ = run(capsys, "exact", "linear", "--v0", "0.05", "--json")
    assert code == 0
    report = json.loads(out)
    sol = exact.empty_linear(Material(), 0.05)
    assert report["headline"]["v_d"] == pytest.approx(sol.front_speed)
    assert report["events"] == []


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["exact", "empty", "--r0", "0.1", "--v", "-1"], "Material.v = -1.0"),
        (["exact", "empty", "--r0", "0.1", "--theta-f", "0"], "Material.theta_f = 0.0"),
        (["exact", "empty"], "--r0 is required"),
        (["exact", "linear", "--r0", "0.1"], "--v0 is required"),
        (["exact", "critical", "--r0", "0.1"], "--d is required"),
        (["exact", "critical", "--r0", "0.1", "--d", "-2"], "CriticalPile.d = -2.0"),
        (["exact", "empty", "--r0", "0.1", "--t-max", "-1"], "t_max = -1.0"),
        (["exact", "empty", "--r0", "abc"], "invalid float value"),
        (["exact", "sideways", "--r0", "1"], "invalid choice"),
        (["exact", "empty", "--r0", "nan"], "r0"),
    ],
)
def test_errors_are_one_line_and_exit_2(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_console_script_exit_code_and_version():
    proc = subprocess.run(
        [sys.executable, "-m", "heapflow.cli", "exact", "empty", "--r0", "-1"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "ConstantInflow.r0 = -1.0" in proc.stderr
    proc = subprocess.run(
        [sys.executable, "-m", "heapflow.cli", "--version"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0 and "heapflow" in proc.stdout
