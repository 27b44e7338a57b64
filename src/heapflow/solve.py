"""The one front door: ``solve(problem, t_end, method=...) -> Solution``.

Shaped like :func:`scipy.integrate.solve_ivp`: the problem, the time span, the method
by name, optional output times, and method options as keywords.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .params import Problem
from .solution import Solution

__all__ = ["METHODS", "solve"]

METHODS = ("grid", "exact")


def _check_times(t_end: float, t_eval) -> tuple[float, np.ndarray | None]:
    try:
        t_end = float(t_end)
    except (TypeError, ValueError):
        raise ValueError(
            f"t_end = {t_end!r} is not a number; t_end > 0 is required"
        ) from None
    if not np.isfinite(t_end) or t_end <= 0.0:
        raise ValueError(f"t_end = {t_end!r}; it must be finite and > 0")
    if t_eval is None:
        return t_end, None
    te = np.asarray(t_eval, dtype=float).reshape(-1)
    if te.size == 0:
        raise ValueError("t_eval is empty; give at least one time in [0, t_end]")
    bad = ~np.isfinite(te) | (te < 0.0) | (te > t_end)
    if bad.any():
        raise ValueError(
            f"t_eval contains {float(te[bad][0])!r}; every output time must lie in "
            f"[0, {t_end!r}]"
        )
    if np.any(np.diff(te) < 0):
        raise ValueError("t_eval must be sorted in increasing order")
    return t_end, te


def _check_exact_model(problem: Problem) -> None:
    """Refuse model options the exact solver does not have (``docs/beyond.md``)."""
    model = problem.model
    grid_only = [
        f"{name} = {getattr(model, name)!r}"
        for name, default in (
            ("exchange", "thick"),
            ("velocity", "constant"),
            ("geometry", "planar"),
        )
        if getattr(model, name) != default
    ]
    if grid_only:
        raise ValueError(
            f"Model({', '.join(grid_only)}) is a grid-only option: the exact solver "
            "handles the paper's piecewise-linear model only; use method='grid'"
        )
    if model.far_wall is not None:
        raise ValueError(
            f"Model(far_wall = {model.far_wall!r}): the far wall is not supported yet "
            "by method='exact' (the exact solver is being extended); use "
            "method='grid'"
        )


def solve(
    problem: Problem,
    t_end: float,
    method: str = "grid",
    t_eval=None,
    **options: Any,
) -> Solution:
    """Solve the thick-flow equations, Eq. (e1), for ``problem`` on [0, t_end].

    Parameters
    ----------
    problem : Problem
        Material, inflow and initial pile.
    t_end : float
        Final time [T], > 0.
    method : {"grid", "exact"}
        ``"grid"``: finite volumes, any data. ``"exact"``: event-driven, piecewise-
        linear data, no truncation error.
    t_eval : array_like, optional
        Sorted output times [T] in [0, t_end]; by default the method chooses.
    **options
        Passed to the method (for "grid": ``dx``, ``scheme``, ``cfl``, ...).

    Returns
    -------
    Solution
    """
    if not isinstance(problem, Problem):
        raise ValueError(f"problem = {problem!r}; a heapflow.Problem is required")
    t_end, te = _check_times(t_end, t_eval)
    if method == "grid":
        from .grid.solver import solve_grid

        return solve_grid(problem, t_end, t_eval=te, **options)
    if method == "exact":
        _check_exact_model(problem)
        from .tracking.solver import solve_exact

        return solve_exact(problem, t_end, t_eval=te, **options)
    raise ValueError(f"method = {method!r}; allowed: {', '.join(map(repr, METHODS))}")
