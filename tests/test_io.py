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
    with pytest.raises(ValueError, match=r"missing_dir.*does not exist"):
        io.save(sol, target)
    assert not (tmp_path / "missing_dir").exists()


def test_load_names_a_file_that_is_not_a_heapflow_solution(tmp_path):
    import xarray as xr

    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(foreign)
    with pytest.raises(ValueError, match=r"foreign\.nc.*not a heapflow solution"):
        io.load(foreign)
    text = tmp_path / "notes.nc"
    text.write_text("not netcdf")
    with pytest.raises(ValueError, match=r"notes\.nc.*not a NetCDF file"):
        io.load(text)
    with pytest.raises(ValueError, match=r"no such file"):
        io.load(tmp_path / "absent.nc")


def test_a_callable_inflow_is_saved_as_what_was_poured(tmp_path):
    # The callable cannot be stored; the saved problem must still pour what the
    # run poured, not the Problem's unused default inflow.
    def r0(t):
        return 0.02 + 0.03 * np.sin(np.asarray(t)) ** 2

    problem = hf.Problem()
    sol = hf.solve(problem, 2.0, inflow=r0, dx=0.02)
    back = io.load(io.save(sol, tmp_path / "run.nc"))
    assert isinstance(back.problem.inflow, hf.TableInflow)
    assert back.problem.inflow != problem.inflow
    poured = sol.diagnostics["poured"][-1] - problem.initial_mass()
    assert float(back.problem.poured(2.0)) == pytest.approx(poured, rel=1e-4)
    assert back.options["inflow"] == "callable"


def test_the_cone_is_saved_with_volumes_and_a_radius():
    model = hf.Model(geometry="axisymmetric", feed_radius=0.1)
    ds = io.to_dataset(hf.solve(hf.Problem(model=model), 0.5))
    for name in ("total", "poured", "mass_defect"):
        assert ds[name].attrs["units"] == "L^3", name
    assert "radius" in ds["front"].attrs["long_name"]
    planar = io.to_dataset(hf.solve(hf.Problem(), 0.5))
    assert planar["total"].attrs["units"] == "L^2"


def test_save_and_load_name_a_directory_and_an_empty_name(tmp_path):
    # Saving onto a directory raised IsADirectoryError naming "<dir>.part".
    sol = hf.solve(PROBLEMS[0], 0.2, dx=0.02)
    (tmp_path / "adir").mkdir()
    with pytest.raises(ValueError, match=r"'.*adir': it is a directory"):
        io.save(sol, tmp_path / "adir")
    with pytest.raises(ValueError, match=r"cannot save to '': give the name of a file"):
        io.save(sol, "")
    with pytest.raises(ValueError, match=r"adir.*it is a directory, not a file"):
        io.load(tmp_path / "adir")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir"]
    assert list((tmp_path / "adir").iterdir()) == []


def test_an_unwritable_target_is_a_value_error_naming_it():
    # /proc refuses new files even to root: the message names the file asked for,
    # not its temporary ".part" twin.
    sol = hf.solve(PROBLEMS[0], 0.2, dx=0.02)
    with pytest.raises(ValueError, match=r"cannot save to '/proc/hf-x\.nc': ") as info:
        io.save(sol, "/proc/hf-x.nc")
    assert ".part" not in str(info.value)
