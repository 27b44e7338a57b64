"""Bad input to the grid solver: a clear ValueError naming the option and range."""

from __future__ import annotations

import math

import pytest

import heapflow as hf

P = hf.Problem()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dx": 0.0}, r"dx = 0\.0.*> 0"),
        ({"dx": -1.0}, r"dx = -1\.0"),
        ({"dx": math.nan}, r"dx = nan"),
        ({"dx": "a"}, r"dx = 'a' is not a number"),
        ({"cfl": 1.5, "scheme": "upwind"}, r"cfl = 1\.5.*0 < cfl <= 1\.0"),
        ({"cfl": 0.8, "scheme": "muscl"}, r"cfl = 0\.8.*0 < cfl <= 0\.5"),
        ({"cfl": 0.0}, r"cfl = 0\.0"),
        ({"cfl": -0.1}, r"cfl = -0\.1"),
        (
            {"scheme": "weno"},
            r"scheme = 'weno'; allowed: 'characteristic', 'upwind', 'muscl'",
        ),
        ({"n_record": 2}, r"n_record = 2"),
        ({"backend": "gpu"}, r"backend = 'gpu'"),
        ({"inflow": 3.0}, r"inflow = 3\.0; a callable"),
    ],
)
def test_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        hf.solve(P, 1.0, **kwargs)


@pytest.mark.parametrize("t_end", [0.0, -1.0, math.inf, math.nan])
def test_bad_t_end(t_end):
    with pytest.raises(ValueError, match=r"t_end = "):
        hf.solve(P, t_end)


@pytest.mark.parametrize("t_eval", [[-0.1, 0.5], [0.5, 1.5], [0.5, 0.2], []])
def test_bad_t_eval(t_eval):
    with pytest.raises(ValueError, match=r"t_eval"):
        hf.solve(P, 1.0, t_eval=t_eval)


@pytest.mark.parametrize("bad", [math.nan, -0.01])
def test_inflow_callable_bad_values(bad):
    def r0(t):
        return 0.1 if t < 0.5 else bad

    with pytest.raises(
        ValueError, match=r"inflow r0\(t\) returned (nan|-0\.01) at t ="
    ):
        hf.solve(P, 1.0, inflow=r0)


def test_bad_problem():
    with pytest.raises(ValueError, match=r"heapflow\.Problem"):
        hf.solve("pile", 1.0)
