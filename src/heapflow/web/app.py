"""The explorer page: a thin Panel layout over :class:`.model.ExplorerModel`.

The widgets are read into a :class:`~heapflow.web.model.Scenario`; a change of any
of them solves (or fetches from the model's cache) and redraws everything; a move
of the time slider only evaluates the cached solution at the new time and sends the
profiles, which are a few dozen exact nodes. A ``ValueError`` from the library is
shown in a red box above the plots, and the page keeps the last good result.

Panel and Bokeh are imported here only; this module is loaded by ``heapflow
explore`` and never by ``import heapflow``.

The elements the tests read carry CSS classes ``hf-*`` and ``data-*`` attributes
with the full-precision values.
"""

from __future__ import annotations

import html
import io
import math
import sys

import numpy as np
import panel as pn
from bokeh.models import (
    ColumnDataSource,
    HoverTool,
    LinearColorMapper,
    Range1d,
    Span,
)
from bokeh.plotting import figure

from .model import N_FRAMES, ExplorerModel, Frame, Result, Scenario

__all__ = ["ExplorerApp", "create_app", "free_port", "serve"]

# Colours shared with heapflow.figures: sand for static grains, blue for rolling.
C_H = "#8c6d31"
C_H_FILL = "#e7d7a8"
C_R = "#1f5fa8"
C_TOTAL = "#555555"
C_FRONT = "black"
C_BREAK_H = "#b2182b"
C_BREAK_R = "#2166ac"
C_NOW = "#d95f02"

_CASE_LABELS = {
    "Empty bed": "empty",
    "Critical pile": "critical",
    "Table pile": "table",
}
_INFLOW_LABELS = {"Constant": "constant", "Linear": "linear", "Table": "table"}
_METHOD_LABELS = {"Exact": "exact", "Grid": "grid"}

_CSS = """
.hf-table { border-collapse: collapse; width: 100%; font-size: 13px; }
.hf-table th { text-align: left; font-weight: 600; color: #444;
  border-bottom: 2px solid #ccc; padding: 3px 6px; }
.hf-table td { border-bottom: 1px solid #eee; padding: 3px 6px; }
.hf-table td.num { text-align: right; font-variant-numeric: tabular-nums;
  font-family: ui-monospace, SFMono-Regular, Menlo, monospace; }
.hf-table tr.bad td.num.solver { color: #b2182b; }
.hf-muted { color: #888; }
.hf-now { font-size: 14px; line-height: 1.6; }
.hf-now b { font-variant-numeric: tabular-nums; }
"""


def _fmt(x: float, digits: int = 6) -> str:
    if x is None or not math.isfinite(x):
        return "—"
    return f"{x:.{digits}g}"


def _attr(x: float) -> str:
    return repr(float(x)) if x is not None and math.isfinite(x) else "nan"


def headline_html(result: Result) -> str:
    """The headline numbers as an HTML table (solver beside the closed form)."""
    rows = []
    for h in result.headline:
        both = math.isfinite(h.solver) and math.isfinite(h.closed)
        scale = max(abs(h.closed), 1e-300) if both else 1.0
        bad = (
            both and h.key != "mass_defect" and abs(h.solver - h.closed) > 1e-3 * scale
        )
        digits = 3 if h.key == "mass_defect" else 6
        rows.append(
            f'<tr class="hf-row{" bad" if bad else ""}" data-key="{h.key}" '
            f'data-solver="{_attr(h.solver)}" data-closed="{_attr(h.closed)}">'
            f"<td>{html.escape(h.name)}</td><td><i>{html.escape(h.symbol)}</i></td>"
            f'<td class="num solver">{_fmt(h.solver, digits)}</td>'
            f'<td class="num">{_fmt(h.closed, digits)}</td>'
            f'<td class="hf-muted">{html.escape(h.units)}</td></tr>'
        )
    method = result.config.solver.method
    head = (
        '<table class="hf-table hf-headline"><thead><tr><th>quantity</th>'
        f"<th>symbol</th><th>{method} solver</th><th>paper</th><th>units</th>"
        "</tr></thead><tbody>"
    )
    case = result.scenario.closed_form_case
    note = (
        f"Case ({case}) of the paper: the closed forms of heapflow.exact."
        if case
        else "Not one of the paper's cases: no closed form to compare with."
    )
    return head + "".join(rows) + f'</tbody></table><p class="hf-muted">{note}</p>'


def events_html(result: Result, limit: int = 60) -> str:
    """The solution's events as an HTML table."""
    rows = []
    for label, e in result.events[:limit]:
        rows.append(
            f'<tr><td>{html.escape(label) or "·"}</td><td class="num">{_fmt(e.t)}</td>'
            f'<td class="num">{_fmt(e.x)}</td><td>{html.escape(e.kind.value)}</td></tr>'
        )
    more = len(result.events) - limit
    tail = f'<p class="hf-muted">… and {more} more</p>' if more > 0 else ""
    if not rows:
        return '<p class="hf-muted">No events up to t_max.</p>'
    return (
        '<table class="hf-table hf-events"><thead><tr><th>label</th><th>t [T]</th>'
        "<th>x [L]</th><th>what happens</th></tr></thead><tbody>"
        + "".join(rows)
        + "</tbody></table>"
        + tail
    )


def now_html(frame: Frame) -> str:
    """The state at the slider time in one line."""
    closed = (
        f" (paper {_fmt(frame.front_speed_closed, 5)})"
        if math.isfinite(frame.front_speed_closed)
        else ""
    )
    return (
        f'<div class="hf-now" data-t="{_attr(frame.t)}" '
        f'data-front="{_attr(frame.front)}" '
        f'data-front-speed="{_attr(frame.front_speed)}" '
        f'data-front-speed-closed="{_attr(frame.front_speed_closed)}">'
        f"t = <b>{frame.t:.4f}</b> &nbsp;·&nbsp; foot x<sub>f</sub> = "
        f"<b>{_fmt(frame.front, 5)}</b> &nbsp;·&nbsp; front speed dx<sub>f</sub>/dt"
        f" = <b>{_fmt(frame.front_speed, 5)}</b>{closed} &nbsp;·&nbsp; wall height "
        f"h(0, t) = <b>{_fmt(frame.wall_height, 5)}</b></div>"
    )


class ExplorerApp:
    """One browser session of the explorer: widgets, plots and their callbacks.

    Parameters
    ----------
    model : ExplorerModel
        Shared by the sessions of a server (its cache too).
    """

    def __init__(self, model: ExplorerModel) -> None:
        self.model = model
        d = Scenario()
        self.result: Result | None = None
        w = pn.widgets
        self.case = w.RadioButtonGroup(
            name="Initial pile",
            options=list(_CASE_LABELS),
            value="Empty bed",
            button_type="primary",
            button_style="outline",
            css_classes=["hf-case"],
            sizing_mode="stretch_width",
        )
        self.d = w.FloatInput(
            name="d, size of the critical pile [L]",
            value=d.d,
            step=0.1,
            css_classes=["hf-d"],
        )
        self.pile_table = w.TextAreaInput(
            name="Table pile: x, h per line [L]",
            value=d.pile_table,
            height=110,
            css_classes=["hf-pile-table"],
        )
        self.inflow = w.RadioButtonGroup(
            name="Inflow",
            options=list(_INFLOW_LABELS),
            value="Constant",
            button_type="primary",
            button_style="outline",
            css_classes=["hf-inflow"],
            sizing_mode="stretch_width",
        )
        self.r0 = w.FloatInput(
            name="r0, input thickness [L]",
            value=d.r0,
            step=0.01,
            css_classes=["hf-r0"],
        )
        self.v0 = w.FloatInput(
            name="v0, growth rate of r(0, t) = v0 t [L/T]",
            value=d.v0,
            step=0.01,
            css_classes=["hf-v0"],
        )
        self.inflow_table = w.TextAreaInput(
            name="Table inflow: t, r0 per line [T, L]",
            value=d.inflow_table,
            height=90,
            css_classes=["hf-inflow-table"],
        )
        self.v = w.FloatInput(
            name="v [L/T]", value=d.v, step=0.1, css_classes=["hf-v"], width=135
        )
        self.v_u = w.FloatInput(
            name="v_u [L/T]", value=d.v_u, step=0.1, css_classes=["hf-v-u"], width=135
        )
        self.theta_f = w.FloatInput(
            name="θ_f [-]", value=d.theta_f, step=0.05, css_classes=["hf-theta-f"]
        )
        self.ratio = pn.pane.HTML("", css_classes=["hf-ratio"], margin=(0, 10))
        self.t_max = w.FloatInput(
            name="t_max, final time [T]",
            value=d.t_max,
            step=1.0,
            css_classes=["hf-t-max"],
        )
        self.method = w.RadioButtonGroup(
            name="Method",
            options=list(_METHOD_LABELS),
            value="Exact",
            button_type="success",
            button_style="outline",
            css_classes=["hf-method"],
            sizing_mode="stretch_width",
        )
        self.dx = w.FloatInput(
            name="dx, grid cell width [L] (empty: layer width / 80)",
            value=None,
            step=0.001,
            css_classes=["hf-dx"],
        )
        self.player = w.Player(
            name="time",
            start=0,
            end=N_FRAMES,
            value=N_FRAMES // 3,
            step=1,
            interval=60,
            loop_policy="once",
            show_loop_controls=False,
            show_value=False,
            visible_buttons=["first", "previous", "pause", "play", "next", "last"],
            css_classes=["hf-player"],
            sizing_mode="stretch_width",
            margin=(0, 10),
        )
        self.error = pn.pane.Alert(
            "",
            alert_type="danger",
            visible=False,
            css_classes=["hf-error"],
            sizing_mode="stretch_width",
        )
        self.now = pn.pane.HTML(
            "", css_classes=["hf-now-pane"], sizing_mode="stretch_width"
        )
        self.headline = pn.pane.HTML(
            "",
            css_classes=["hf-headline-pane"],
            stylesheets=[_CSS],
            sizing_mode="stretch_width",
        )
        self.events = pn.pane.HTML(
            "",
            css_classes=["hf-events-pane"],
            stylesheets=[_CSS],
            sizing_mode="stretch_width",
            max_height=260,
            styles={"overflow-y": "auto"},
        )
        self.status = pn.pane.HTML("", css_classes=["hf-status"], margin=(0, 10))
        self.download_config = w.FileDownload(
            callback=self._config_file,
            filename="heapflow_scenario.toml",
            label="Download config (TOML)",
            button_type="primary",
            css_classes=["hf-download-config"],
            sizing_mode="stretch_width",
        )
        self.download_data = w.FileDownload(
            callback=self._data_file,
            filename="heapflow_solution.nc",
            label="Download data (NetCDF)",
            button_type="primary",
            button_style="outline",
            css_classes=["hf-download-data"],
            sizing_mode="stretch_width",
        )
        self._build_plots()
        for widget in (
            self.case,
            self.d,
            self.pile_table,
            self.inflow,
            self.r0,
            self.v0,
            self.inflow_table,
            self.v,
            self.v_u,
            self.theta_f,
            self.t_max,
            self.method,
            self.dx,
        ):
            widget.param.watch(self._on_params, "value")
        self.player.param.watch(self._on_time, "value")
        self._sync_visibility()
        self._on_params()

    # ------------------------------------------------------------------ plots
    def _build_plots(self) -> None:
        tools = "pan,wheel_zoom,box_zoom,reset,save"
        self.src_h = ColumnDataSource({"x": [], "y": []})
        self.src_r = ColumnDataSource({"x": [], "y": []})
        self.src_s = ColumnDataSource({"x": [], "y": []})
        p = figure(
            title="Profiles at the slider time",
            height=330,
            sizing_mode="stretch_width",
            tools=tools,
            x_axis_label="position x [L]   (wall at x = 0, grains roll to the left)",
            y_axis_label="height, thickness [L]",
            name="profiles",
        )
        p.varea(x="x", y1=0.0, y2="y", source=self.src_h, color=C_H_FILL)
        p.line(
            "x",
            "y",
            source=self.src_h,
            color=C_H,
            line_width=2.5,
            legend_label="h, static",
        )
        p.line(
            "x",
            "y",
            source=self.src_s,
            color=C_TOTAL,
            line_width=1.5,
            line_dash="dashed",
            legend_label="h + r",
        )
        p.line(
            "x",
            "y",
            source=self.src_r,
            color=C_R,
            line_width=2.5,
            legend_label="r, rolling",
        )
        self.front_span = Span(
            location=0.0,
            dimension="height",
            line_color=C_FRONT,
            line_dash="dotted",
            line_width=1,
        )
        p.add_layout(self.front_span)
        p.legend.location = "top_left"
        p.x_range = Range1d(-1.0, 0.0)
        p.y_range = Range1d(0.0, 1.0)
        self.fig_profiles = p

        self.src_image = ColumnDataSource(
            {
                "image": [np.zeros((2, 2))],
                "x": [0.0],
                "y": [-1.0],
                "dw": [1.0],
                "dh": [1.0],
            }
        )
        self.src_front = ColumnDataSource({"t": [], "x": []})
        self.src_br = ColumnDataSource({"t": [], "x": []})
        self.src_bh = ColumnDataSource({"t": [], "x": []})
        self.src_ev = ColumnDataSource({"t": [], "x": [], "label": [], "kind": []})
        self.src_now = ColumnDataSource({"t": [0.0], "x": [0.0]})
        q = figure(
            title="(t, x) plane: rolling region (blue), front, break lines",
            height=330,
            sizing_mode="stretch_width",
            tools=tools,
            x_axis_label="time t [T]",
            y_axis_label="position x [L]",
            name="spacetime",
        )
        self.cmap = LinearColorMapper(
            palette="Blues256", low=0.0, high=1.0, low_color="white"
        )
        self.cmap.palette = list(reversed(self.cmap.palette))
        q.image(
            image="image",
            x="x",
            y="y",
            dw="dw",
            dh="dh",
            source=self.src_image,
            color_mapper=self.cmap,
            alpha=0.55,
        )
        q.scatter(
            "t",
            "x",
            source=self.src_br,
            size=2.5,
            color=C_BREAK_R,
            legend_label="breaks of r",
        )
        q.scatter(
            "t",
            "x",
            source=self.src_bh,
            size=2.5,
            color=C_BREAK_H,
            legend_label="breaks of h",
        )
        q.line(
            "t",
            "x",
            source=self.src_front,
            color=C_FRONT,
            line_width=2.5,
            legend_label="front x_f(t)",
        )
        ev = q.scatter(
            "t",
            "x",
            source=self.src_ev,
            size=8,
            marker="diamond",
            color="#333333",
            legend_label="events",
        )
        q.scatter("t", "x", source=self.src_now, size=10, color=C_NOW)
        q.add_tools(
            HoverTool(
                renderers=[ev],
                tooltips=[
                    ("", "@label"),
                    ("t", "@t{0.0000}"),
                    ("x", "@x{0.0000}"),
                    ("", "@kind"),
                ],
            )
        )
        self.time_span_q = Span(
            location=0.0, dimension="height", line_color=C_NOW, line_width=2
        )
        q.add_layout(self.time_span_q)
        _legend_above(q)
        q.x_range = Range1d(0.0, 1.0)
        q.y_range = Range1d(-1.0, 0.0)
        self.fig_spacetime = q

        self.src_sh = ColumnDataSource({"t": [], "s": []})
        self.src_ss = ColumnDataSource({"t": [], "s": []})
        s = figure(
            title="Slopes of the straight pieces, over θ_f",
            height=330,
            sizing_mode="stretch_width",
            tools=tools,
            x_axis_label="time t [T]",
            y_axis_label="slope / θ_f [-]",
            name="slopes",
        )
        s.add_layout(
            Span(
                location=1.0,
                dimension="width",
                line_color="#999999",
                line_dash="dotted",
            )
        )
        s.scatter(
            "t",
            "s",
            source=self.src_sh,
            size=2.5,
            color=C_H,
            legend_label="θ_h / θ_f (static)",
        )
        s.scatter(
            "t",
            "s",
            source=self.src_ss,
            size=2.5,
            color=C_R,
            legend_label="θ_(h+r) / θ_f",
        )
        self.time_span_s = Span(
            location=0.0, dimension="height", line_color=C_NOW, line_width=2
        )
        s.add_layout(self.time_span_s)
        _legend_above(s)
        s.x_range = Range1d(0.0, 1.0)
        self.fig_slopes = s

    # -------------------------------------------------------------- callbacks
    def scenario(self) -> Scenario:
        """The page's values as a :class:`Scenario` (not validated)."""
        return Scenario(
            case=_CASE_LABELS[self.case.value],
            inflow=_INFLOW_LABELS[self.inflow.value],
            v=_num(self.v.value),
            v_u=_num(self.v_u.value),
            theta_f=_num(self.theta_f.value),
            r0=_num(self.r0.value),
            v0=_num(self.v0.value),
            d=_num(self.d.value),
            pile_table=str(self.pile_table.value),
            inflow_table=str(self.inflow_table.value),
            t_max=_num(self.t_max.value),
            method=_METHOD_LABELS[self.method.value],
            dx=None if self.dx.value in (None, "") else _num(self.dx.value),
        )

    def _sync_visibility(self) -> None:
        case = _CASE_LABELS[self.case.value]
        inflow = _INFLOW_LABELS[self.inflow.value]
        self.d.visible = case == "critical"
        self.pile_table.visible = case == "table"
        self.r0.visible = inflow == "constant"
        self.v0.visible = inflow == "linear"
        self.inflow_table.visible = inflow == "table"
        self.dx.visible = self.method.value == "Grid"
        try:
            ratio = float(self.v.value) / float(self.v_u.value)
            self.ratio.object = f'<span class="hf-muted">v / v_u = {ratio:.4g}</span>'
        except (TypeError, ValueError, ZeroDivisionError):
            self.ratio.object = ""

    def _on_params(self, *events) -> None:
        self._sync_visibility()
        try:
            scenario = self.scenario()
            result = self.model.result(scenario)
        except Exception as exc:  # the page must survive anything the library raises
            msg = (
                str(exc)
                if isinstance(exc, ValueError)
                else f"{type(exc).__name__}: {exc}"
            )
            self.error.object = (
                f"**Not updated — {html.escape(msg)}**  \n"
                "The plots still show the last valid scenario."
            )
            self.error.visible = True
            return
        self.error.visible = False
        self.error.object = ""
        self.result = result
        self._draw_result(result)
        self._on_time()

    def _draw_result(self, res: Result) -> None:
        sol = res.solution
        t_end = float(sol.t[-1])
        x = np.asarray(sol.x, dtype=float)
        with pn.io.hold():
            self.fig_profiles.x_range.update(start=res.x_lo, end=0.0)
            self.fig_profiles.y_range.update(start=0.0, end=1.08 * res.y_max)
            r_max = float(np.max(res.image)) if res.image.size else 1.0
            # The largest r in mid blue, so the lines drawn on top stay readable.
            self.cmap.high = max(1.6 * r_max, 1e-12)
            self.src_image.data = {
                "image": [np.ascontiguousarray(res.image.T)],
                "x": [0.0],
                "y": [float(x[0])],
                "dw": [t_end],
                "dh": [float(x[-1] - x[0])],
            }
            self.src_front.data = {"t": res.front_t, "x": res.front_x}
            self.src_br.data = {"t": res.breaks_r[0], "x": res.breaks_r[1]}
            self.src_bh.data = {"t": res.breaks_h[0], "x": res.breaks_h[1]}
            self.src_ev.data = {
                "t": [e.t for _, e in res.events],
                "x": [e.x for _, e in res.events],
                "label": [lab for lab, _ in res.events],
                "kind": [e.kind.value for _, e in res.events],
            }
            self.fig_spacetime.x_range.update(start=0.0, end=t_end)
            self.fig_spacetime.y_range.update(start=res.x_lo, end=0.0)
            self.src_sh.data = {"t": res.slopes_h[0], "s": res.slopes_h[1]}
            self.src_ss.data = {"t": res.slopes_s[0], "s": res.slopes_s[1]}
            self.fig_slopes.x_range.update(start=0.0, end=t_end)
            self.headline.object = headline_html(res)
            self.events.object = events_html(res)
            stats = sol.stats
            cpu = stats.get("cpu_time")
            cpu_txt = f", {1e3 * float(cpu):.0f} ms CPU" if cpu is not None else ""
            self.status.object = (
                f'<span class="hf-muted">{sol.method} solver: {len(sol.events)} '
                f"events{cpu_txt}</span>"
            )

    def _on_time(self, *events) -> None:
        res = self.result
        if res is None:
            return
        t = float(res.times[int(self.player.value)])
        frame = self.model.frame(res, t)
        # One message to the browser for all of it.
        with pn.io.hold():
            self.src_h.data = {"x": frame.x_h, "y": frame.h}
            self.src_r.data = {"x": frame.x_r, "y": frame.r}
            self.src_s.data = {"x": frame.x_s, "y": frame.s}
            self.front_span.location = frame.front
            self.time_span_q.location = frame.t
            self.time_span_s.location = frame.t
            self.src_now.data = {"t": [frame.t], "x": [frame.front]}
            self.fig_profiles.title.text = f"Profiles at t = {frame.t:.4f}"
            self.now.object = now_html(frame)

    # -------------------------------------------------------------- downloads
    def _config_file(self) -> io.BytesIO:
        try:
            text = self.model.toml_text(self.scenario())
        except ValueError as exc:
            text = f"# heapflow explore: this scenario is not valid:\n# {exc}\n"
        return io.BytesIO(text.encode("utf-8"))

    def _data_file(self) -> io.BytesIO:
        if self.result is None:
            return io.BytesIO(b"")
        return io.BytesIO(self.model.netcdf_bytes(self.result))

    # ----------------------------------------------------------------- layout
    def layout(self):
        """The page: controls in the sidebar, plots and numbers in the main area."""
        md = pn.pane.Markdown
        sidebar = [
            md("#### Initial pile", margin=(0, 10)),
            self.case,
            self.d,
            self.pile_table,
            md("#### Inflow at the wall", margin=(0, 10)),
            self.inflow,
            self.r0,
            self.v0,
            self.inflow_table,
            md("#### Material", margin=(0, 10)),
            pn.Row(self.v, self.v_u),
            self.ratio,
            self.theta_f,
            md("#### Solver", margin=(0, 10)),
            self.t_max,
            self.method,
            self.dx,
            self.status,
            md("#### Save", margin=(0, 10)),
            self.download_config,
            self.download_data,
        ]
        numbers = pn.Card(
            self.headline,
            title="Headline numbers",
            collapsible=False,
            sizing_mode="stretch_width",
        )
        events = pn.Card(
            self.events,
            title="Events",
            collapsed=False,
            sizing_mode="stretch_width",
        )
        main = [
            pn.Row(
                pn.Column(
                    self.error,
                    self.player,
                    self.now,
                    pn.pane.Bokeh(self.fig_profiles, sizing_mode="stretch_width"),
                    sizing_mode="stretch_width",
                ),
                pn.Column(numbers, width=430),
                sizing_mode="stretch_width",
            ),
            pn.Row(
                pn.pane.Bokeh(self.fig_spacetime, sizing_mode="stretch_width"),
                pn.pane.Bokeh(self.fig_slopes, sizing_mode="stretch_width"),
                sizing_mode="stretch_width",
            ),
            events,
        ]
        return pn.template.FastListTemplate(
            title="heapflow explore: thick flows on a sandpile",
            sidebar=sidebar,
            main=main,
            sidebar_width=330,
            accent="#8c6d31",
            header_background="#5b4520",
            theme_toggle=False,
        )


def _legend_above(fig) -> None:
    """One row of legend entries above the plot, clear of the data."""
    legend = fig.legend[0]
    legend.orientation = "horizontal"
    legend.location = "top_left"
    legend.border_line_alpha = 0.0
    legend.padding = 2
    legend.margin = 2
    legend.label_text_font_size = "11px"
    fig.add_layout(legend, "above")


def _num(value):
    """A widget's value as a float where it is one; anything else passes through, so
    the library names it in its error."""
    if value is None:
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return value


_MODEL: ExplorerModel | None = None


def create_app():
    """A new page for one browser session (the model and its cache are shared)."""
    global _MODEL
    if _MODEL is None:
        _MODEL = ExplorerModel()
    return ExplorerApp(_MODEL).layout()


def free_port(address: str = "127.0.0.1") -> int:
    """A TCP port that is free on ``address`` now."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((address, 0))
        return int(sock.getsockname()[1])


def serve(port: int = 0, *, show: bool = False, address: str = "127.0.0.1") -> None:
    """Serve the explorer on ``http://address:port/`` until Ctrl-C.

    Parameters
    ----------
    port : int
        TCP port; 0 picks a free one.
    show : bool
        Open a browser tab.
    address : str
        Interface to listen on; the loopback interface by default.

    Raises
    ------
    ValueError
        A port that is not an integer in 0-65535.
    OSError
        The port cannot be listened on (in use, privileged, bad address); the
        message names the address and the port.
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ValueError(
            f"port = {port!r}; allowed: an integer 0-65535 (0: any free port)"
        )
    try:
        if not port:
            port = free_port(address)
        server = pn.serve(
            {"/": create_app},
            port=port,
            address=address,
            websocket_origin=[f"{address}:{port}", f"localhost:{port}"],
            show=False,
            start=False,
            title="heapflow explore",
            threaded=False,
            verbose=False,
        )
    except OSError as exc:
        # Tornado binds in pn.serve; its error names neither the address nor the port.
        raise OSError(
            exc.errno, f"cannot listen on {address}:{port}: {exc.strerror or exc}"
        ) from None
    url = f"http://{address}:{server.port}/"
    print(f"heapflow explore: serving on {url}  (Ctrl-C to stop)", flush=True)
    if show:
        import webbrowser

        webbrowser.open(url)
    try:
        server.start()
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
        print("heapflow explore: stopped", file=sys.stderr)
