"""One-line errors, exit code 2 and nothing left behind: `explore` ports, `sweep`."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from heapflow.cli import main
from heapflow.config import default_config_text


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("heapflow: error:")
    assert "Traceback" not in err
    for word in words:
        assert word in lines[0], lines[0]


@pytest.mark.parametrize("port", ["-1", "70000", "65536", "http", "5006.5"])
def test_explore_refuses_bad_ports_when_parsing(capsys, port):
    # Refused by argparse: nothing is imported or served.
    code, out, err = run(capsys, "explore", "--port", port)
    assert code == 2 and out == ""
    assert_one_line(err, "--port", repr(port), "0-65535")


def test_explore_on_a_busy_port_is_one_line():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        # A subprocess with a timeout: were the port not busy, it would serve.
        proc = subprocess.run(
            [sys.executable, "-m", "heapflow.cli", "explore", "--port", str(port)],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert proc.returncode == 2
    assert_one_line(proc.stderr, f"127.0.0.1:{port}", "--port")


# Only values that fail fast even unchecked: a regression must not start a server.
@pytest.mark.parametrize("port", [-1, 70000, "5006"])
def test_serve_refuses_bad_ports(port):
    pytest.importorskip("panel")
    from heapflow.web.app import serve

    with pytest.raises(ValueError, match=r"port = .*0-65535"):
        serve(port=port)


def test_sweep_with_a_list_kind_is_one_line(tmp_path, capsys):
    text = default_config_text("empty").replace(
        'kind = "constant"', 'kind = ["constant"]', 1
    )
    path = tmp_path / "sw.toml"
    path.write_text(
        text + '\n[sweep]\nmetrics = ["front"]\n[sweep.vary]\n"inflow.r0" = [0.1]\n'
    )
    before = set(tmp_path.iterdir())
    code, out, err = run(
        capsys, "sweep", str(path), "--workers", "1", "--no-progress", "--out",
        str(tmp_path / "o"),
    )  # fmt: skip
    assert code == 2 and out == ""
    assert_one_line(err, "sw.toml", "[inflow] kind", "'constant'")
    assert set(tmp_path.iterdir()) == before


def test_sweep_refuses_a_zero_worker_count_even_with_nothing_to_do(capsys, tmp_path):
    # The library checked it only when some run was left to compute.
    code, out, err = run(capsys, "sweep", str(tmp_path / "s.toml"), "--workers", "0")
    assert code == 2 and out == ""
    assert_one_line(err, "--workers 0", ">= 1")


def test_sigterm_during_run_leaves_no_temporary_directory(
    tmp_path, monkeypatch, capsys
):
    # SIGTERM (kill, a job scheduler) killed the process at once and left the
    # hidden .OUT.tmp-* directory the outputs were being built in.
    import os
    import signal

    from heapflow import runner

    cfg = tmp_path / "case.toml"
    cfg.write_text(default_config_text("empty"))

    def killed(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("SIGTERM was not delivered")  # pragma: no cover

    monkeypatch.setattr(runner, "write_figures", killed)
    before = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "out"
    argv = ["run", str(cfg), "--out", str(out), "--no-progress"]
    argv += ["--set", "solver.dx=0.02", "--set", "output.n_eval=11"]
    code, _, err = run(capsys, *argv)
    assert code == 128 + signal.SIGTERM
    assert "terminated" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]
    assert signal.getsignal(signal.SIGTERM) == before  # restored after main()


def test_an_os_error_is_one_line_and_exit_code_1(monkeypatch, capsys):
    """A full disk is not bad input (exit code 1, not 2) but still no traceback."""
    import errno

    import heapflow.cli as cli

    def full(*_args, **_kw):
        raise OSError(errno.ENOSPC, "No space left on device", "out/fig1.png")

    monkeypatch.setattr(cli, "_run_config", full)
    assert cli.main(["config", "--case", "empty"]) == 1
    err = capsys.readouterr().err
    assert err.strip() == "heapflow: failed: No space left on device (out/fig1.png)"
