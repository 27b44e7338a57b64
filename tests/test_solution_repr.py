"""Solution's repr is a one-line summary, never its arrays."""

from __future__ import annotations

import numpy as np
import pytest

from heapflow import solve
from heapflow.params import Problem
from heapflow.solution import Solution


def _big(n_t: int = 2001, n_x: int = 4000) -> Solution:
    t = np.linspace(0.0, 2.0, n_t)
    x = np.linspace(-3.0, 0.0, n_x)
    zeros = np.zeros((n_t, n_x))
    return Solution(
        t=t,
        x=x,
        r=zeros,
        h=zeros,
        front=np.zeros(n_t),
        events=(),
        diagnostics={"mass_defect": np.zeros(n_t)},
        problem=Problem(),
        method="grid",
        message="reached t_end " + "and more " * 40,
        stats={"record_t": np.zeros(100_000)},
    )


def test_repr_of_a_big_solution_is_short_and_says_what_it_is():
    text = repr(_big())
    assert len(text) < 400
    assert "method='grid'" in text and "2001 x 4000" in text
    assert "t=[0, 2]" in text and "events=0" in text and "status=0" in text
    assert "array" not in text and "\n" not in text


@pytest.mark.parametrize("method", ["exact", "grid"])
def test_repr_of_a_solve(method):
    options = {"dx": 0.02} if method == "grid" else {}
    sol = solve(Problem(), 0.5, method=method, **options)
    text = repr(sol)
    assert len(text) < 400 and f"method={method!r}" in text
    assert f"events={len(sol.events)}" in text
    assert f"{sol.r.shape[0]} x {sol.r.shape[1]}" in text
    assert repr(sol.message)[:20] in text
