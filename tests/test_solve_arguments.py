"""The front door refuses arguments that are not numbers where numbers belong."""

from __future__ import annotations

import numpy as np
import pytest

import heapflow as hf

P = hf.Problem()


@pytest.mark.parametrize("method", ["grid", "exact"])
@pytest.mark.parametrize(
    ("t_end", "kind"),
    [("1", "str"), (True, "bool"), (np.True_, "bool"), (b"1", "bytes")],
)
def test_t_end_must_be_a_number_not_a_bool_or_text(t_end, kind, method):
    # float() took "1" and True as 1.0, and the run went ahead.
    with pytest.raises(ValueError, match=rf"^t_end = .* is not a number \(a {kind}"):
        hf.solve(P, t_end, method=method)


@pytest.mark.parametrize(
    ("t_eval", "match"),
    [
        ("0.1", r"t_eval = '0\.1' is not a list of numbers \(a str\)"),
        (["0.1", "0.2"], r"t_eval holds '0\.1', not a number"),
        ([False, True], r"t_eval holds False, not a number"),
        (np.array([0.1, 0.2]).astype(str), r"t_eval holds '0\.1', not a number"),
    ],
)
def test_t_eval_must_hold_numbers(t_eval, match):
    with pytest.raises(ValueError, match=match):
        hf.solve(P, 1.0, t_eval=t_eval)


@pytest.mark.parametrize("name", ["dx", "cfl", "max_cell_updates"])
@pytest.mark.parametrize("value", ["0.5", True])
def test_real_options_must_be_numbers(name, value):
    extra = {"scheme": "upwind"} if name == "cfl" else {}
    with pytest.raises(ValueError, match=rf"^{name} = .* is not a number \(a "):
        hf.solve(P, 0.3, **{name: value}, **extra)


@pytest.mark.parametrize(
    ("method", "name"),
    [("grid", "n_record"), ("exact", "nx"), ("exact", "max_events")],
)
@pytest.mark.parametrize("value", ["11", True])
def test_integer_options_refuse_bools_and_text(method, name, value):
    with pytest.raises(ValueError, match=rf"^{name} = .*; an integer"):
        hf.solve(P, 0.3, method=method, **{name: value})


def test_numbers_of_every_kind_still_run():
    sol = hf.solve(P, np.float64(0.3), t_eval=np.array([0, 0.3]), dx=np.float32(0.01))
    assert sol.t.tolist() == [0.0, 0.3]
    assert hf.solve(P, 1, method="exact", t_eval=[0, 1], nx=np.int64(5)).x.size == 5
