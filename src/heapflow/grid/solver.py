"""Driver of the finite-volume solver: :func:`solve_grid`, behind ``heapflow.solve``.

It unpacks the frozen problem into floats and arrays (the kernels never see a
dataclass), sizes the grid from mass balance and grows it ahead of the pile, cuts
[0, t_end] into chunks that end exactly on the output and record times, and calls
:func:`heapflow.grid._kernels.char_advance` (or ``advance_gated`` for the
Courant-limited schemes) on each chunk. The grid layout is drawn in
:mod:`heapflow.grid._kernels`; the method is explained in ``docs/method.md``.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable

import numpy as np

from .._checks import check_times as _check_times
from ..budget import BUDGET_BYTES, check_solve, current_command, estimate_solve
from ..diagnostics import kinks, wall_extrapolate
from ..events import Event, EventKind
from ..params import Model, Problem, TableInflow, _cumulative_square
from ..physics import deposit_slope, layer_width
from ..resolution import DEFAULT_CELLS_PER_LAYER, ResolutionWarning, inflow_pulses
from ..solution import Solution

__all__ = [
    "GRID_OPTIONS",
    "MAX_BYTES",
    "MAX_CELL_UPDATES",
    "PULSE_CELLS",
    "SCHEMES",
    "pulse_dx",
    "solve_grid",
    "substeps_array",
    "warn_unresolved",
]

#: scheme name -> (spatial order, largest stable cfl, default cfl). The
#: "characteristic" scheme has no cfl: its step is dx / v (order 0 marks it).
SCHEMES: dict[str, tuple[int, float, float]] = {
    "characteristic": (0, 1.0, 1.0),
    "upwind": (1, 1.0, 0.9),
    "muscl": (2, 0.5, 0.5),
    # Two characteristic runs (dx and dx / 2) combined (grid/richardson.py).
    "richardson": (0, 1.0, 1.0),
}

#: The keyword options of :func:`solve_grid` (``heapflow.solve(..., method="grid")``).
GRID_OPTIONS = (
    "dx",
    "scheme",
    "cfl",
    "inflow",
    "n_record",
    "backend",
    "max_cell_updates",
)

#: Default ceiling on the work of one grid solve, cells x steps x h sub-steps: about
#: five minutes of the compiled kernels on one core (3e8 cell updates/s). A solve
#: that would need more is refused before it starts (``max_cell_updates`` raises it).
MAX_CELL_UPDATES = 1e11

#: Ceiling on the memory of one grid solve at its start [bytes]: the state, the work
#: arrays and every output profile (:func:`grid_bytes`). It is the command's memory
#: budget, :data:`heapflow.budget.BUDGET_BYTES`, which the whole command is also
#: checked against (:func:`check_grid_size`).
MAX_BYTES = BUDGET_BYTES


def grid_bytes(n_cells: int, n_out: int, runs: bool = False) -> float:
    """Memory of one grid solve at its start [bytes]: the state and work arrays (6
    rows of ``n_cells``) and ``n_out`` output profiles of r and h; 3 times that for
    the two runs of scheme "richardson" (``runs``)."""
    return 8.0 * n_cells * (6 + 2 * n_out) * (3.0 if runs else 1.0)


#: A pile is resolved by at least this many cells across its reach.
MIN_CELLS = 8

_PAPER_MODEL = Model()
_GUARD = 8  # empty cells kept between the foot's reach and the left end
_GAUSS = np.polynomial.legendre.leggauss(3)


# ----------------------------------------------------------------------- checks
def _check_positive(name: str, value, allowed: str) -> float:
    try:
        val = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a number; {allowed}") from None
    if not math.isfinite(val) or val <= 0.0:
        raise ValueError(f"{name} = {value!r}; {allowed}")
    return val


def _check_r0(values: np.ndarray, times: np.ndarray) -> None:
    bad = ~np.isfinite(values) | (values < 0.0)
    if bad.any():
        j = int(np.argmax(bad))
        raise ValueError(
            f"inflow r0(t) returned {float(values[j])!r} at t = {float(times[j])!r}; "
            "the inflow "
            "thickness must be finite and >= 0"
        )


# ----------------------------------------------------------------------- inflow
def _inflow_means(
    problem: Problem, inflow, edges: np.ndarray, power: int = 1
) -> np.ndarray:
    """Mean of r0 (``power`` 1, [L]) or of r0^2 (``power`` 2, [L^2]) over each
    interval of ``edges``.

    For the parameter inflows this is the exact cumulative integral, so the grains
    poured are exactly ``problem.poured`` (Eq. e2001); for a callable it is 3-point
    Gauss-Legendre on each step (exact for cubics), and the poured amount is reported
    with the same rule, so conservation is checked against what the scheme was
    actually given.
    """
    dt = np.diff(edges)
    if inflow is None:
        if power == 1:
            cum = problem.inflow.cumulative(edges)
        else:
            cum = _cumulative_square(problem.inflow, edges)
        return np.maximum(np.diff(cum) / dt, 0.0)
    nodes, weights = _GAUSS
    mid = 0.5 * (edges[1:] + edges[:-1])
    tq = mid[:, None] + 0.5 * dt[:, None] * nodes[None, :]
    vals = _call_inflow(inflow, tq.ravel()).reshape(tq.shape)
    return 0.5 * vals**power @ weights


def _interval_means(problem: Problem, inflow, a: np.ndarray, b: np.ndarray):
    """Mean of r0 [L] over each interval [a_j, b_j] (b_j > a_j), by the rule of
    :func:`_inflow_means` (the same arithmetic: the same numbers for the same
    intervals)."""
    dt = b - a
    if inflow is None:
        cum = problem.inflow.cumulative(np.concatenate((a, b)))
        return np.maximum((cum[a.size :] - cum[: a.size]) / dt, 0.0)
    nodes, weights = _GAUSS
    mid = 0.5 * (b + a)
    tq = mid[:, None] + 0.5 * dt[:, None] * nodes[None, :]
    vals = _call_inflow(inflow, tq.ravel()).reshape(tq.shape)
    return 0.5 * vals @ weights


def _call_inflow(inflow: Callable, t: np.ndarray) -> np.ndarray:
    """r0 at the times ``t`` [L] from a user callable, checked.

    The callable is tried on the whole array first and then, if that does not give
    an array shaped like ``t``, one float at a time. Whatever it raises or returns
    that is not a finite real r0 >= 0 becomes a ValueError naming the inflow.
    """
    try:
        out = _real_or_none(inflow(t))
    except Exception:
        out = None  # a function of a float only (math, if ...): one time at a time
    if out is None or out.shape != t.shape:
        vals = np.empty(t.shape)
        for j, tj in enumerate(t):
            raw = _call_user(inflow, float(tj))
            val = _real_or_none(raw)
            if val is None or val.size != 1:
                raise ValueError(
                    f"inflow callable returned {raw!r} at t = {float(tj)!r}; it "
                    "must return r0(t) [L] as one real number for a float t (or an "
                    "array shaped like t for an array)"
                )
            vals[j] = float(val.reshape(-1)[0])
        out = vals
    _check_r0(out, t)
    return out


def _call_user(inflow: Callable, t: float):
    try:
        return inflow(t)
    except Exception as exc:
        raise ValueError(
            f"inflow callable raised {type(exc).__name__}: {exc} (at t = {t!r})"
        ) from exc


def _real_or_none(raw) -> np.ndarray | None:
    # Strings convert to floats under np.asarray; an r0 given as text is a bug.
    if isinstance(raw, (str, bytes)):
        return None
    try:
        arr = np.asarray(raw)
    except Exception:
        return None
    if arr.dtype.kind not in "iuf":
        return None
    return arr.astype(float)


def check_grid_size(
    *,
    dx: float,
    default_dx: bool,
    length: float,
    n_cells: int,
    t_end: float,
    dt: float,
    substeps: int,
    n_out: int,
    max_cell_updates: float,
    runs: bool = False,
) -> None:
    """Refuse a grid that cannot resolve the pile, or that would not fit or end.

    Parameters
    ----------
    dx : float
        Cell width [L].
    default_dx : bool
        Whether dx was chosen by the solver (the messages then say so).
    length : float
        How far the pile can reach from the wall by t_end [L] (mass balance).
    n_cells : int
        Cells of the grid at the start.
    t_end, dt : float
        Final time and the (largest) step [T].
    substeps : int
        h sub-steps per step (1 for the Courant-limited schemes).
    n_out : int
        Output profiles kept.
    max_cell_updates : float
        Ceiling on cells x steps x sub-steps.
    runs : bool
        The two runs of scheme "richardson" (dx and dx / 2): 5 times the work and
        3 times the memory of one run on dx.

    Raises
    ------
    ValueError
        dx coarser than 1/8 of the reach; more than :data:`MAX_BYTES` of memory;
        more than ``max_cell_updates`` of work; and
        :class:`heapflow.budget.MemoryBudgetError` for a command that would exceed
        its memory budget.
    """
    what = f"the default dx = {dx:.3g}" if default_dx else f"dx = {dx!r}"
    if runs:
        what += " (with the dx/2 run of scheme 'richardson')"
    if not default_dx and length > 0.0 and length / dx < MIN_CELLS:
        raise ValueError(
            f"dx = {dx!r} is too coarse: the pile can reach {length:.3g} from the "
            f"wall by t_end = {t_end!r} (mass balance), so dx must be <= "
            f"{length / MIN_CELLS:.3g} (at least {MIN_CELLS} cells across it)"
        )
    need = grid_bytes(n_cells, n_out, runs)
    if need > MAX_BYTES:
        raise ValueError(
            f"{what} gives {n_cells:.3g} cells, which with {n_out} output times "
            f"need about {need / 2**30:.3g} GiB; at most {MAX_BYTES / 2**30:.0f} GiB "
            "is allowed: give a larger dx or fewer output times (t_eval; in a "
            "config, [solver] dx and [output] n_eval)"
        )
    # The whole command: the solve, the outputs assembled at its end (the padded r
    # and h and their sum), the recorded series, and what the command adds.
    check_solve(
        method="grid", n_t=n_out, n_x=n_cells, n_series=n_out, solver=need, transient=3
    )
    updates = float(n_cells) * math.ceil(t_end / dt) * max(substeps, 1)
    updates *= 5.0 if runs else 1.0
    if updates > max_cell_updates:
        raise ValueError(
            f"{what} needs about {updates:.2g} cell updates ({n_cells:.3g} cells, "
            f"{float(math.ceil(t_end / dt)):.3g} steps of {dt:.3g}, {substeps} "
            f"sub-steps each); max_cell_updates = {max_cell_updates:.3g} allows "
            "fewer: give a larger dx, a shorter t_end (in a config, [solver] dx and "
            "[output] t_end), or raise max_cell_updates"
        )


def check_n_record(n_record) -> int:
    """``n_record`` as an int >= 3 (an integral float is accepted, 3.7 is not)."""
    if isinstance(n_record, bool) or not isinstance(n_record, (int, float, np.number)):
        raise ValueError(f"n_record = {n_record!r}; an integer >= 3 is required")
    if not float(n_record).is_integer() or n_record < 3:
        raise ValueError(f"n_record = {n_record!r}; an integer >= 3 is required")
    return int(n_record)


def check_scheme(scheme, allowed) -> str:
    """``scheme`` as one of the names in ``allowed``."""
    if not isinstance(scheme, str) or scheme not in allowed:
        raise ValueError(
            f"scheme = {scheme!r}; allowed: {', '.join(map(repr, allowed))}"
        )
    return scheme


# ------------------------------------------------------------------------ grid
def _cell_means(problem: Problem, faces: np.ndarray) -> np.ndarray:
    """Exact cell averages of the initial piecewise-linear h(x, 0) [L].

    h = 0 beyond the first node (a vertical step if h > 0 there) and keeps the last
    value up to the wall (:meth:`heapflow.params.TablePile.breakpoints`).
    """
    return _profile_means(problem.initial_profile(), faces)


def _rolling_means(problem: Problem, faces: np.ndarray) -> np.ndarray:
    """Exact cell averages of the initial rolling layer r(x, 0) [L] (zero if none)."""
    nodes = problem.initial_rolling()
    if nodes is None:
        return np.zeros(faces.size - 1)
    return _profile_means(nodes, faces)


def _profile_means(nodes, faces: np.ndarray) -> np.ndarray:
    """Cell averages of a piecewise-linear profile given at nodes (x, y) [L]."""
    xs, hs = (np.asarray(a, dtype=float) for a in nodes)
    # Cumulative integral from -inf, C(x), at the nodes; h = 0 left of xs[0].
    seg = 0.5 * (hs[1:] + hs[:-1]) * np.diff(xs)
    c_nodes = np.concatenate(([0.0], np.cumsum(seg)))

    def cum(x):
        x = np.asarray(x, dtype=float)
        j = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, max(xs.size - 2, 0))
        if xs.size == 1:
            return np.where(x > xs[0], hs[0] * (x - xs[0]), 0.0)
        w = xs[j + 1] - xs[j]
        s = np.where(w > 0, (hs[j + 1] - hs[j]) / np.where(w > 0, w, 1.0), 0.0)
        dxl = np.clip(x - xs[j], 0.0, w)
        val = c_nodes[j] + hs[j] * dxl + 0.5 * s * dxl * dxl
        val = np.where(x > xs[-1], c_nodes[-1] + hs[-1] * (x - xs[-1]), val)
        return np.where(x <= xs[0], 0.0, val)

    return np.diff(cum(faces)) / np.diff(faces)


def _initial_extent(problem: Problem) -> float:
    """Distance [L] from the wall to where the initial pile (h + r) begins.

    The profiles are linear between nodes, so a pile whose first node with
    h + r > 0 is node j > 0 begins at node j - 1 (the foot of a critical pile is its
    first node, where h = 0); at node 0 itself it begins with a vertical step.
    """
    xs, hs = problem.initial_profile()
    rolling = problem.initial_rolling()
    if rolling is not None:
        hs = [h + r for h, r in zip(hs, rolling[1], strict=True)]
    first = next((j for j, h in enumerate(hs) if h > 0.0), None)
    if first is None:
        return 0.0
    return float(-xs[max(first - 1, 0)])


def check_initial_mass(problem: Problem, mass0: float) -> None:
    """Refuse a grid that does not hold the whole initial pile.

    The cell averages are exact integrals, so their sum equals the pile's mass to
    round-off unless the grid misses part of it; measured against itself, the mass
    defect would not show that.
    """
    want = problem.initial_mass()
    if abs(mass0 - want) > 1e-9 * max(want, 1e-300):
        raise ValueError(
            f"internal inconsistency: the grid holds {mass0!r} of the initial pile's "
            f"{want!r} grains; please report this case"
        )


def _domain_length(problem, t_end, poured_total, extent0) -> float:
    """Length [L] the pile can reach by t_end, from mass balance.

    The foot never moves faster than the rolling grains, v; and a pile of mass M
    spread with a static slope no gentler than the deposit slope
    a = v_u theta_f / (v + v_u) (Eq. e3) reaches at most sqrt(2 M / a) beyond the
    initial pile. The smaller bound, times a safety factor, is the first guess; the
    grid also grows ahead of the foot during the run, so a wrong guess costs time,
    never grains.
    """
    m = problem.material
    mass = problem.initial_mass() + poured_total
    reach = min(m.v * t_end, 1.5 * math.sqrt(2.0 * mass / deposit_slope(m)))
    return extent0 + reach


# ----------------------------------------------------------------------- pulses
#: Cells across the shortest inflow pulse (v tau / dx) at the default dx, per
#: scheme (richardson: on its output grid, its fine run has twice as many); set
#: from the measurements in docs/method.md, "Short inflow pulses".
PULSE_CELLS = {"characteristic": 20.0, "richardson": 16.0}
#: Fewer cells than this across a pulse's packet warn (the error in h is then
#: tens of percent of the grains in h; about 5 % at PULSE_CELLS).
WARN_CELLS = 5.0


def pulse_dx(pulses, v: float, scheme: str, t_end: float) -> float:
    """The dx [L] that resolves the shortest of ``pulses`` with ``scheme``.

    The characteristic schemes keep a packet's edges sharp: dx = v tau /
    :data:`PULSE_CELLS`. ``upwind`` and ``muscl`` smear it over about
    sqrt(dx v t): they resolve it only where that is below half its length,
    dx <= (v tau / 2)^2 / (v t_end).
    """
    tau = min(p.duration for p in pulses)
    if scheme in PULSE_CELLS:
        return v * tau / PULSE_CELLS[scheme]
    return (0.5 * v * tau) ** 2 / (v * t_end)


def _fit_default_dx(
    dx, length, t_end, v, vu, cfl, order, k, n_out, max_cell_updates, runs
) -> float:
    """The default dx, coarsened (if need be) until the run fits the work and
    memory ceilings that :func:`check_grid_size` applies."""
    for _ in range(60):
        n_cells = max(math.ceil(length / dx) + _GUARD, 2 * _GUARD)
        dt = cfl * dx / max(v, vu) if order > 0 else dx / v
        work = float(n_cells) * math.ceil(t_end / dt) * k * (5.0 if runs else 1.0)
        solver = grid_bytes(n_cells, n_out, runs)
        # The same two memory checks as check_grid_size: the solve and the command.
        command = estimate_solve(
            n_t=n_out,
            n_x=n_cells,
            n_series=n_out,
            solver=solver,
            transient=3,
            cmd=current_command(),
        )
        mem = max(solver, command) / MAX_BYTES
        grow = max(math.sqrt(work / max_cell_updates), mem)
        if grow <= 1.0:
            return dx
        dx *= 1.01 * grow
    return dx


def warn_unresolved(
    pulses, dx, v, scheme, t_end, default_dx, max_cell_updates, stacklevel=4
):
    """Warn (:class:`heapflow.ResolutionWarning`) if dx cannot resolve a pulse;
    ``stacklevel`` points the warning at the user's ``heapflow.solve`` call.

    It warns where the error is tens of percent (``docs/method.md``, "Short
    inflow pulses"): a packet shorter than :data:`WARN_CELLS` cells for the
    characteristic schemes, smeared over more than its own length,
    sqrt(dx v t_end) > v tau, for ``upwind`` and ``muscl``. The dx it names is the
    default's, :func:`pulse_dx`.
    """
    need = pulse_dx(pulses, v, scheme, t_end)
    tau = min(q.duration for q in pulses)
    if scheme in PULSE_CELLS:
        limit = v * tau / WARN_CELLS
    else:
        limit = (v * tau) ** 2 / (v * t_end)
    if dx <= limit * (1.0 + 1e-9):
        return
    p = min(pulses, key=lambda q: q.duration)
    what = f"the default dx = {dx:.3g}" if default_dx else f"dx = {dx!r}"
    why = (
        f" (the largest that fits max_cell_updates = {max_cell_updates:.3g} and "
        f"{MAX_BYTES / 2**30:.0f} GiB; raise max_cell_updates)"
        if default_dx and scheme in PULSE_CELLS
        else ""
    )
    extra = (
        ""
        if scheme in PULSE_CELLS
        else f"; scheme {scheme!r} smears a packet over about sqrt(dx v t), and "
        f"scheme 'characteristic' resolves it with dx <= "
        f"{pulse_dx(pulses, v, 'characteristic', t_end):.3g}"
    )
    warnings.warn(
        f"the inflow pulse at t = {p.start:.6g} lasts {p.duration:.3g} (r0 above "
        f"{p.base:.3g}), a packet {v * p.duration / dx:.3g} cells of {what} long"
        f"{why}: h is first order in dx against the packet's length there (tens "
        f"of percent at a few cells); dx <= {need:.3g} resolves it to about 5 % "
        f"with scheme {scheme!r}{extra}",
        ResolutionWarning,
        stacklevel=stacklevel,
    )


# ---------------------------------------------------------------------- solver
def solve_grid(
    problem: Problem,
    t_end: float,
    t_eval=None,
    *,
    dx: float | None = None,
    scheme: str = "characteristic",
    cfl: float | None = None,
    inflow: Callable[[np.ndarray], np.ndarray] | None = None,
    n_record: int = 2001,
    backend: str = "numba",
    max_cell_updates: float = MAX_CELL_UPDATES,
    _step_feet: bool = False,
    _half_steps: bool = False,
    _fine_h: bool = False,
) -> Solution:
    """Solve Eq. (e1) for ``problem`` on [0, t_end] with finite volumes.

    Parameters
    ----------
    problem : Problem
        Material, inflow and initial pile.
    t_end : float
        Final time [T], > 0.
    t_eval : array_like, optional
        Sorted output times [T] in [0, t_end]; default 101 equally spaced times.
    dx : float, optional
        Cell width [L], > 0. Default: the layer width L = (v + v_u) r0 / (v_u
        theta_f) (Eq. e8, with r0 the mean inflow) over 80 ("characteristic") or 40
        (the others), and at most 1/400 (1/200) of the expected extent of the pile;
        with a short pulse in a TableInflow (duration tau,
        :func:`heapflow.resolution.inflow_pulses`) also at most v tau / 20
        ("characteristic") or v tau / 16 ("richardson"). A dx that cannot resolve
        such a pulse (a given one, a default capped by ``max_cell_updates``, or
        any dx of "upwind" and "muscl", which smear it) warns with
        :class:`heapflow.ResolutionWarning`.
    scheme : {"characteristic", "richardson", "upwind", "muscl"}
        ``"characteristic"`` (default): r moves exactly one cell per step (dt =
        dx / v) and h follows its uphill characteristic by linear interpolation;
        first order everywhere, fronts included (``docs/method.md``).
        ``"richardson"``: the characteristic scheme on dx and on dx / 2,
        extrapolated (2 u_{dx/2} - u_dx on the dx grid; the foot of each run
        averaged over one cell-crossing time first; where v_u > v its runs move h
        by at most half a cell per sub-step); orders 0.8-2, and smaller errors
        than "characteristic" for the same work (cells x steps x sub-steps) from
        dx = L/40 in all the paper's cases (``docs/method.md``). Its dx is the
        output grid; the default is twice the characteristic one. The paper's
        model only.
        ``"upwind"``: first order, forward Euler. ``"muscl"``: MC-limited
        reconstruction of r, clipped limited slope of h, SSP-RK2; both smear a jump
        front, which costs accuracy after t1 in case (i).
    cfl : float, optional
        max(v, v_u) dt / dx; in (0, 1] for "upwind" (default 0.9), (0, 0.5] for
        "muscl" (default 0.5, the bound for r >= 0 within each stage). Not used by
        "characteristic" and "richardson" (only None or 1 are accepted there).
    inflow : callable, optional
        r0(t) [L] as a Python function of t [T], replacing ``problem.inflow`` (the
        Problem dataclass holds only the parameter inflows). NaN or negative values,
        non-numbers and exceptions it raises become a ValueError. The solution's
        ``problem.inflow`` is then a TableInflow through its values at up to 257
        times, so that a saved run still records the pouring history. It is a
        sketch: a feature shorter than its spacing (a brief pulse) is missed by it,
        and ``sol.problem.poured(t)`` can then differ from the grains the scheme
        was given, which are ``diagnostics["poured"]`` (3-point Gauss-Legendre on
        every step).
    n_record : int
        Number of equally spaced times at which the foot and h(0, t) are recorded
        for event detection (>= 3).
    backend : {"numba", "numpy"}
        The compiled kernels, or their NumPy twins (slow; for testing).
    max_cell_updates : float
        Ceiling on the work, cells x steps x sub-steps (default
        :data:`MAX_CELL_UPDATES`, about five minutes): a solve that needs more is
        refused before it starts, as is a dx coarser than 1/8 of the pile's reach
        or a grid that needs more than :data:`MAX_BYTES` of memory.
    _step_feet : bool
        Internal (scheme "richardson"): with "characteristic", also keep the foot
        after every full step and at t_end, as ``stats["step_t"]``,
        ``stats["step_front"]``.
    _half_steps : bool
        Internal (the dx run of scheme "richardson"): integrate a callable inflow
        over the halves of each step, the steps of the dx/2 run, so that both runs
        are given the very same grains.
    _fine_h : bool
        Internal (both runs of scheme "richardson"): h sub-steps of at most half a
        cell where v_u > v (:func:`fine_substeps`).

    Returns
    -------
    Solution
        ``x`` are the cell centres of the final grid, from a few cells left of the
        furthest foot to the wall; cells the pile had not reached yet hold
        r = h = 0 at earlier output times. ``stats["cell_updates"]`` counts the
        cells the steps swept (each step only the part the pile can reach).

    Raises
    ------
    ValueError
        For any option outside its range (nothing is computed then), and for a
        callable inflow that returns a bad value during the run (the run stops;
        nothing is returned).

    References
    ----------
    Dorogovtsev & Mendes, Phys. Rev. E 61, 2909 (2000), Eqs. (e1), (e2001).
    """
    if not isinstance(problem, Problem):
        raise ValueError(f"problem = {problem!r}; a heapflow.Problem is required")
    if problem.model != _PAPER_MODEL:
        # The options beyond the paper have their own driver (docs/beyond.md); the
        # paper's path below is left exactly as it was.
        from .models import solve_models

        return solve_models(
            problem, t_end, t_eval, dx=dx, scheme=scheme, cfl=cfl, inflow=inflow,
            n_record=n_record, backend=backend, max_cell_updates=max_cell_updates,
        )  # fmt: skip
    t_end, te = _check_times(t_end, t_eval)
    scheme = check_scheme(scheme, SCHEMES)
    order, cfl_max, cfl_default = SCHEMES[scheme]
    if order == 0 and cfl is not None and cfl != 1.0:
        raise ValueError(
            f"cfl = {cfl!r}; scheme {scheme!r} takes no cfl (its step is dx/v, "
            "v dt/dx = 1 exactly); leave cfl unset or choose scheme 'upwind' or "
            "'muscl'"
        )
    if cfl is None:
        cfl = cfl_default
    cfl = _check_positive("cfl", cfl, f"scheme {scheme!r} needs 0 < cfl <= {cfl_max}")
    if cfl > cfl_max:
        raise ValueError(f"cfl = {cfl!r}; scheme {scheme!r} needs 0 < cfl <= {cfl_max}")
    if inflow is not None and not callable(inflow):
        raise ValueError(f"inflow = {inflow!r}; a callable t -> r0(t) is required")
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend = {backend!r}; allowed: 'numba', 'numpy'")
    n_record = check_n_record(n_record)
    max_cell_updates = _check_positive(
        "max_cell_updates", max_cell_updates, "a ceiling > 0 on cells x steps"
    )
    if te is None:
        te = np.linspace(0.0, t_end, 101)

    mat = problem.material
    v, vu = mat.v, mat.v_u
    # --- the inflow over [0, t_end] (validated before anything is allocated)
    probe = np.linspace(0.0, t_end, 257)
    # r_scale, the r0 at which the typical grain is poured (the flux-weighted mean
    # of r0, int r0^2 dt / int r0 dt), sets the default dx through the layer width
    # (Eq. e8). The plain time mean would make dx tiny for an inflow that pours
    # briefly and then stops, and the run minutes long for nothing.
    if inflow is not None:
        probe_vals = _call_inflow(inflow, probe)
        poured_guess = v * float(np.trapezoid(probe_vals, probe))
        r_scale = float(probe_vals.max())
    else:
        poured_guess = float(problem.poured(t_end))
        span = np.array([0.0, t_end])
        mean1 = float(_inflow_means(problem, None, span)[0])
        mean2 = float(_inflow_means(problem, None, span, power=2)[0])
        r_scale = mean2 / mean1 if mean1 > 0.0 else 0.0
    extent0 = _initial_extent(problem)
    length = _domain_length(problem, t_end, poured_guess, extent0)
    # Short pulses of the inflow (a TableInflow that rises and falls back): the
    # packet a pulse pours is v tau long, and the grid must resolve it.
    pulses = []
    if inflow is None:
        total = problem.initial_mass() / v + float(problem.inflow.cumulative(t_end))
        pulses = inflow_pulses(problem.inflow, t_end, total)
    if pulses:
        # A packet runs at v and leaves a sheet behind it: the slope bound of the
        # reach does not hold, the speed bound does.
        length = max(length, extent0 + v * t_end)
    default_dx = dx is None
    if default_dx:
        # The characteristic scheme's step is dx / v, several times longer than
        # the Courant-limited ones: twice the resolution for about the same work.
        # Richardson's dx is that of its coarse run (its fine run has dx / 2).
        per = float(DEFAULT_CELLS_PER_LAYER)
        per /= 1.0 if scheme == "characteristic" else 2.0
        guesses = [length / (5.0 * per)] if length > 0 else []
        if r_scale > 0.0:
            guesses.append(layer_width(mat, r_scale) / per)
        if pulses and order == 0:
            guesses.append(pulse_dx(pulses, v, scheme, t_end))
        dx = min(guesses) if guesses else 1.0
    else:
        dx = _check_positive("dx", dx, "the cell width must be finite and > 0")
    substeps = fine_substeps if _fine_h or scheme == "richardson" else char_substeps
    k_check = substeps(vu / v) if order == 0 else 1
    if default_dx and pulses and order == 0:
        dx = _fit_default_dx(
            dx, length, t_end, v, vu, cfl, order, k_check, te.size,
            max_cell_updates, scheme == "richardson",
        )  # fmt: skip
    if pulses and not _step_feet:
        warn_unresolved(pulses, dx, v, scheme, t_end, default_dx, max_cell_updates)
    n_cells = max(math.ceil(length / dx) + _GUARD, 2 * _GUARD)
    dt_max = cfl * dx / max(v, vu) if order > 0 else dx / v
    check_grid_size(
        dx=dx,
        default_dx=default_dx,
        # A callable that was 0 at all 257 probe times tells nothing of the reach
        # (the grid grows as the pile spreads): only the initial pile then decides
        # whether dx is too coarse.
        length=extent0 if inflow is not None and poured_guess <= 0.0 else length,
        n_cells=n_cells,
        t_end=t_end,
        dt=dt_max,
        substeps=k_check,
        n_out=te.size,
        max_cell_updates=max_cell_updates,
        runs=scheme == "richardson",
    )
    if scheme == "richardson":
        from .richardson import solve_richardson

        return solve_richardson(
            problem, t_end, te, dx=dx, inflow=inflow, n_record=n_record,
            backend=backend, max_cell_updates=max_cell_updates,
        )  # fmt: skip

    kernels = _load_kernels(backend)
    t0_cpu, t0_wall = time.process_time(), time.perf_counter()

    # The grid is allocated for the mass-balance reach (the memory check counted
    # it) and grows to the left if the pile spreads further; each step sweeps only
    # the cells from a few left of the foot's reach to the wall (the cells further
    # left are bare bed), and the solution's grid ends a guard left of the
    # furthest foot.
    n_cells = max(n_cells, math.ceil(extent0 / dx) + 4 * _GUARD)
    faces = dx * (np.arange(-n_cells, 1, dtype=float))
    h = _cell_means(problem, faces)
    r = _rolling_means(problem, faces)
    mass0 = float((h.sum() + r.sum()) * dx)
    check_initial_mass(problem, mass0)

    stops = np.unique(np.concatenate((te, np.linspace(0.0, t_end, n_record))))
    is_out = np.isin(stops, te)
    march = _march_char if order == 0 else _march_gated
    res = march(
        kernels, problem, inflow, r, h, stops, is_out, dx=dx, dt_max=dt_max,
        order=order, k_full=substeps(vu / v) if order == 0 else 1,
        substeps=substeps, step_feet=_step_feet, half_steps=_half_steps,
    )  # fmt: skip
    cpu = time.process_time() - t0_cpu
    wall_s = time.perf_counter() - t0_wall
    n_final = res.n_final
    x = _centres(n_final, dx)
    R, H = res.R, res.H
    t_out = stops[is_out]
    total = (R.sum(axis=1) + H.sum(axis=1)) * dx
    poured_out = mass0 + np.asarray(res.out_poured)
    record_of_run = run_record(
        dx=dx,
        scheme=scheme,
        cfl=cfl,
        n_record=n_record,
        backend=backend,
        inflow=inflow,
        steps=res.steps,
        cells=n_final,
        cpu=cpu,
        wall=wall_s,
        grown=res.grown,
        dt_max=dt_max,
        h_substeps=substeps(vu / v) if order == 0 else 1,
    )
    record_of_run["stats"]["cell_updates"] = int(res.updates)
    if _step_feet and order == 0:
        # The full steps, and t_end (a partial step on a copy if it falls inside
        # one). Not the other record times: a partial step's foot is that of a
        # state the march never has (r moved by a fraction of a cell), off the
        # full steps' sequence by a fraction of a cell, and n_record = 20001
        # interleaved enough of them to move richardson's foot by 0.13 cells.
        st = np.concatenate(([0.0], res.step_t, stops[-1:]))
        sx = np.concatenate((res.rec_front[:1], res.step_x, res.rec_front[-1:]))
        st, keep = np.unique(st, return_index=True)
        record_of_run["stats"]["step_t"] = st
        record_of_run["stats"]["step_front"] = sx[keep]
    return assemble_solution(
        problem,
        x=x,
        t_out=t_out,
        R=R,
        H=H,
        front=np.asarray(res.out_front),
        total=total,
        poured=poured_out,
        records=(stops, res.rec_front, res.rec_wall),
        **record_of_run,
        message=f"grid solver ({scheme}) reached t_end = {t_end!r}",
        inflow=inflow,
        # A run inside scheme "richardson" (which finds the events once, on its
        # combined records) needs none of its own.
        find_events=not _step_feet,
    )


@dataclasses.dataclass
class _March:
    """What a march hands back to :func:`solve_grid` (internal)."""

    out_r: list
    out_h: list
    out_poured: list
    out_front: list
    rec_front: np.ndarray
    rec_wall: np.ndarray
    n_final: int
    steps: int
    updates: float
    grown: int
    step_t: np.ndarray
    step_x: np.ndarray
    R: np.ndarray | None = None
    H: np.ndarray | None = None


class _Grid:
    """The state r, h [L] on a grid that grows to the left, and where its pile is.

    ``lead`` is the first non-empty cell (``n`` if none): every cell left of it is
    bare bed. Growing adds at least as many cells as the grid has (so the copies
    cost O(final size) in all), and never moves a grain.
    """

    def __init__(self, kernels, r, h, dx, extra=()):
        self.kernels = kernels
        self.dx = dx
        self.r, self.h = r, h
        self.extra = list(extra)  # more fields that grow with r, h (arrival)
        self.lead = kernels.foot_from(r, h, 0, 1.0)[1]
        self.grown = 0
        self.lead_min = self.lead
        # Output rows as wide as the grid (the characteristic march), and the
        # first non-empty cell of each.
        self.rows: list[np.ndarray] = []
        self.row_lead = np.zeros(0, dtype=np.int64)

    @property
    def n(self) -> int:
        return self.r.size

    def make_room(self, cells: int) -> None:
        """Grow so that ``cells`` empty cells lie left of the lead, with a guard."""
        if self.lead >= cells:
            return
        add = max(self.n, cells - self.lead + _GUARD)
        pad = np.zeros(add)
        self.r = np.concatenate((pad, self.r))
        self.h = np.concatenate((pad, self.h))
        self.extra = [np.concatenate((pad, e)) for e in self.extra]
        self.rows = [
            np.concatenate((np.zeros((q.shape[0], add)), q), axis=1) for q in self.rows
        ]
        self.row_lead += add
        self.lead += add
        self.lead_min += add
        self.grown += 1

    def active(self) -> int:
        """First cell of the part that holds the pile, with a guard of bare bed."""
        return max(self.lead - 1 - _GUARD, 0)

    def record(self) -> tuple[float, float]:
        """(foot [L], h at the wall [L]) of the current state."""
        xf = self.kernels.foot_from(self.r, self.h, self.lead, self.dx)[0]
        return xf, float(1.5 * self.h[-1] - 0.5 * self.h[-2])

    def output(self, rr, hh, lo, poured, res) -> None:
        """Keep the state (rr, hh on cells lo ... n - 1) as an output."""
        res.out_r.append(rr.copy())
        res.out_h.append(hh.copy())
        res.out_poured.append(poured)
        xf, i = self.kernels.foot_from(rr, hh, 0, self.dx)
        res.out_front.append(xf)
        self.lead_min = min(self.lead_min, lo + i)


def _new_march(stops) -> _March:
    return _March(
        out_r=[], out_h=[], out_poured=[], out_front=[],
        rec_front=np.empty(stops.size), rec_wall=np.empty(stops.size),
        n_final=0, steps=0, updates=0.0, grown=0,
        step_t=np.empty(0), step_x=np.empty(0),
    )  # fmt: skip


def _finish(grid: _Grid, res: _March) -> _March:
    """The final grid: from a guard left of the furthest foot to the wall; the
    outputs on it (``res.R``, ``res.H``)."""
    lead = min(grid.lead_min, grid.lead, int(np.min(grid.row_lead, initial=grid.n)))
    res.n_final = max([grid.n - max(lead - _GUARD, 0), *(a.size for a in res.out_r)])
    if grid.rows:
        cut = grid.n - res.n_final
        # A view of the rows (a copy costs as much as the event detection of a
        # short run) unless it would keep more than _VIEW_WASTE bytes of cells the
        # pile never reached alive with the solution.
        if 16.0 * cut * grid.rows[0].shape[0] <= _VIEW_WASTE:
            res.R, res.H = (q[:, cut:] for q in grid.rows)
        else:
            res.R, res.H = (np.ascontiguousarray(q[:, cut:]) for q in grid.rows)
    else:
        res.R, res.H = pad_outputs(res.out_r, res.out_h, res.n_final)
    res.grown = grid.grown
    return res


#: Bytes of bare-bed cells (r and h of every output) that a solution may keep as
#: part of a view of the march's rows rather than be copied out of them.
_VIEW_WASTE = 64 * 2**20
#: Full characteristic steps whose inflows are computed at once (memory: 8 B each).
_BLOCK_STEPS = 2**18
#: Steps taken on one view of the grid: the view reaches this many cells beyond the
#: foot (the front's largest advance), so a long chunk between two stops does not
#: sweep the bare bed it has not reached yet.
_SUB_STEPS = 64


def _march_char(
    kernels, problem, inflow, r, h, stops, is_out, *, dx, dt_max, order, k_full,
    substeps, step_feet, half_steps,
) -> _March:  # fmt: skip
    """The characteristic march through ``stops`` (``stops[0] == 0``).

    Full steps of dx / v only, at the times k dt_max; a stop inside a step gets
    its records (and, at an output time, its state) from a partial step on a copy,
    so the march itself never takes a step with v dt/dx < 1 (which would smear a
    jump front). The stops between two outputs run in one kernel call
    (:func:`heapflow.grid._kernels.char_march`).
    """
    m = problem.material
    v, nu_u, th = m.v, m.v_u / m.v, m.theta_f
    grid = _Grid(kernels, r, h, dx)
    res = _new_march(stops)
    res.rec_front[0], res.rec_wall[0] = grid.record()
    ts = stops[1:]
    nf_all, t_full = np.empty(ts.size, dtype=np.int64), np.empty(ts.size)
    kernels.full_steps(ts, dt_max, nf_all, t_full)
    n_steps = np.cumsum(nf_all)
    t_prev = np.concatenate(([0.0], t_full[:-1]))
    rest = ts - t_full
    frac = np.where(rest > 1e-12 * dt_max, v * rest / dx, 0.0)
    k_rest = substeps_array(frac * nu_u, fine=substeps is fine_substeps)
    r_rest = np.zeros(ts.size)
    part = frac > 0.0
    a, b = t_full[part], ts[part]
    if half_steps and inflow is not None:
        # Split where the dx/2 run's last full step ends.
        mid = a + 0.5 * dt_max
        split = b > mid
        m1 = _interval_means(problem, inflow, a, np.where(split, mid, b))
        m2 = _interval_means(problem, inflow, np.where(split, mid, a), b)
        r_rest[part] = np.where(
            split, (0.5 * dt_max * m1 + (b - mid) * m2) / (b - a), m1
        )
    elif part.any():
        r_rest[part] = _interval_means(problem, inflow, a, b)
    wr, wh = np.empty(2 * k_full + 16), np.empty(2 * k_full + 16)
    # Outputs: rows as wide as the grid (grown with it), filled by the kernel.
    n_out = int(is_out.sum())
    grid.rows = [np.zeros((n_out, grid.n)), np.zeros((n_out, grid.n))]
    grid.row_lead = np.full(n_out, grid.n, dtype=np.int64)
    out_front = np.zeros(n_out)
    out_of = np.where(is_out[1:], np.cumsum(is_out)[1:] - 1, -1).astype(np.int64)
    out_poured = np.zeros(n_out)
    if is_out[0]:
        grid.rows[0][0], grid.rows[1][0] = grid.r, grid.h
        out_front[0], grid.row_lead[0] = kernels.foot_from(grid.r, grid.h, 0, dx)
    extra = np.where(frac > 0.0, v * rest * r_rest, 0.0)
    feet_t, feet_x = [], []
    poured = 0.0
    j = 0
    while j < ts.size:
        # A block of stops whose full steps' inflows are computed at once.
        k0 = int(n_steps[j - 1]) if j else 0
        je = int(np.searchsorted(n_steps, k0 + _BLOCK_STEPS, side="right"))
        je = max(je, j + 1)
        k1 = int(n_steps[je - 1])
        nfb = nf_all[j:je]
        # Step k of stop i ends at t_prev[i] + k dt_max, as each chunk's own steps.
        start = np.repeat(t_prev[j:je], nfb)
        k = np.arange(1, k1 - k0 + 1) - np.repeat(n_steps[j:je] - nfb - k0, nfb)
        edges = np.concatenate((t_prev[j : j + 1], start + dt_max * k))
        if k1 == k0:
            r_in = np.empty(0)
        elif half_steps and inflow is not None:
            m = np.arange(1, 2 * (k1 - k0) + 1)
            m = m - np.repeat(2 * (n_steps[j:je] - nfb - k0), 2 * nfb)
            halves = np.repeat(t_prev[j:je], 2 * nfb) + 0.5 * dt_max * m
            half = _inflow_means(
                problem, inflow, np.concatenate((t_prev[j : j + 1], halves))
            )
            r_in = 0.5 * (half[0::2] + half[1::2])
        else:
            r_in = _inflow_means(problem, inflow, edges)
        cum = np.concatenate(([0.0], np.cumsum(r_in))) * (v * dt_max)
        prev = np.concatenate(([k0], n_steps[j : je - 1]))
        first = (prev - k0).astype(np.int64)
        n_full = (n_steps[j:je] - prev).astype(np.int64)
        feet = np.empty(k1 - k0 if step_feet else 0)
        jb, s0 = j, 0
        while j < je:
            jj, s0, grid.lead, upd = kernels.char_march(
                grid.r, grid.h, grid.lead, _GUARD, _SUB_STEPS, r_in, first, n_full,
                frac[jb:je], r_rest[jb:je], k_rest[jb:je], j - jb, s0, je - jb,
                nu_u, th * dx, k_full, dx, res.rec_front[1 + jb : 1 + je],
                res.rec_wall[1 + jb : 1 + je], feet, wr, wh, out_of[jb:je],
                grid.rows[0], grid.rows[1], out_front, grid.row_lead,
            )  # fmt: skip
            res.updates += upd
            j = jb + int(jj)
            if j < je:
                grid.make_room(_SUB_STEPS + 1 + _GUARD)
        here = out_of[jb:je] >= 0
        got = poured + cum[n_steps[jb:je] - k0] + extra[jb:je]
        out_poured[out_of[jb:je][here]] = got[here]
        poured += cum[-1]
        if step_feet:
            feet_t.append(edges[1:])
            feet_x.append(feet)
        res.steps += k1 - k0
    if step_feet:
        res.step_t = np.concatenate(feet_t) if feet_t else np.empty(0)
        res.step_x = np.concatenate(feet_x) if feet_x else np.empty(0)
    res.out_front = list(out_front)
    res.out_poured = list(out_poured)
    return _finish(grid, res)


def _march_gated(
    kernels, problem, inflow, r, h, stops, is_out, *, dx, dt_max, order, k_full,
    substeps, step_feet, half_steps,
) -> _March:  # fmt: skip
    """The Courant-limited march (``upwind``, ``muscl``) through ``stops``.

    Each chunk between two stops takes the largest uniform dt <= dt_max. The
    arrival fractions (the part of each cell the front, moving at v, has crossed)
    gate the erosion (``kernels.gate_erosion``); grains rolling at t = 0 have
    arrived.
    """
    m = problem.material
    v, vu, th = m.v, m.v_u, m.theta_f
    grid = _Grid(kernels, r, h, dx, extra=[(r > 0.0).astype(float)])
    res = _new_march(stops)
    res.rec_front[0], res.rec_wall[0] = grid.record()
    if is_out[0]:
        lo = grid.active()
        grid.output(grid.r[lo:], grid.h[lo:], lo, 0.0, res)
    poured = 0.0
    # Each stage moves r by at most one cell (the face values are upwind).
    stages = 1 if order == 1 else 2
    work: list[np.ndarray] = []
    for j in range(1, stops.size):
        t_now, t_next = stops[j - 1], stops[j]
        n_steps = max(1, math.ceil((t_next - t_now) / dt_max * (1.0 - 1e-12)))
        dt = (t_next - t_now) / n_steps
        edges = t_now + dt * np.arange(n_steps + 1)
        edges[-1] = t_next
        r_in = _inflow_means(problem, inflow, edges)
        for s0 in range(0, n_steps, _SUB_STEPS):
            c = min(n_steps - s0, _SUB_STEPS)
            grid.make_room(stages * c + 1 + _GUARD)
            lo = grid.lead - stages * c - 1 - _GUARD
            if len(work) == 0 or work[0].size != grid.n:
                work = [np.empty(grid.n) for _ in range(4)]
            kernels.advance_gated(
                grid.r[lo:], grid.h[lo:], grid.extra[0][lo:], r_in[s0 : s0 + c],
                v * dt / dx, vu * dt / dx, th * dx, order, *(w[lo:] for w in work),
            )  # fmt: skip
            res.updates += float(c) * (grid.n - lo)
            grid.lead = kernels.foot_from(grid.r, grid.h, lo, dx)[1]
        poured += v * dt * float(r_in.sum())
        res.steps += n_steps
        res.rec_front[j], res.rec_wall[j] = grid.record()
        if is_out[j]:
            lo = grid.active()
            grid.output(grid.r[lo:], grid.h[lo:], lo, poured, res)
    return _finish(grid, res)


def run_record(
    *,
    dx,
    scheme,
    cfl,
    n_record,
    backend,
    inflow,
    steps,
    cells,
    cpu,
    wall,
    grown,
    dt_max,
    h_substeps=None,
) -> dict:
    """The ``options`` and ``stats`` of a grid run, as :func:`assemble_solution`
    takes them (the drivers add their own entries). ``h_substeps``: the h sub-steps
    of a full characteristic step, where it is fixed (1 for the Courant-limited
    schemes; not given where it varies from step to step)."""
    out = {
        "options": {
            "dx": dx,
            "scheme": scheme,
            "cfl": cfl,
            "n_record": n_record,
            "backend": backend,
            "inflow": "problem" if inflow is None else "callable",
        },
        "stats": {
            "steps": steps,
            "cells": cells,
            "cell_updates": int(steps) * cells,
            "cpu_time": cpu,
            "wall_time": wall,
            "grown": grown,
            "dt_max": dt_max,
        },
    }
    if h_substeps is not None:
        out["stats"]["h_substeps"] = int(h_substeps)
    return out


def assemble_solution(
    problem,
    *,
    x,
    t_out,
    R,
    H,
    front,
    total,
    poured,
    records,
    options,
    stats,
    message,
    inflow=None,
    find_events=True,
) -> Solution:
    """The grid drivers' :class:`Solution`: outputs, diagnostics, events, stats.

    ``total`` and ``poured`` are the grains [L^2] (area-weighted volumes for the
    cone) at the output times; ``records`` the recorded (t, foot, wall height) that
    the events are detected from. A callable ``inflow`` cannot be stored: the
    solution's problem holds it as a :class:`~heapflow.params.TableInflow` through
    its values at up to 257 of the record times, so that a saved run still says
    how it was poured. That table is a sketch of the callable (a pulse between two
    of its times is lost); the grains actually poured are ``poured``.
    ``find_events=False`` leaves ``events`` empty (for a caller that finds them).
    """
    rec_t, rec_front, rec_wall = (np.array(a) for a in records)
    if inflow is not None:
        idx = np.unique(
            np.linspace(0, rec_t.size - 1, min(rec_t.size, 257)).astype(int)
        )
        ts = rec_t[idx]
        sampled = TableInflow(t=tuple(ts), r0=tuple(_call_inflow(inflow, ts)))
        problem = dataclasses.replace(problem, inflow=sampled)
    return Solution(
        t=t_out,
        x=x,
        r=R,
        h=H,
        front=front,
        events=_events(rec_t, rec_front, rec_wall) if find_events else (),
        diagnostics={
            "wall_height": wall_extrapolate(H),
            "total": total,
            "poured": poured,
            "mass_defect": total - poured,
        },
        problem=problem,
        method="grid",
        options=options,
        status=0,
        message=message,
        stats={
            **stats,
            "record_t": rec_t,
            "record_front": rec_front,
            "record_wall": rec_wall,
        },
    )


def pad_outputs(out_r, out_h, n_final: int) -> tuple[np.ndarray, np.ndarray]:
    """Stack the output states into (n_t, n_final) arrays.

    The grid only ever grows to the left, so an earlier, shorter state is the right
    end of the final grid; the cells added later held r = h = 0 then.
    """
    R = np.zeros((len(out_r), n_final))
    H = np.zeros((len(out_h), n_final))
    for j, (rr, hh) in enumerate(zip(out_r, out_h, strict=True)):
        R[j, n_final - rr.size :] = rr
        H[j, n_final - hh.size :] = hh
    return R, H


def char_substeps(nu_u: float) -> int:
    """Sub-steps k for h's characteristic shift of ``nu_u`` cells per step.

    Each sub-step moves h by s = nu_u / k <= 0.9 of a cell, so its information
    climbs at most one cell at a time, as it arrives at the front (a larger shift
    samples the deposit laid down behind the front only every nu_u cells: a staircase
    in h with that period, and a noisy r). And s is kept at least 0.2 of a cell
    away from a whole cell: r moves exactly one cell per step, and an exact shift of
    h too would split the grid into two interleaved sublattices that never exchange
    information (the odd-even staircase of pitfall 3).
    """
    k = max(1, math.ceil(nu_u / 0.9))
    # s = nu_u / k <= 0.9, so the only whole cell it can be near is 1: in (0.8, 0.9]
    # it is within 0.2 of it, and the fewest sub-steps that move away have s <= 0.8.
    if nu_u / k > 0.8:
        k = math.ceil(nu_u / 0.8)
    return k


def fine_substeps(nu_u: float) -> int:
    """Sub-steps of the runs of scheme "richardson": as :func:`char_substeps`, but
    where h climbs more than one cell per step (v_u > v) each sub-step moves it by
    at most half a cell, s = nu_u / k <= 1/2.

    Why only there, and why at all (docs/method.md, "Richardson"): with v_u > v the
    characteristic error while a break climbs to the wall is not yet C dx at
    coarse dx (its L1(h) / dx grows by 36 % from L/80 to L/320 in case (i) with
    v_u = v/0.3 and the default k = 5, by 19 % with k = 7), and the extrapolation
    cancels only the C dx part: with k = 7 it is 2x more accurate for 1.4x the
    work. For one run the gain about pays for the extra sub-steps, and for
    v_u <= v more sub-steps than the default make the error larger (s = 1/4
    against 1/2: 1.2-1.35x in case (i)).
    """
    k = char_substeps(nu_u)
    if nu_u > 1.0:
        k = max(k, math.ceil(2.0 * nu_u * (1.0 - 1e-12)))
    return k


def substeps_array(nu_u: np.ndarray, fine: bool = False) -> np.ndarray:
    """:func:`char_substeps` (``fine``: :func:`fine_substeps`) of every element of
    ``nu_u`` at once, as int64; 1 where nu_u <= 0."""
    nu = np.asarray(nu_u, dtype=float)
    k = np.maximum(1.0, np.ceil(nu / 0.9))
    k = np.where(nu / k > 0.8, np.ceil(nu / 0.8), k)
    if fine:
        k = np.where(nu > 1.0, np.maximum(k, np.ceil(2.0 * nu * (1.0 - 1e-12))), k)
    return np.maximum(k, 1.0).astype(np.int64)


def _centres(n: int, dx: float) -> np.ndarray:
    return -(n - np.arange(n) - 0.5) * dx


def _events(t, front, wall) -> tuple[Event, ...]:
    """Front and wall-height kinks as events, sorted in time, labelled
    ``"front kink n"`` and ``"wall kink n"`` (n = 1, 2, ... in time order per kind;
    :func:`heapflow.events.paper_labels` maps them to the paper's t1, t2, ... in
    case (i))."""
    out = [
        Event(t=tk, x=xk, kind=EventKind.FRONT_KINK, label=f"front kink {n}")
        for n, (tk, xk) in enumerate(kinks(t, front), start=1)
    ]
    out += [
        Event(t=tk, x=0.0, kind=EventKind.WALL_KINK, label=f"wall kink {n}")
        for n, (tk, _) in enumerate(kinks(t, wall), start=1)
    ]
    out.sort(key=lambda e: e.t)
    return tuple(out)


def _load_kernels(backend: str):
    if backend == "numpy":
        from . import _reference

        return _reference
    from . import _kernels

    return _kernels
