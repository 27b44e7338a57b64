"""The paper's headline numbers, measured three ways, and ``report.html``.

:func:`headline_rows` lists each number with its closed-form value (from
:mod:`heapflow.exact`) and, where a solver is available, the value measured on a run
of the exact event-driven solver and of the grid solver. The measurements use only
what every :class:`heapflow.Solution` has (labelled events when present, and the
arrays ``t, x, h, r, front``), so the same code measures both methods. A solver
that is not there yet gives ``None``, printed as an em dash: no number is made up.
"""

from __future__ import annotations

import base64
import html
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import exact
from ..params import ConstantInflow, CriticalPile, EmptyBed, LinearInflow, Problem
from .data import PAPER, PaperParams

__all__ = [
    "Row",
    "available_methods",
    "headline_rows",
    "measure",
    "module_exists",
    "paper_problems",
    "render_html",
]

DASH = "\u2014"


def module_exists(name: str) -> bool:
    """True if module ``name`` can be imported (its parent packages too)."""
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def available_methods() -> dict[str, bool]:
    """Which solvers exist in this install: {"exact": bool, "grid": bool}."""
    return {
        "exact": module_exists("heapflow.tracking.solver"),
        "grid": module_exists("heapflow.grid.solver"),
    }


def paper_problems(params: PaperParams = PAPER) -> dict[str, tuple[Problem, float]]:
    """The three runs behind the table: (problem, t_end [T]) for each case."""
    mat = params.material
    ci = exact.empty_constant(mat, params.r0)
    cp = exact.critical_pile(mat, params.r0, params.d)
    v0s = exact.empty_linear(mat, 1.0).critical_rate
    return {
        "i": (
            Problem(
                material=mat, inflow=ConstantInflow(r0=params.r0), initial=EmptyBed()
            ),
            float(ci.event_time(7)),
        ),
        "i'": (
            Problem(material=mat, inflow=LinearInflow(v0=v0s), initial=EmptyBed()),
            1.0,
        ),
        "ii": (
            Problem(
                material=mat,
                inflow=ConstantInflow(r0=params.r0),
                initial=CriticalPile(d=params.d),
            ),
            cp.event_time("t3"),
        ),
    }


@dataclass(frozen=True, slots=True)
class Row:
    """One headline number.

    ``measure(sol)`` returns the value found on a Solution of case ``case``, or None
    if it cannot be measured there.
    """

    case: str
    name: str
    ref: str
    closed: float
    measure: Callable[[object], float | None]


# ------------------------------------------------------------------ measurements


def _event_time(sol, label: str) -> float | None:
    ts = [e.t for e in sol.events if e.label == label]
    return float(ts[0]) if ts else None


def _event_x(sol, label: str) -> float | None:
    xs = [e.x for e in sol.events if e.label == label]
    return float(xs[0]) if xs else None


def _fit_slope(sol, t: float, field: str, x_lo: float, x_hi: float) -> float | None:
    """Least-squares slope of h (or h + r) over x_lo < x < x_hi at the output time
    nearest ``t`` [-]."""
    i = int(np.argmin(np.abs(np.asarray(sol.t) - t)))
    x = np.asarray(sol.x)
    y = np.asarray(sol.h[i]) + (np.asarray(sol.r[i]) if field == "h+r" else 0.0)
    sel = (x > x_lo) & (x < x_hi)
    if sel.sum() < 3:
        return None
    return float(np.polyfit(x[sel], y[sel], 1)[0])


def _front_speed(sol, t_a: float, t_b: float) -> float | None:
    """Mean speed -dx_f/dt of the front on the middle 80 % of (t_a, t_b) [L/T]."""
    t = np.asarray(sol.t)
    lo, hi = t_a + 0.1 * (t_b - t_a), t_b - 0.1 * (t_b - t_a)
    sel = (t > lo) & (t < hi)
    if sel.sum() < 3:
        return None
    return float(-np.polyfit(t[sel], np.asarray(sol.front)[sel], 1)[0])


def _wall_height(sol, t: float) -> float:
    diag = getattr(sol, "diagnostics", {}) or {}
    wall = diag.get("wall_height")
    if wall is None:
        wall = np.asarray(sol.h)[:, int(np.argmax(sol.x))]
    return float(np.interp(t, sol.t, wall))


def _plateau(sol, x_s: float, tol: float) -> float | None:
    """Time the front spends within ``tol`` of ``x_s`` [T]."""
    t = np.asarray(sol.t)
    on = np.abs(np.asarray(sol.front) - x_s) <= tol
    if not on.any():
        return None
    idx = np.nonzero(on)[0]
    return float(t[idx[-1]] - t[idx[0]])


def measure(sol, row: Row) -> float | None:
    """The value of ``row`` on ``sol``, or None."""
    try:
        return row.measure(sol)
    except (ValueError, IndexError, KeyError):
        return None


def headline_rows(params: PaperParams = PAPER) -> list[Row]:
    """The table of the paper's headline numbers (closed-form values, measurers)."""
    mat = params.material
    v, vu, th = params.v, params.v_u, params.theta_f
    ci = exact.empty_constant(mat, params.r0)
    cp = exact.critical_pile(mat, params.r0, params.d)
    lin = exact.empty_linear(mat, 1.0)
    lw = ci.layer_width
    rows: list[Row] = []

    def tn(n):
        return float(ci.event_time(n))

    for n in range(1, 7):
        rows.append(
            Row(
                "i", f"t_{n}", "Eq. (e7)", tn(n), lambda s, n=n: _event_time(s, f"t{n}")
            )
        )
    for m in range(1, 4):
        rows.append(
            Row(
                "i",
                f"x_{m}",
                "Eq. (e8)",
                -m * lw,
                lambda s, m=m: _event_x(s, f"t{2 * m - 1}"),
            )
        )
    for m in range(1, 4):
        # On (t_{2m-2}, t_{2m-1}) the whole of h has slope m (Eq. e12).
        t_a = 0.0 if m == 1 else tn(2 * m - 2)
        t_s = 0.5 * (t_a + tn(2 * m - 1))

        def meas(s, t_s=t_s):
            xf = float(np.interp(t_s, s.t, s.front))
            val = _fit_slope(s, t_s, "h", 0.9 * xf, 0.1 * xf)
            return None if val is None else val / th

        rows.append(
            Row(
                "i",
                f"theta_h/theta_f (m={m})",
                "Eq. (e12)",
                float(ci.static_slope(m)) / th,
                meas,
            )
        )
    for m in range(1, 3):
        # Near the wall on (t_{2m-1}, t_{2m}), right of the uphill break (Eq. e131).
        t_s = 0.5 * (tn(2 * m - 1) + tn(2 * m))
        xb = vu * (t_s - tn(2 * m))

        def meas(s, t_s=t_s, xb=xb):
            val = _fit_slope(s, t_s, "h+r", 0.8 * xb, 0.1 * xb)
            return None if val is None else val / th

        rows.append(
            Row(
                "i",
                f"theta_h+r/theta_f wall (m={m})",
                "Eq. (e131)",
                float(ci.total_slope_wall(m)) / th,
                meas,
            )
        )
    rows.append(
        Row(
            "i",
            "layer width L",
            "Eq. (e8)",
            lw,
            lambda s: (
                _event_x(s, "t1") - _event_x(s, "t3")
                if _event_x(s, "t3") is not None
                else None
            ),
        )
    )
    rows.append(
        Row(
            "i",
            "layer thickness",
            "Eq. (e11)",
            ci.layer_thickness,
            lambda s: _wall_height(s, tn(4)) - _wall_height(s, tn(2)),
        )
    )
    rows.append(
        Row(
            "i",
            "v_d on (t_1, t_3)",
            "Eq. (e5005)",
            v * vu / (v + 2 * vu),
            lambda s: _front_speed(s, tn(1), tn(3)),
        )
    )
    rows.append(Row("i'", "v0*", "Eq. (i5)", lin.critical_rate, lambda s: None))
    rows.append(
        Row(
            "i'",
            "v_d at v0 = v0*",
            "Eq. (i5)",
            0.5 * v,
            lambda s: _front_speed(s, 0.0, float(s.t[-1])),
        )
    )
    tau = cp.motionless_interval
    x_s0 = -cp.d - cp.layer_width
    rows.append(
        Row(
            "ii",
            "motionless interval t_1 - t_1^-",
            "Eq. (e13004)",
            tau,
            lambda s: _plateau(s, x_s0, 1e-9 + 0.5 * float(np.min(np.diff(s.x)))),
        )
    )
    for lab in ("t-1", "t1-", "t0", "t2-", "t1", "t2", "t3-"):
        rows.append(
            Row(
                "ii",
                lab.replace("-", "^-") if lab != "t-1" else "t_-1",
                "Eqs. (e13001), (e13002)",
                cp.event_time(lab),
                lambda s, lab=lab: _event_time(s, lab),
            )
        )
    return rows


# -------------------------------------------------------------------------- html


def _num(x: float | None) -> str:
    return DASH if x is None else f"{x:.6g}"


def _diff(a: float | None, b: float) -> str:
    return DASH if a is None else f"{a - b:.2e}"


def render_html(
    figures: list[dict],
    rows: list[Row],
    measured: dict[str, dict[str, float | None] | None],
    movies: list[tuple[str, str]],
    params: PaperParams,
    notes: list[str],
) -> str:
    """The self-contained report: figures (PNG embedded), captions, the table.

    Parameters
    ----------
    figures : list of dict
        Each with ``n``, ``title``, ``caption``, ``png`` (bytes) and ``files``.
    rows : list of Row
    measured : dict
        ``measured[method][row.name + case]`` values, or ``measured[method] = None``
        when the method is not available.
    movies : list of (file name, caption)
    params : PaperParams
    notes : list of str
        Extra lines (timings, what was skipped).
    """
    esc = html.escape
    out = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<title>heapflow: Dorogovtsev &amp; Mendes, Figs. 1-7</title>",
        "<style>body{font-family:Georgia,serif;max-width:60em;margin:2em auto;"
        "padding:0 1em;line-height:1.45}img{max-width:100%;border:1px solid #ddd}"
        "table{border-collapse:collapse;font-size:0.9em}td,th{border:1px solid #ccc;"
        "padding:0.2em 0.5em;text-align:right}th{background:#f4f4f4}"
        "td.l{text-align:left}figure{margin:2em 0}figcaption{font-size:0.95em}"
        "code{font-size:0.9em}</style></head><body>",
        "<h1>Evolution of a sandpile in a thick flow regime: the figures</h1>",
        "<p>Dorogovtsev and Mendes, Phys. Rev. E 61, 2909 (2000), reproduced by "
        "<code>heapflow paper</code> from the closed forms of <code>heapflow.exact"
        "</code> (with the corrections of ERRATA.md).</p>",
        "<p>Parameters: "
        + ", ".join(f"{esc(k)} = {v:.6g}" for k, v in params.as_dict().items())
        + "</p>",
    ]
    for f in figures:
        b64 = base64.b64encode(f["png"]).decode("ascii")
        files = ", ".join(f"<a href='{esc(p)}'>{esc(p)}</a>" for p in f["files"])
        out.append(
            f"<figure id='fig{f['n']}'><img alt='Figure {f['n']}' "
            f"src='data:image/png;base64,{b64}'><figcaption><b>Fig. {f['n']}. "
            f"{esc(f['title'])}</b> {esc(f['caption'])} <i>Files: {files}</i>"
            "</figcaption></figure>"
        )
    if movies:
        out.append("<h2>Movies</h2><ul>")
        for name, cap in movies:
            out.append(f"<li><a href='{esc(name)}'>{esc(name)}</a>: {esc(cap)}</li>")
        out.append("</ul>")
    out.append("<h2>Headline numbers</h2>")
    out.append(
        "<p>Closed form: the formulas of the paper. Exact / grid: measured on a run "
        f"of <code>heapflow.solve(..., method=...)</code>; {DASH} where that solver "
        "is not available yet or the number cannot be measured on its output.</p>"
    )
    out.append(
        "<table><tr><th>case</th><th>quantity</th><th>source</th><th>closed form</th>"
        "<th>exact solver</th><th>exact - closed</th><th>grid solver</th>"
        "<th>grid - closed</th></tr>"
    )
    for row in rows:
        key = row.case + ":" + row.name
        vals = {}
        for method in ("exact", "grid"):
            table = measured.get(method)
            vals[method] = None if table is None else table.get(key)
        out.append(
            f"<tr><td class='l'>{esc(row.case)}</td><td class='l'>{esc(row.name)}</td>"
            f"<td class='l'>{esc(row.ref)}</td><td>{_num(row.closed)}</td>"
            f"<td>{_num(vals['exact'])}</td><td>{_diff(vals['exact'], row.closed)}</td>"
            f"<td>{_num(vals['grid'])}</td><td>{_diff(vals['grid'], row.closed)}</td>"
            "</tr>"
        )
    out.append("</table>")
    if notes:
        out.append("<h2>Notes</h2><ul>")
        out += [f"<li>{esc(n)}</li>" for n in notes]
        out.append("</ul>")
    out.append("</body></html>")
    return "\n".join(out)
