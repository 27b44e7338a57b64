"""Round trips: Problem <-> JSON, Solution <-> Dataset <-> NetCDF."""

from __future__ import annotations

import numpy as np
import pytest

import heapflow as hf
from heapflow import io

PROBLEMS = [
    hf.Problem(),
    hf.Problem(
        material=hf.Material(v=1.0, v_u=0.5, theta_f=0.4),
        inflow=hf.LinearInflow(v0=0.2),
        initial=hf.CriticalPile(d=0.3),
    ),
    hf.Problem(
        inflow=hf.TableInflow(t=(0.0, 0.2, 0.4), r0=(0.1, 0.0, 0.05)),
        initial=hf.TablePile(x=(-0.5, -0.2, 0.0), h=(0.0, 0.3, 0.3)),
    ),
]


@pytest.mark.parametrize("problem", PROBLEMS)
def test_problem_json_round_trip(problem):
    assert io.problem_from_json(io.problem_to_json(problem)) == problem


def test_dataset_has_units_and_dims():
    sol = hf.solve(PROBLEMS[2], 0.5, dx=0.02)
    ds = io.to_dataset(sol)
    assert set(ds.dims) == {"time", "x", "event"}
    for name in list(ds.data_vars) + list(ds.coords):
        assert "units" in ds[name].attrs and "long_name" in ds[name].attrs, name
    assert io.problem_from_json(ds.attrs["problem"]) == PROBLEMS[2]


@pytest.mark.parametrize("problem", PROBLEMS)
def test_netcdf_round_trip(problem, tmp_path):
    sol = hf.solve(problem, 0.5, dx=0.02)
    path = io.save(sol, tmp_path / "run.nc")
    back = io.load(path)
    assert back.problem == problem
    for name in ("t", "x", "r", "h", "front"):
        np.testing.assert_array_equal(getattr(back, name), getattr(sol, name))
    for key, val in sol.diagnostics.items():
        np.testing.assert_array_equal(back.diagnostics[key], val)
    assert back.events == sol.events
    assert back.method == "grid" and back.options["scheme"] == sol.options["scheme"]
    assert back.stats["steps"] == sol.stats["steps"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]


def test_failed_save_leaves_nothing(tmp_path):
    sol = hf.solve(PROBLEMS[0], 0.2, dx=0.02)
    target = tmp_path / "missing_dir" / "run.nc"
    with pytest.raises((OSError, RuntimeError, ValueError)):
        io.save(sol, target)
    assert not (tmp_path / "missing_dir").exists()
