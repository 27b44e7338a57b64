"""The explorer's logic in plain Python: page values -> Problem -> Solution -> views.

Nothing here imports Panel or Bokeh, so every number the page shows can be tested
without a browser. The page (:mod:`heapflow.web.app`) only reads widgets into a
:class:`Scenario`, asks an :class:`ExplorerModel` for a :class:`Result` (cached per
scenario) and for a :class:`Frame` at the slider time, and draws what it is given.

- :class:`Scenario`: the values of the page's controls (plain, hashable, unvalidated);
  :meth:`Scenario.problem` and :meth:`Scenario.config` build and validate the library's
  objects and raise the library's ``ValueError`` on a bad value.
- :class:`ExplorerModel`: solve (cached), the (t, x) diagram and slope data, the
  headline numbers (solver against closed form), the state at any time, and the
  downloads (``heapflow run`` TOML text, NetCDF bytes).

Times in [T], positions, heights and thicknesses in [L], speeds in [L/T].
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import Config, OutputSpec, SolverSpec, to_toml
from ..events import _FRONT_BENDS, Event, EventKind, paper_labels
from ..params import (
    ConstantInflow,
    CriticalPile,
    EmptyBed,
    LinearInflow,
    Material,
    Problem,
    TableInflow,
    TablePile,
)
from ..profiles import PiecewiseLinear
from ..solution import Solution

__all__ = [
    "CACHE_BYTES",
    "CASES",
    "INFLOWS",
    "METHODS",
    "ExplorerModel",
    "Frame",
    "Headline",
    "Result",
    "Scenario",
    "format_table",
    "parse_table",
    "result_nbytes",
]

CASES = ("empty", "critical", "table")
INFLOWS = ("constant", "linear", "table")
METHODS = ("exact", "grid")

_MATERIAL = Material()
_CONSTANT = ConstantInflow()
_LINEAR = LinearInflow()
_CRITICAL = CriticalPile()
_TABLE_INFLOW = TableInflow()

# The explorer's presets for the two tables. They are examples to edit, not physical
# defaults: a ramp of three slopes (gentle, critical, gentle) that the exact solver
# follows to t_max, and an inflow that doubles after t = 2.
PILE_PRESET = ((-1.0, -0.6, -0.3, 0.0), (0.0, 0.1, 0.25, 0.3))
INFLOW_PRESET = ((0.0, 2.0, 2.5), (0.1, 0.1, 0.2))

#: Frames of the time slider; frame i is at t = t_max i / N_FRAMES.
N_FRAMES = 200
#: Instants sampled for the (t, x) diagram and the slopes of an exact run.
N_SAMPLES = 400
#: The explorer's default final time [T]: about five layers of case (i) at r0 = 0.1.
T_MAX = 6.0
#: Most bytes of arrays the result cache holds (:func:`result_nbytes` summed).
#: Each solve is checked against the memory budget (:mod:`heapflow.budget`) as
#: holding this much besides, so a full cache and a new solve fit the budget.
CACHE_BYTES = 1 * 2**30
#: The page's names of the inputs to reduce, for the budget's message.
_BUDGET_KEYS = {"dx": "a larger dx", "t_end": "a shorter t_max"}


# ---------------------------------------------------------------------- tables
def parse_table(text: str, names: tuple[str, str]) -> tuple[tuple[float, ...], ...]:
    """Parse two columns of numbers, one ``a, b`` pair per line.

    Commas, semicolons, tabs or spaces separate the columns; blank lines and lines
    starting with ``#`` are skipped.

    Parameters
    ----------
    text : str
        The table as typed in the page.
    names : (str, str)
        Column names for the error messages, e.g. ``("x", "h")``.

    Returns
    -------
    (tuple of float, tuple of float)
        The two columns.

    Raises
    ------
    ValueError
        A line that is not two numbers, or an empty table; the message names the line.
    """
    first: list[float] = []
    second: list[float] = []
    for n, line in enumerate(str(text).splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").replace(";", " ").split()
        try:
            values = [float(p) for p in parts]
        except ValueError:
            values = []
        if len(values) != 2:
            raise ValueError(
                f"table line {n}: {line!r} is not two numbers '{names[0]}, {names[1]}'"
            )
        first.append(values[0])
        second.append(values[1])
    if not first:
        raise ValueError(
            f"the table is empty; give one '{names[0]}, {names[1]}' pair per line"
        )
    return tuple(first), tuple(second)


def format_table(a: Sequence[float], b: Sequence[float]) -> str:
    """The inverse of :func:`parse_table`: one ``a, b`` line per node."""
    return "\n".join(f"{x:g}, {y:g}" for x, y in zip(a, b, strict=True))


# -------------------------------------------------------------------- scenario
@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    """The values of the page's controls. Hashable; validated only when used.

    Parameters
    ----------
    case : {"empty", "critical", "table"}
        Initial pile: :class:`EmptyBed`, :class:`CriticalPile` (``d``) or
        :class:`TablePile` (``pile_table``).
    inflow : {"constant", "linear", "table"}
        What is poured: :class:`ConstantInflow` (``r0``), :class:`LinearInflow`
        (``v0``) or :class:`TableInflow` (``inflow_table``).
    v, v_u : float
        Downhill speed of the rolling grains and uphill speed of the exchange
        fronts [L/T].
    theta_f : float
        Angle of repose (tangent) [-].
    r0 : float
        Constant input thickness [L].
    v0 : float
        Growth rate of the linear input [L/T].
    d : float
        Size of the critical pile [L].
    pile_table : str
        Nodes ``x, h`` of the table pile [L], one pair per line.
    inflow_table : str
        Nodes ``t, r0`` of the table inflow [T, L], one pair per line.
    t_max : float
        Final time [T].
    method : {"exact", "grid"}
        Solver.
    dx : float or None
        Cell width of the grid method [L]; None: the solver's default.
    """

    case: str = "empty"
    inflow: str = "constant"
    v: float = _MATERIAL.v
    v_u: float = _MATERIAL.v_u
    theta_f: float = _MATERIAL.theta_f
    r0: float = _CONSTANT.r0
    v0: float = _LINEAR.v0
    d: float = _CRITICAL.d
    pile_table: str = format_table(*PILE_PRESET)
    inflow_table: str = format_table(*INFLOW_PRESET)
    t_max: float = T_MAX
    method: str = "exact"
    dx: float | None = None

    def _check_choice(self, name: str, allowed: tuple[str, ...]) -> None:
        value = getattr(self, name)
        if value not in allowed:
            raise ValueError(
                f"{name} = {value!r}; allowed: " + ", ".join(map(repr, allowed))
            )

    def problem(self) -> Problem:
        """The :class:`~heapflow.Problem` of these values.

        Raises
        ------
        ValueError
            The library's message for the first bad value.
        """
        self._check_choice("case", CASES)
        self._check_choice("inflow", INFLOWS)
        material = Material(v=self.v, v_u=self.v_u, theta_f=self.theta_f)
        if self.inflow == "constant":
            inflow = ConstantInflow(r0=self.r0)
        elif self.inflow == "linear":
            inflow = LinearInflow(v0=self.v0)
        else:
            t, r0 = parse_table(self.inflow_table, ("t", "r0"))
            inflow = TableInflow(t=t, r0=r0)
        if self.case == "empty":
            initial = EmptyBed()
        elif self.case == "critical":
            initial = CriticalPile(d=self.d)
        else:
            x, h = parse_table(self.pile_table, ("x", "h"))
            initial = TablePile(x=x, h=h)
        return Problem(material=material, inflow=inflow, initial=initial)

    def config(self) -> Config:
        """The ``heapflow run`` configuration of this scenario.

        The output keeps ``N_FRAMES + 1`` evenly spaced times, the frames of the page.

        Raises
        ------
        ValueError
            A bad value (the library's message).
        """
        self._check_choice("method", METHODS)
        problem = self.problem()
        try:
            # True is not a time: float(True) would quietly give t_max = 1.
            if isinstance(self.t_max, bool | str | bytes):
                raise TypeError
            t_end = float(self.t_max)
        except (TypeError, ValueError):
            t_end = math.nan
        if not (math.isfinite(t_end) and t_end > 0.0):
            # Named as on the page (t_max), not as OutputSpec.t_end.
            raise ValueError(
                f"t_max = {self.t_max!r} (the run's t_end); a finite number > 0 is "
                "required [T]"
            )
        solver = SolverSpec(
            method=self.method, dx=self.dx if self.method == "grid" else None
        )
        output = OutputSpec(t_end=t_end, n_eval=N_FRAMES + 1)
        return Config(
            material=problem.material,
            inflow=problem.inflow,
            initial=problem.initial,
            solver=solver,
            output=output,
        )

    @property
    def closed_form_case(self) -> str | None:
        """The paper's case these values are, or None: "i", "i'" or "ii"."""
        if self.case == "empty" and self.inflow == "constant":
            return "i"
        if self.case == "empty" and self.inflow == "linear":
            return "i'"
        if self.case == "critical" and self.inflow == "constant":
            return "ii"
        return None


# --------------------------------------------------------------------- results
@dataclass(frozen=True, slots=True)
class Headline:
    """One headline number: the solver's value beside the paper's closed form.

    Attributes
    ----------
    key : str
        Stable identifier (``"t1"``, ``"layer_width"``, ...), used by the page and
        its tests.
    name : str
        What it is, in words.
    symbol : str
        The paper's symbol (plain text).
    units : str
        ``"T"``, ``"L"``, ``"L/T"`` or ``"-"``.
    solver : float
        Measured on the solution (NaN if the solution does not show it).
    closed : float
        From :mod:`heapflow.exact` (NaN if the case has no closed form).
    """

    key: str
    name: str
    symbol: str
    units: str
    solver: float
    closed: float


@dataclass(frozen=True, slots=True)
class Frame:
    """The state at one slider time, ready to draw.

    Attributes
    ----------
    t : float
        Time [T] (for a grid run, the output time nearest the request).
    x_h, h : ndarray
        Polyline of the static height [L] (exact nodes for the exact method, cells for
        the grid), from the left end of the view to the wall.
    x_r, r : ndarray
        Polyline of the rolling thickness [L].
    x_s, s : ndarray
        Polyline of h + r [L].
    front : float
        Foot of the pile x_f(t) [L].
    front_speed : float
        dx_f/dt at t [L/T] (right derivative; negative = downhill).
    front_speed_closed : float
        The closed form's dx_f/dt at t, NaN without one.
    wall_height : float
        h(0, t) [L].
    """

    t: float
    x_h: np.ndarray
    h: np.ndarray
    x_r: np.ndarray
    r: np.ndarray
    x_s: np.ndarray
    s: np.ndarray
    front: float
    front_speed: float
    front_speed_closed: float
    wall_height: float


@dataclass(frozen=True, slots=True)
class Result:
    """A solved scenario and everything the page draws from it but the frame.

    Attributes
    ----------
    scenario : Scenario
    config : Config
    solution : Solution
    closed : object or None
        The closed form of :mod:`heapflow.exact`, for the paper's cases.
    times : ndarray, shape (N_FRAMES + 1,)
        Frame times [T].
    x_lo : float
        Left end of the views [L] (beyond the furthest front).
    y_max : float
        Largest h + r over the run [L].
    front_t, front_x : ndarray
        The front trajectory [T], [L] (dense for the exact method).
    breaks_r, breaks_h : (ndarray, ndarray)
        (t, x) of the interior breaks of r and of h [T], [L]: the break lines.
    image : ndarray, shape (n_t, n_x)
        r on the output grid (rows: ``solution.t``, columns: ``solution.x``) [L].
    slopes_h, slopes_s : (ndarray, ndarray)
        (t, slope / theta_f) of each straight piece of h and of h + r [T], [-].
    events : tuple of (str, Event)
        The solution's events with the paper's label where it has one.
    headline : tuple of Headline
    """

    scenario: Scenario
    config: Config
    solution: Solution
    closed: object | None
    times: np.ndarray
    x_lo: float
    y_max: float
    front_t: np.ndarray
    front_x: np.ndarray
    breaks_r: tuple[np.ndarray, np.ndarray]
    breaks_h: tuple[np.ndarray, np.ndarray]
    image: np.ndarray
    slopes_h: tuple[np.ndarray, np.ndarray]
    slopes_s: tuple[np.ndarray, np.ndarray]
    events: tuple[tuple[str, Event], ...]
    headline: tuple[Headline, ...]


# --------------------------------------------------------------- helpers (pure)
def foot(total: PiecewiseLinear) -> float:
    """Foot of the pile [L]: where h + r first becomes positive, going uphill.

    The node before the first positive node (for a jump, the same x).
    """
    y = np.asarray(total.y)
    pos = np.flatnonzero(y > 0.0)
    if pos.size == 0:
        return float(total.x[-1])
    i = int(pos[0])
    return float(total.x[max(i - 1, 0)])


def _polyline(prof: PiecewiseLinear, x_lo: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes of a profile, extended to the left end of the view and to the wall."""
    x, y = np.asarray(prof.x), np.asarray(prof.y)
    if x[0] > x_lo:
        x, y = np.concatenate(([x_lo], x)), np.concatenate(([y[0]], y))
    if x[-1] < 0.0:
        x, y = np.concatenate((x, [0.0])), np.concatenate((y, [y[-1]]))
    return x, y


def _closed_form(scenario: Scenario, problem: Problem):
    from .. import exact

    case = scenario.closed_form_case
    mat = problem.material
    if case == "i" and problem.inflow.r0 > 0:
        return exact.empty_constant(mat, problem.inflow)
    if case == "ii" and problem.inflow.r0 > 0 and problem.initial.d > 0:
        return exact.critical_pile(mat, problem.inflow, problem.initial)
    if case == "i'":
        return exact.empty_linear(mat, problem.inflow)
    return None


# ----------------------------------------------------------------------- model
class ExplorerModel:
    """Scenario -> Result (cached) -> Frame, headline numbers and downloads.

    Parameters
    ----------
    cache_size : int
        Most solved scenarios kept (least recently used dropped first).
    cache_bytes : int
        Most bytes of arrays the kept results hold together (:func:`result_nbytes`);
        the least recently used are dropped first, and a result larger than this
        alone is returned but not kept.
    """

    def __init__(self, cache_size: int = 32, cache_bytes: int = CACHE_BYTES) -> None:
        self.cache_size = int(cache_size)
        self.cache_bytes = int(cache_bytes)
        self._cache: OrderedDict[Scenario, Result] = OrderedDict()
        self._sizes: dict[Scenario, int] = {}

    @property
    def cached_bytes(self) -> int:
        """Bytes of arrays the cached results hold [bytes]."""
        return sum(self._sizes.values())

    # -------------------------------------------------------------- solving
    def result(self, scenario: Scenario) -> Result:
        """Solve ``scenario`` (or return the cached result).

        Raises
        ------
        ValueError
            A bad value, or a case the chosen solver refuses (the library's message).
        """
        hit = self._cache.get(scenario)
        if hit is not None:
            self._cache.move_to_end(scenario)
            return hit
        res = self._solve(scenario)
        size = result_nbytes(res)
        if size > self.cache_bytes or self.cache_size < 1:
            return res
        self._cache[scenario] = res
        self._sizes[scenario] = size
        while (
            len(self._cache) > self.cache_size or self.cached_bytes > self.cache_bytes
        ):
            old, _ = self._cache.popitem(last=False)
            del self._sizes[old]
        return res

    def _solve(self, scenario: Scenario) -> Result:
        from .. import budget
        from ..solve import solve

        config = scenario.config()
        problem = config.problem
        # Refused before it starts if it and a full cache would exceed the budget.
        with budget.command("the explorer", fixed=self.cache_bytes, keys=_BUDGET_KEYS):
            sol = solve(
                problem,
                config.output.t_end,
                method=config.solver.method,
                t_eval=config.output.t_eval(),
                **config.solver.options(),
            )
        closed = _closed_form(scenario, problem)
        t_end = float(config.output.t_end)
        times = np.linspace(0.0, t_end, N_FRAMES + 1)
        if sol.dense is not None:
            data = self._dense_views(sol, t_end)
        else:
            data = self._grid_views(sol)
        front_x = data["front_x"]
        xs0 = problem.initial_profile()[0]
        x_far = min(float(np.min(front_x)), float(min(xs0)), 0.0)
        x_lo = 1.05 * x_far if x_far < 0.0 else -1.0
        labels = paper_labels(sol.events, scenario.closed_form_case)
        events = tuple(zip(labels, sol.events, strict=True))
        res = Result(
            scenario=scenario,
            config=config,
            solution=sol,
            closed=closed,
            times=times,
            x_lo=x_lo,
            y_max=max(data["y_max"], 1e-12),
            front_t=data["front_t"],
            front_x=front_x,
            breaks_r=data["breaks_r"],
            breaks_h=data["breaks_h"],
            image=np.asarray(sol.r, dtype=float),
            slopes_h=data["slopes_h"],
            slopes_s=data["slopes_s"],
            events=events,
            headline=(),
        )
        return dataclasses.replace(res, headline=tuple(self._headline(res)))

    @staticmethod
    def _dense_views(sol: Solution, t_end: float) -> dict:
        """Front, breaks and slopes of an exact run from its dense output."""
        theta_f = sol.problem.material.theta_f
        tt = np.linspace(0.0, t_end, N_SAMPLES + 1)
        fx = np.empty(tt.size)
        br_t, br_x, bh_t, bh_x = [], [], [], []
        sh_t, sh_s, ss_t, ss_s = [], [], [], []
        y_max = 0.0
        for i, t in enumerate(tt):
            r, h = sol.sol(float(t))
            total = h + r
            xf = foot(total)
            fx[i] = xf
            y_max = max(y_max, float(np.max(total.y)))
            if i == 0:
                continue
            # Interior breaks: kinks and jumps strictly between the foot and the
            # wall. The ends of the merged straight pieces are exactly those; a
            # node where the slope does not change is no break.
            tol = 1e-9 * max(1.0, abs(xf))
            for prof, bt, bx in ((r, br_t, br_x), (h, bh_t, bh_x)):
                ends = [e for a, b, _ in prof.pieces() for e in (a, b)]
                nodes = np.unique(np.asarray(ends, dtype=float))
                nodes = nodes[(nodes > xf + tol) & (nodes < -tol)]
                bt.extend([t] * nodes.size)
                bx.extend(nodes.tolist())
            for prof, st, ss in ((h, sh_t, sh_s), (total, ss_t, ss_s)):
                for a, b, s in prof.pieces():
                    if b - a > tol and b > xf + tol:
                        st.append(t)
                        ss.append(s / theta_f)
        arr = np.asarray
        return {
            "front_t": tt,
            "front_x": fx,
            "breaks_r": (arr(br_t, float), arr(br_x, float)),
            "breaks_h": (arr(bh_t, float), arr(bh_x, float)),
            "slopes_h": (arr(sh_t, float), arr(sh_s, float)),
            "slopes_s": (arr(ss_t, float), arr(ss_s, float)),
            "y_max": y_max,
        }

    @staticmethod
    def _grid_views(sol: Solution) -> dict:
        """Front and slopes of a grid run from its output arrays (no break lines)."""
        from ..diagnostics import straight_pieces

        theta_f = sol.problem.material.theta_f
        x = np.asarray(sol.x, dtype=float)
        sh_t, sh_s, ss_t, ss_s = [], [], [], []
        for i, t in enumerate(np.asarray(sol.t, dtype=float)):
            if t <= 0.0:
                continue
            h = np.asarray(sol.h[i], dtype=float)
            s = h + np.asarray(sol.r[i], dtype=float)
            wet = np.flatnonzero(s > 0.0)
            if wet.size < 4:
                continue
            sl = slice(int(wet[0]) + 1, None)  # skip the partly filled foot cell
            for y, st, ss in ((h, sh_t, sh_s), (s, ss_t, ss_s)):
                for _, _, slope in straight_pieces(x[sl], y[sl], tol=0.02, min_cells=4):
                    st.append(t)
                    ss.append(slope / theta_f)
        arr = np.asarray
        empty = (np.zeros(0), np.zeros(0))
        return {
            "front_t": arr(sol.t, float),
            "front_x": arr(sol.front, float),
            "breaks_r": empty,
            "breaks_h": empty,
            "slopes_h": (arr(sh_t, float), arr(sh_s, float)),
            "slopes_s": (arr(ss_t, float), arr(ss_s, float)),
            "y_max": float(np.max(np.asarray(sol.h) + np.asarray(sol.r))),
        }

    # ---------------------------------------------------------------- frames
    def frame(self, result: Result, t: float) -> Frame:
        """The state at time ``t`` [T], from ``sol.sol(t)`` for an exact run.

        A grid run gives the output time nearest ``t``.
        """
        sol = result.solution
        t = float(t)
        if math.isnan(t):
            t = 0.0  # max/min below would keep a NaN, which sol.sol refuses
        t = float(min(max(t, 0.0), float(sol.t[-1])))
        closed = result.closed
        if sol.dense is not None:
            r, h = sol.sol(t)
            total = h + r
            xf = foot(total)
            x_h, hh = _polyline(h, result.x_lo)
            x_r, rr = _polyline(r, result.x_lo)
            x_s, ss = _polyline(total, result.x_lo)
            # Right derivative of the front: a small forward step, inside [0, t_end].
            dt = 1e-7 * float(sol.t[-1])
            t2 = min(t + dt, float(sol.t[-1]))
            t1 = t2 - dt
            r1, h1 = sol.sol(t1) if t1 != t else (r, h)
            r2, h2 = sol.sol(t2)
            speed = (foot(h2 + r2) - foot(h1 + r1)) / dt
            wall = float(h(0.0))
        else:
            i = int(np.argmin(np.abs(np.asarray(sol.t) - t)))
            t = float(sol.t[i])
            x = np.asarray(sol.x, dtype=float)
            x_h = x_r = x_s = x
            hh = np.asarray(sol.h[i], dtype=float)
            rr = np.asarray(sol.r[i], dtype=float)
            ss = hh + rr
            xf = float(sol.front[i])
            j = min(i, sol.t.size - 2)
            speed = float((sol.front[j + 1] - sol.front[j]) / (sol.t[j + 1] - sol.t[j]))
            wall = float(sol.diagnostics["wall_height"][i])
        closed_speed = math.nan
        if closed is not None:
            fs = closed.front_speed
            closed_speed = float(fs(t)) if callable(fs) else -float(fs)
        return Frame(
            t=t,
            x_h=x_h,
            h=hh,
            x_r=x_r,
            r=rr,
            x_s=x_s,
            s=ss,
            front=float(xf),
            front_speed=float(speed),
            front_speed_closed=closed_speed,
            wall_height=wall,
        )

    # -------------------------------------------------------------- headline
    def _headline(self, res: Result) -> list[Headline]:
        """Headline numbers: the solver's value and the paper's, side by side."""
        sc = res.scenario
        sol = res.solution
        problem = sol.problem
        mat = problem.material
        cf = res.closed
        case = sc.closed_form_case
        nan = math.nan
        by_label: dict[str, Event] = {}
        for label, e in res.events:
            if label and label not in by_label:
                by_label[label] = e
        out: list[Headline] = []

        def ev(label: str) -> float:
            e = by_label.get(label)
            return float(e.t) if e is not None else nan

        def wall_at(t: float) -> float:
            if not math.isfinite(t):
                return nan
            if sol.dense is not None:
                return float(sol.sol(t)[1](0.0))
            return float(np.interp(t, sol.t, sol.diagnostics["wall_height"]))

        t_end = float(sol.t[-1])
        if case == "i":
            names = {
                1: "jump at the front vanishes",
                2: "uphill breaks reach the wall",
                3: "a downhill break overtakes the front",
                4: "uphill breaks reach the wall",
            }
            for n, what in names.items():
                closed_t = float(cf.event_time(n)) if cf is not None else nan
                if math.isfinite(closed_t) and closed_t > t_end:
                    continue
                out.append(Headline(f"t{n}", what, f"t{n}", "T", ev(f"t{n}"), closed_t))
            # Eq. (e8): the front bends at x = -m L, m = 1, 2, ...
            xs = [0.0] + [float(e.x) for e in sol.events if e.kind in _FRONT_BENDS]
            width = float(-np.mean(np.diff(xs))) if len(xs) > 1 else nan
            out.append(
                Headline(
                    "layer_width",
                    "layer period (horizontal)",
                    "L",
                    "L",
                    width,
                    cf.layer_width if cf else nan,
                )
            )
            out.append(
                Headline(
                    "layer_thickness",
                    "wall height at t2",
                    "h(0, t2)",
                    "L",
                    wall_at(ev("t2")),
                    cf.layer_thickness if cf else nan,
                )
            )
        elif case == "ii":
            labels = ["t-1", "t0", "t1-", "t1", "t2-", "t2"]
            for lab in labels:
                closed_t = cf.event_time(lab) if cf is not None else nan
                if math.isfinite(closed_t) and closed_t > t_end:
                    continue
                out.append(
                    Headline(lab, _CASE_II_NAMES[lab], lab, "T", ev(lab), closed_t)
                )
            out.append(
                Headline(
                    "motionless_interval",
                    "motionless interval of the front",
                    "tau = t1 - t1-",
                    "T",
                    ev("t1") - ev("t1-"),
                    cf.motionless_interval if cf else nan,
                )
            )
            d = float(problem.initial.d)
            stops = [-d] + [
                float(e.x) for e in sol.events if e.kind is EventKind.FRONT_STOPS
            ]
            width = float(-np.mean(np.diff(stops))) if len(stops) > 1 else nan
            out.append(
                Headline(
                    "layer_width",
                    "layer period (horizontal)",
                    "L",
                    "L",
                    width,
                    cf.layer_width if cf else nan,
                )
            )
            out.append(
                Headline(
                    "critical_d",
                    "pile size above which t2- < t1",
                    "d*",
                    "L",
                    nan,
                    cf.critical_d if cf else nan,
                )
            )
        elif case == "i'":
            # The front moves at a constant speed: x_f = -v_d t.
            v_d = -float(res.front_x[-1]) / float(res.front_t[-1])
            out.append(
                Headline(
                    "front_speed",
                    "front speed (constant)",
                    "v_d",
                    "L/T",
                    v_d,
                    cf.front_speed,
                )
            )
            out.append(
                Headline(
                    "static_slope",
                    "static slope over theta_f",
                    "theta_h / theta_f",
                    "-",
                    _median(res.slopes_h[1]),
                    cf.static_slope / mat.theta_f,
                )
            )
        else:
            firsts = [(lab or e.kind.value, e) for lab, e in res.events[:3]]
            for i, (name, e) in enumerate(firsts, start=1):
                out.append(Headline(f"event{i}", name, f"event {i}", "T", e.t, nan))
            out.append(
                Headline(
                    "front_end",
                    "foot of the pile at t_max",
                    "x_f(t_max)",
                    "L",
                    float(res.front_x[-1]),
                    nan,
                )
            )
        from ..exact import empty_linear

        v0_star = empty_linear(mat, 1.0).critical_rate
        out.append(
            Headline(
                "v0_star",
                "critical growth rate of a linear input",
                "v0*",
                "L/T",
                nan,
                v0_star,
            )
        )
        defect = np.asarray(sol.diagnostics["mass_defect"], dtype=float)
        out.append(
            Headline(
                "mass_defect",
                "mass balance error (max over t)",
                "max |m - m_poured|",
                "L^2",
                float(np.max(np.abs(defect))) if defect.size else nan,
                0.0,
            )
        )
        return out

    # ------------------------------------------------------------- downloads
    def toml_text(self, scenario: Scenario) -> str:
        """The scenario as a commented ``heapflow run`` config (TOML).

        Raises
        ------
        ValueError
            A bad value.
        """
        body = to_toml(scenario.config(), comments=True)
        head = (
            "# heapflow run configuration, saved by `heapflow explore`.\n"
            "# Run it with:  heapflow run THIS.toml --out DIR\n\n"
        )
        return head + body

    def netcdf_bytes(self, result: Result) -> bytes:
        """The solution as NetCDF file contents (:func:`heapflow.io.save`)."""
        from ..io import save

        fd, name = tempfile.mkstemp(suffix=".nc", prefix="heapflow-explore-")
        os.close(fd)
        path = Path(name)
        try:
            save(result.solution, path)
            return path.read_bytes()
        finally:
            path.unlink(missing_ok=True)


_CASE_II_NAMES = {
    "t-1": "front reaches the foot of the pile",
    "t0": "first break reaches the wall",
    "t1-": "front stops",
    "t1": "front restarts",
    "t2-": "break reaches the wall",
    "t2": "break reaches the wall",
}


def result_nbytes(result: Result) -> int:
    """Bytes of the NumPy arrays a :class:`Result` holds, its solution's included
    (each array once, views counted as their base) [bytes].

    The exact method's dense output (the event-driven run's snapshots, Python
    objects) is not counted: in the explorer it is small beside the arrays."""
    seen: dict[int, int] = {}

    def add(obj) -> None:
        if isinstance(obj, np.ndarray):
            base = obj
            while isinstance(base.base, np.ndarray):
                base = base.base
            seen[id(base)] = base.nbytes
        elif isinstance(obj, tuple | list):
            for item in obj:
                add(item)
        elif isinstance(obj, Mapping):
            for item in obj.values():
                add(item)

    sol = result.solution
    for name in ("t", "x", "r", "h", "front", "diagnostics", "stats"):
        add(getattr(sol, name, None))
    for f in dataclasses.fields(result):
        if f.name not in ("solution", "scenario", "config", "closed"):
            add(getattr(result, f.name))
    return int(sum(seen.values()))


def _median(values: np.ndarray) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.median(values)) if values.size else math.nan
