"""Argument checks shared by the front door and the solvers (core: NumPy only)."""

from __future__ import annotations

import numpy as np

__all__ = ["check_times"]


def check_times(t_end, t_eval) -> tuple[float, np.ndarray | None]:
    """``t_end`` as a float > 0 and ``t_eval`` as a strictly increasing array in
    [0, t_end].

    Raises
    ------
    ValueError
        Naming the argument, the value and what is allowed.
    """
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
    try:
        te = np.asarray(t_eval, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(
            f"t_eval = {t_eval!r} is not a list of numbers; give output times in "
            f"[0, t_end] = [0, {t_end!r}]"
        ) from None
    if te.size == 0:
        raise ValueError("t_eval is empty; give at least one time in [0, t_end]")
    bad = ~np.isfinite(te) | (te < 0.0) | (te > t_end)
    if bad.any():
        raise ValueError(
            f"t_eval contains {float(te[bad][0])!r}; every output time must lie in "
            f"[0, t_end] = [0, {t_end!r}]"
        )
    if np.any(np.diff(te) < 0):
        raise ValueError("t_eval must be sorted in increasing order")
    same = np.flatnonzero(np.diff(te) == 0)
    if same.size:
        raise ValueError(
            f"t_eval contains {float(te[same[0]])!r} twice; output times must be "
            "strictly increasing"
        )
    return t_end, te
