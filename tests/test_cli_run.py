"""`heapflow run` on every example config (grid method), in-process."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heapflow.cli import main
from heapflow.config import load_config
from heapflow.figures.report import module_exists
from heapflow.runner import FIGURE_FILES

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))

needs_grid = pytest.mark.skipif(
    not module_exists("heapflow.grid.solver"),
    reason="waits for the grid solver: src/heapflow/grid/solver.py (solve_grid)",
)
needs_io = pytest.mark.skipif(
    not module_exists("heapflow.io"),
    reason="waits for heapflow.io (save/load of solution.nc): src/heapflow/io.py",
)


@needs_grid
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_run_example_writes_figures_and_config(tmp_path, path):
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                str(path),
                "--out",
                str(out),
                "--no-progress",
                "--set",
                "solver.dx=0.01",
                "--set",
                "output.n_eval=41",
            ]
        )
        == 0
    )
    for name in FIGURE_FILES:
        assert (out / name).stat().st_size > 1000, name
    cfg = load_config(out / "config.toml")
    assert cfg.solver.dx == 0.01
    assert cfg.inflow == load_config(path).inflow


@needs_grid
@needs_io
@pytest.mark.parametrize("path", EXAMPLES[:2], ids=[p.stem for p in EXAMPLES[:2]])
def test_run_solution_nc_round_trip_and_is_reproducible(tmp_path, path):
    from heapflow import io as hio

    args = ["--no-progress", "--set", "solver.dx=0.01", "--set", "output.n_eval=21"]
    assert main(["run", str(path), "--out", str(tmp_path / "a"), *args]) == 0
    assert main(["run", str(path), "--out", str(tmp_path / "b"), *args]) == 0
    a = hio.load(tmp_path / "a" / "solution.nc")
    b = hio.load(tmp_path / "b" / "solution.nc")
    for name in ("t", "x", "r", "h", "front"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.problem == load_config(path).problem


@needs_grid
def test_run_replaces_an_old_output_dir(tmp_path):
    out = tmp_path / "run"
    args = [
        "run",
        str(EXAMPLES[0]),
        "--out",
        str(out),
        "--no-progress",
        "--set",
        "solver.dx=0.02",
        "--set",
        "output.n_eval=11",
    ]
    assert main(args) == 0
    (out / "stale.txt").write_text("old")
    assert main(args) == 0
    assert not (out / "stale.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
