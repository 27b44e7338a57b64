"""Solution <-> xarray.Dataset <-> NetCDF, with the resolved problem on board.

xarray is imported inside the functions, so ``import heapflow`` stays light. The
problem is stored as a JSON string attribute ``problem`` (one table per dataclass,
``{"material": {...}, "inflow": {"type": ..., ...}, "initial": {...}}``) from which
:func:`problem_from_json` rebuilds the identical frozen :class:`~heapflow.Problem`.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from . import params
from .events import Event, EventKind
from .params import Problem
from .solution import Solution

__all__ = [
    "from_dataset",
    "load",
    "problem_from_json",
    "problem_to_json",
    "save",
    "to_dataset",
]

_TYPES = {
    cls.__name__: cls
    for cls in (
        params.Material,
        params.ConstantInflow,
        params.LinearInflow,
        params.TableInflow,
        params.EmptyBed,
        params.CriticalPile,
        params.TablePile,
        params.Model,
    )
}


def _table(obj) -> dict:
    out = {"type": type(obj).__name__}
    for f in dataclasses.fields(obj):
        val = getattr(obj, f.name)
        out[f.name] = list(val) if isinstance(val, tuple) else val
    return out


def problem_to_json(problem: Problem) -> str:
    """The problem as a JSON string, one table per dataclass."""
    data = {
        "material": _table(problem.material),
        "inflow": _table(problem.inflow),
        "initial": _table(problem.initial),
    }
    if problem.model != params.Model():
        data["model"] = _table(problem.model)  # absent: the paper's model
    return json.dumps(data, sort_keys=True)


def problem_from_json(text: str) -> Problem:
    """Rebuild the :class:`Problem` written by :func:`problem_to_json`."""
    data = json.loads(text)
    parts = {}
    for key in ("material", "inflow", "initial", "model"):
        if key == "model" and key not in data:
            continue
        table = dict(data[key])
        name = table.pop("type")
        if name not in _TYPES:
            raise ValueError(
                f"problem.{key}.type = {name!r}; allowed: {sorted(_TYPES)}"
            )
        cls = _TYPES[name]
        kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in table.items()}
        parts[key] = cls(**kwargs)
    return Problem(**parts)


_UNITS = {
    "r": ("L", "rolling layer thickness r(x, t)"),
    "h": ("L", "static height h(x, t)"),
    "front": ("L", "foot of the pile (leftmost x with h + r > 0)"),
    "wall_height": ("L", "static height at the wall h(0, t)"),
    "total": ("L^2", "grains present, integral of h + r"),
    "poured": ("L^2", "grains initially present plus grains poured"),
    "mass_defect": ("L^2", "total minus poured"),
    "event_t": ("T", "time of the event"),
    "event_x": ("L", "position of the event"),
    "event_kind": ("1", "kind of the event (heapflow.EventKind name)"),
    "event_label": ("1", "the paper's label of the event"),
}


#: The cone (Model(geometry="axisymmetric")): grains are volumes, the front a radius.
_UNITS_CONE = {
    "front": ("L", "foot of the pile: largest radius rho = a - x with h + r > 0"),
    "total": ("L^3", "grains present, volume of h + r (2 pi rho drho)"),
    "poured": ("L^3", "grains initially present plus grains poured (volume)"),
    "mass_defect": ("L^3", "total minus poured (volume)"),
}


def _attrs(name: str, cone: bool = False) -> dict:
    units, long_name = (_UNITS_CONE if cone and name in _UNITS_CONE else _UNITS)[name]
    return {"units": units, "long_name": long_name}


def to_dataset(solution: Solution):
    """The solution as an ``xarray.Dataset`` with dims ``time``, ``x``, ``event``.

    Every variable carries ``units`` and ``long_name``; the attributes hold the
    problem (JSON), the method, the solver options and the scalar stats.
    """
    import xarray as xr

    ev = solution.events
    cone = solution.problem.model.geometry == "axisymmetric"
    data = {
        "r": (("time", "x"), np.asarray(solution.r), _attrs("r")),
        "h": (("time", "x"), np.asarray(solution.h), _attrs("h")),
        "front": (("time",), np.asarray(solution.front), _attrs("front", cone)),
        "event_t": (
            ("event",),
            np.array([e.t for e in ev], dtype=float),
            _attrs("event_t"),
        ),
        "event_x": (
            ("event",),
            np.array([e.x for e in ev], dtype=float),
            _attrs("event_x"),
        ),
        "event_kind": (
            ("event",),
            np.array([e.kind.name for e in ev], dtype=str),
            _attrs("event_kind"),
        ),
        "event_label": (
            ("event",),
            np.array([e.label for e in ev], dtype=str),
            _attrs("event_label"),
        ),
    }
    for key, val in solution.diagnostics.items():
        attrs = _attrs(key, cone) if key in _UNITS else {"units": "", "long_name": key}
        data[key] = (("time",), np.asarray(val, dtype=float), attrs)
    coords = {
        "time": ("time", np.asarray(solution.t), {"units": "T", "long_name": "time"}),
        "x": (
            "x",
            np.asarray(solution.x),
            {"units": "L", "long_name": "position (wall at x = 0)"},
        ),
    }
    scalar_stats = {
        k: v for k, v in solution.stats.items() if isinstance(v, int | float | str)
    }
    attrs = {
        "problem": problem_to_json(solution.problem),
        "method": solution.method,
        "options": json.dumps(dict(solution.options), sort_keys=True, default=str),
        "stats": json.dumps(scalar_stats, sort_keys=True),
        "status": int(solution.status),
        "message": solution.message,
        "Conventions": "heapflow: lengths in [L], times in [T], consistent units",
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def from_dataset(ds) -> Solution:
    """Rebuild a :class:`Solution` from :func:`to_dataset` output (no dense output)."""
    names = ("time", "x", "r", "h", "front", "event_t", "event_x", "event_kind")
    missing = [n for n in (*names, "event_label") if n not in ds.variables]
    missing += [
        a for a in ("problem", "method", "options", "stats") if a not in ds.attrs
    ]
    if missing:
        raise ValueError(
            "not a heapflow solution: the dataset lacks "
            + ", ".join(missing)
            + " (heapflow.io.save writes them all)"
        )
    events = tuple(
        Event(t=float(t), x=float(x), kind=EventKind[str(k)], label=str(lab))
        for t, x, k, lab in zip(
            ds["event_t"].values,
            ds["event_x"].values,
            ds["event_kind"].values,
            ds["event_label"].values,
            strict=True,
        )
    )
    diag = {
        k: ds[k].values
        for k in ("wall_height", "total", "poured", "mass_defect")
        if k in ds
    }
    return Solution(
        t=ds["time"].values,
        x=ds["x"].values,
        r=ds["r"].values,
        h=ds["h"].values,
        front=ds["front"].values,
        events=events,
        diagnostics=diag,
        problem=problem_from_json(ds.attrs["problem"]),
        method=str(ds.attrs["method"]),
        options=json.loads(ds.attrs["options"]),
        status=int(ds.attrs["status"]),
        message=str(ds.attrs["message"]),
        stats=json.loads(ds.attrs["stats"]),
    )


def save(solution: Solution, path) -> Path:
    """Write the solution to NetCDF at ``path`` (written to a temporary file first,
    then renamed, so a failed write leaves nothing half-written)."""
    text = str(path)
    path = Path(path)
    if not text.strip() or path.name in ("", ".", ".."):
        raise ValueError(f"cannot save to {text!r}: give the name of a file")
    if path.is_dir():
        raise ValueError(
            f"cannot save to {text!r}: it is a directory; give a file name, e.g. "
            f"{str(path / 'solution.nc')!r}"
        )
    if not path.parent.is_dir():
        raise ValueError(
            f"cannot save to {text!r}: the directory {str(path.parent)!r} does "
            "not exist"
        )
    dataset = to_dataset(solution)
    tmp = path.with_name(path.name + ".part")
    try:
        dataset.to_netcdf(tmp, engine="netcdf4")
        tmp.replace(path)
    except OSError as exc:
        # A read-only directory, a full disk: name the file asked for, not the
        # temporary one.
        raise ValueError(f"cannot save to {text!r}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def load(path) -> Solution:
    """Read a solution written by :func:`save`."""
    import xarray as xr

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"cannot load {str(path)!r}: it is a directory, not a file")
    if not path.is_file():
        raise ValueError(f"cannot load {str(path)!r}: no such file")
    try:
        ds = xr.open_dataset(path, engine="netcdf4")
    except OSError as exc:
        raise ValueError(
            f"cannot load {str(path)!r}: not a NetCDF file ({exc})"
        ) from None
    with ds:
        ds.load()
        try:
            return from_dataset(ds)
        except ValueError as exc:
            raise ValueError(f"cannot load {str(path)!r}: {exc}") from None
