"""Diagnostics usable on any :class:`~heapflow.solution.Solution`, grid or exact.

Functions first (they take plain arrays), thin wrappers take a Solution:

- :func:`foot`: the foot of the pile (leftmost x with h + r > 0) from cell averages,
  reconstructed inside the first non-empty cell.
- :func:`kinks`: the corners of a sampled piecewise-linear signal (the front
  trajectory, the wall height h(0, t)).
- :func:`straight_pieces`: the straight pieces of a sampled profile and their slopes.
- :func:`front_kinks`, :func:`wall_kinks`, :func:`layer_period`, :func:`wall_height`,
  :func:`mass_defect`: the same on a Solution.

NumPy only; no plotting, no xarray.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "foot",
    "front_kinks",
    "kinks",
    "layer_period",
    "mass_defect",
    "straight_pieces",
    "wall_extrapolate",
    "wall_height",
    "wall_kinks",
]


def foot(x: np.ndarray, u: np.ndarray, tiny: float = 0.0) -> float:
    """Foot of the pile [L] from cell averages ``u = h + r`` on a uniform grid.

    In the first non-empty cell i the profile is modelled as ``J + S (x - x_f)`` on
    its wet part, with the slope S taken from the next two cells and the step J >= 0
    chosen so that the cell holds its mass ``u_i dx``. A ramp (J = 0, a continuous
    front) and a step (S = 0, the jump front of Eq. e3) are both reconstructed
    exactly; the first-cell estimate is used when the neighbours are missing.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Cell centres [L], increasing, uniform spacing.
    u : ndarray, shape (n,)
        Cell averages of h + r [L].
    tiny : float
        Cells with u <= tiny count as empty [L].

    Returns
    -------
    float
        x_f [L]; ``x[-1] + dx/2`` (the wall) if every cell is empty.
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    dx = float(x[1] - x[0]) if x.size > 1 else 1.0
    nz = np.flatnonzero(u > tiny)
    if nz.size == 0:
        return float(x[-1] + 0.5 * dx)
    i = int(nz[0])
    right = x[i] + 0.5 * dx
    if i + 1 >= u.size or u[i + 1] <= 0.0:
        return float(right - dx * min(1.0, u[i] / max(u[i], 1e-300)))
    u1 = u[i + 1]
    s = (u[i + 2] - u1) / dx if i + 2 < u.size else 0.0
    s = max(s, 0.0)
    # Mass of the cell, u_i dx = J l + S l^2 / 2, with J = u1 - S (dx/2 + l):
    # (S/2) l^2 + (S dx/2 - u1) l + u_i dx = 0, smallest root in [0, dx].
    a, b, c = 0.5 * s, 0.5 * s * dx - u1, u[i] * dx
    if a > 0.0:
        disc = b * b - 4.0 * a * c
        ell = (-b - np.sqrt(disc)) / (2.0 * a) if disc >= 0.0 else np.inf
    else:
        ell = -c / b if b < 0.0 else np.inf
    jump = u1 - s * (0.5 * dx + ell) if np.isfinite(ell) else -1.0
    if not (np.isfinite(ell) and 0.0 <= ell <= dx and jump >= 0.0):
        # Pure ramp through the next cell: u1 = S (dx/2 + l), u_i dx = S l^2 / 2.
        rho = u[i] / u1
        ell = dx * min(1.0, rho + np.sqrt(rho * rho + rho))
    return float(right - ell)


def wall_extrapolate(h: np.ndarray) -> np.ndarray:
    """h at the wall from the last two cell averages [L] (linear extrapolation).

    Works on the last axis, so ``h`` may be one profile or a stack of them.
    """
    h = np.asarray(h, dtype=float)
    if h.shape[-1] < 2:
        return h[..., -1].copy()
    return 1.5 * h[..., -1] - 0.5 * h[..., -2]


def _line(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    tm = t.mean()
    dt = t - tm
    den = float(np.dot(dt, dt))
    slope = float(np.dot(dt, y - y.mean()) / den) if den > 0 else 0.0
    return slope, float(y.mean() - slope * tm)


def kinks(
    t, y, *, window: int | None = None, rel_tol: float = 0.3, abs_tol: float = 0.0
) -> list[tuple[float, float]]:
    """Corners of a sampled, piecewise-linear signal y(t).

    Lines are fitted on ``window`` samples either side of each sample; where the
    slope changes by more than ``rel_tol`` times the larger slope (and more than
    ``abs_tol``), the local maximum of the change is a corner. Its time is refined
    by intersecting lines fitted further out on both sides, so the smoothing of the
    signal right at the corner does not bias it.

    Parameters
    ----------
    t, y : array_like, shape (n,)
        Sorted sample times [T] and values (a position or a height [L]).
    window : int, optional
        Half-width of the fits in samples; default max(4, n // 50).
    rel_tol, abs_tol : float
        Thresholds on the slope change [-] and [L/T].

    Returns
    -------
    list of (t_kink, y_kink)
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = t.size
    w = max(4, n // 50) if window is None else int(window)
    if n < 2 * w + 1:
        return []
    delta = np.zeros(n)
    scale = np.zeros(n)
    for j in range(w, n - w):
        sl, _ = _line(t[j - w : j + 1], y[j - w : j + 1])
        sr, _ = _line(t[j : j + w + 1], y[j : j + w + 1])
        delta[j] = abs(sr - sl)
        scale[j] = max(abs(sl), abs(sr))
    floor = max(abs_tol, 1e-3 * float(scale.max()) if scale.size else 0.0)
    hit = (delta > rel_tol * scale) & (delta > floor)
    found: list[int] = []
    for j in np.flatnonzero(hit):
        lo, hi = max(0, j - w), min(n, j + w + 1)
        if delta[j] < delta[lo:hi].max():
            continue
        if found and j - found[-1] <= w:
            if delta[j] > delta[found[-1]]:
                found[-1] = int(j)
            continue
        found.append(int(j))
    out = []
    for idx, j in enumerate(found):
        left_stop = found[idx - 1] if idx > 0 else 0
        right_stop = found[idx + 1] if idx + 1 < len(found) else n - 1
        a0 = max(left_stop + w // 2, j - 2 * w)
        a1 = j - w // 2
        b0 = j + w // 2
        b1 = min(right_stop - w // 2, j + 2 * w)
        tk, yk = t[j], y[j]
        if a1 - a0 >= 2 and b1 - b0 >= 2:
            sl, cl = _line(t[a0 : a1 + 1], y[a0 : a1 + 1])
            sr, cr = _line(t[b0 : b1 + 1], y[b0 : b1 + 1])
            if sl != sr:
                tc = (cr - cl) / (sl - sr)
                if t[a0] <= tc <= t[b1]:
                    tk, yk = tc, sl * tc + cl
        out.append((float(tk), float(yk)))
    return out


def straight_pieces(
    x, y, *, tol: float = 0.05, min_cells: int = 3
) -> list[tuple[float, float, float]]:
    """Straight pieces of a sampled profile: (x_left, x_right, slope) [L, L, -].

    Neighbouring one-sided slopes are grouped while they stay within ``tol`` times
    the larger of the running mean and the new slope; groups shorter than
    ``min_cells`` samples (the smeared corners) are dropped.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Positions [L] (increasing) and values [L], e.g. cell centres and h.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 2:
        return []
    s = np.diff(y) / np.diff(x)
    out = []
    start = 0
    total = s[0]
    for j in range(1, s.size + 1):
        mean = total / (j - start)
        if j < s.size and abs(s[j] - mean) <= tol * max(abs(mean), abs(s[j]), 1e-12):
            total += s[j]
            continue
        if j - start >= min_cells:
            out.append((float(x[start]), float(x[j]), float(mean)))
        if j < s.size:
            start, total = j, s[j]
    return out


# ------------------------------------------------------------- on a Solution
def wall_height(solution) -> np.ndarray:
    """h(0, t) at the output times [L]."""
    return np.asarray(solution.diagnostics["wall_height"], dtype=float)


def mass_defect(solution) -> np.ndarray:
    """Grains present minus grains initially present and poured, at each time [L^2]
    (a volume, [L^3], on the cone)."""
    return np.asarray(solution.diagnostics["mass_defect"], dtype=float)


def front_kinks(solution, **kw) -> list[tuple[float, float]]:
    """Corners (t, x) of the front trajectory of a solution (see :func:`kinks`)."""
    return kinks(solution.t, solution.front, **kw)


def wall_kinks(solution, **kw) -> list[tuple[float, float]]:
    """Corners (t, h) of the wall height h(0, t) of a solution."""
    return kinks(solution.t, wall_height(solution), **kw)


def layer_period(solution, **kw) -> float:
    """Horizontal layer period [L]: the median spacing of the front's corners.

    For a constant inflow the front bends at -m L (Eq. e8), so this estimates the
    layer width L = (v + v_u) r0 / (v_u theta_f). NaN if fewer than three corners.
    The front's speed changes by only about 1/m at the m-th corner, hence the low
    default threshold ``rel_tol = 0.05``; a grid front advances cell by cell and
    wobbles by a few per cent over a few cells, hence the wide default fit window
    for grid solutions (1/15 of the samples, against 1/50 for exact ones).
    """
    kw.setdefault("rel_tol", 0.05)
    # The exact front is piecewise linear: a narrow window puts the corners on the
    # events; a grid front needs the wide one to average its wobble out.
    wide = getattr(solution, "method", "grid") == "grid"
    kw.setdefault("window", max(4, len(solution.t) // (15 if wide else 50)))
    xs = np.array([x for _, x in front_kinks(solution, **kw)])
    if xs.size < 3:
        return float("nan")
    return float(np.median(np.abs(np.diff(xs))))
