"""Exact event-driven solver: piecewise-linear piles and inflows, no grid.

Between two events every node of the state moves at a constant speed and every field
is linear in (x, t) on its segment (see :mod:`heapflow.tracking.state`), so the next
event is the earliest of a few closed-form times: two nodes meet, a node reaches the
wall, the edge reaches a break of the static pile, the jump at the front vanishes, an
inflow break enters. At an event the structure is rebuilt locally and the march goes
on. The front conditions used at the edge are derived in ``docs/method.md``.

Supported: one rolling region attached to the wall, with any static pile downhill of
it (the pile may be steeper than critical: erosion), any inflow with r0(t) > 0 after
pouring starts. Unsupported situations raise a ValueError that names them: the rolling
layer splitting inside the pile, the inflow stopping, a pile with a vertical step.
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass

import numpy as np

from ..events import Event, EventKind
from ..params import ConstantInflow, LinearInflow, Problem, TableInflow
from ..profiles import PiecewiseLinear
from .state import Edge, Lin, Node, Segment, Static, rolling_h, rolling_q

__all__ = ["ExactRun", "run_exact", "solve_exact"]


@dataclass(frozen=True, slots=True)
class _Snapshot:
    """The state on [t_start, t_end): all positions move linearly inside."""

    t_start: float
    static: Static
    edge: Edge | None
    segments: tuple[Segment, ...]
    nodes: tuple[Node, ...]


class ExactRun:
    """The exact evolution: snapshots between events, the event log, the front."""

    def __init__(self, problem: Problem, t_end: float, max_events: int = 200_000):
        m = problem.material
        self.problem = problem
        self.v, self.vu, self.th = m.v, m.v_u, m.theta_f
        self.k = self.vu / (self.v + self.vu)  # weight of the invariant q = r + k h
        self.a = self.k * self.th  # sink of q along downhill characteristics
        self.t_end = float(t_end)
        self.max_events = int(max_events)
        self.inflow = problem.inflow
        xs, hs = problem.initial_profile()
        if hs[0] > 0.0 and xs[0] < 0.0:
            raise ValueError(
                "method='exact' needs a continuous pile, but the TablePile starts "
                f"with a vertical step at x = {xs[0]!r} (h = {hs[0]!r}); add a node "
                "with h = 0 downhill of it"
            )
        self.scale_x = max(1.0, max(abs(x) for x in xs))
        self.snapshots: list[_Snapshot] = []
        self.starts: list[float] = []
        self.events: list[Event] = []
        self._stopped_once = False
        self._run(Static(tuple(xs), tuple(hs), 0.0))

    # ------------------------------------------------------------ inflow data
    def _inflow_piece(self, t: float) -> tuple[float, float]:
        """(r0(t), dr0/dt) on the inflow piece that starts at t [L, L/T]."""
        inflow = self.inflow
        if isinstance(inflow, ConstantInflow):
            return inflow.r0, 0.0
        if isinstance(inflow, LinearInflow):
            return inflow.v0 * t, inflow.v0
        assert isinstance(inflow, TableInflow)
        ts, rs = inflow.t, inflow.r0
        r = float(np.interp(t, ts, rs))
        i = bisect.bisect_right(ts, t + 1e-14 * (1.0 + t))
        if i == 0 or i >= len(ts):
            return r, 0.0
        return r, (rs[i] - rs[i - 1]) / (ts[i] - ts[i - 1])

    def _next_inflow_break(self, t: float) -> float:
        if isinstance(self.inflow, TableInflow):
            for tb in self.inflow.t:
                if tb > t * (1 + 1e-14) + 1e-300:
                    return tb
        return math.inf

    # ---------------------------------------------------------------- helpers
    def _wall_q(self, h: Lin, t: float) -> Lin:
        """q of the segment at the wall: q(0, t') = r0(t') + k h(0, t'), carried down.

        Down its characteristic from the wall, q(x, t) = q(0, t + x/v) + a x.
        """
        r0, dr0 = self._inflow_piece(t)
        value = r0 + self.k * h.at(0.0, t)
        dq0 = dr0 + self.k * h.st  # d/dt of q(0, t)
        return rolling_q(value, dq0 / self.v + self.a, 0.0, t, self.v, self.a)

    def _born_h(self, static: Static, x: float, t: float, c: float) -> Lin:
        """The h piece born at an edge moving downhill at speed c [L/T].

        h is continuous at the edge and obeys Eq. (e1) behind it, so
        h_x = (v_u theta_f + c h_s') / (v_u + c); c = v behind a jump front (Eq. e3).
        """
        hs = static.slope_left_of(x)
        slope = (self.vu * self.th + c * hs) / (self.vu + c)
        return rolling_h(static.value(x), slope, x, t, self.vu, self.th)

    def _advancing_speed(self, q_x: float, hs: float) -> float | None:
        """Speed c in (0, v] of a jumpless front with q slope q_x ahead of a static
        slope hs, or None.

        From (v - c) r_x = v_u (theta_f - h_x) at the front (r = 0 there), with
        h_x = (v_u theta_f + c hs)/(v_u + c) and r_x = q_x - k h_x, one gets
        A c^2 - (v A - B - v_u (theta_f - hs)) c - v B = 0, A = q_x - k hs,
        B = v_u (q_x - k theta_f).
        """
        v, vu, th, k = self.v, self.vu, self.th, self.k
        A = q_x - k * hs
        B = vu * (q_x - k * th)
        bq = -(v * A - B - vu * (th - hs))
        cq = -v * B
        roots = _quadratic_roots(A, bq, cq)
        tol = 1e-12 * v
        best = None
        for c in roots:
            if tol < c <= v * (1 + 1e-9):
                c = min(c, v)
                hx = (vu * th + c * hs) / (vu + c)
                if q_x - k * hx > 1e-14 * (1.0 + abs(q_x)):
                    best = c if best is None else max(best, c)
        return best

    def _start_speed(self, hs: float, dr0: float) -> float | None:
        """Speed of a jumpless front leaving the wall when r0(0) = 0 and dr0/dt > 0."""
        v, vu, th, k, a = self.v, self.vu, self.th, self.k, self.a
        p = dr0 / v + a
        e0 = vu * (p - k * th)
        e1 = p + k * vu * (th - hs) / v - k * hs
        roots = _quadratic_roots(-e1, v * e1 - e0 - vu * (th - hs), v * e0)
        good = [c for c in roots if 0.0 < c <= v * (1 + 1e-12)]
        return min(max(good), v) if good else None

    # ------------------------------------------------------------------- march
    def _run(self, static: Static) -> None:
        t = 0.0
        edge: Edge | None = None
        segs: list[Segment] = []
        nodes: list[Node] = []
        while True:
            if edge is None:
                edge, segs, nodes = self._maybe_start(static, t)
            if len(self.snapshots) > self.max_events:
                raise ValueError(
                    f"method='exact': more than max_events = {self.max_events} events "
                    f"before t = {t!r}; raise max_events or shorten t_end"
                )
            self._record(t, static, edge, segs, nodes)
            t_next, what = self._next_event(t, static, edge, segs, nodes)
            if t_next >= self.t_end:
                break
            if what is not None:
                raise ValueError(what)
            # Positions grow like sqrt(t): the tolerance follows the pile's extent.
            extent = max(self.scale_x, -self._foot(t_next, static, edge, segs))
            tol_x = 1e-12 * extent
            if t_next <= t:
                # No progress in floating point: the gap was below round-off.
                tol_x = 1e-9 * extent
            t = t_next
            if edge is not None:  # else nothing rolls yet: wait for the inflow
                static, edge, segs, nodes = self._handle(
                    t, static, edge, segs, nodes, tol_x
                )

    def _maybe_start(self, static: Static, t: float):
        r0, dr0 = self._inflow_piece(t)
        if r0 <= 0.0 and dr0 <= 0.0:
            return None, [], []
        if r0 > 0.0:
            h = self._born_h(static, 0.0, t, self.v)
            edge = Edge(0.0, t, -self.v, "jump")
        else:
            c = self._start_speed(static.slope_left_of(0.0), dr0)
            if c is None:
                raise ValueError(
                    f"method='exact': no jumpless front can leave the wall at t = {t!r}"
                )
            h = self._born_h(static, 0.0, t, c)
            edge = Edge(0.0, t, -c, "advancing")
        if t > 0.0:
            self.events.append(Event(t=t, x=0.0, kind=EventKind.INFLOW_BREAK))
        return edge, [Segment(h, self._wall_q(h, t))], []

    def _record(self, t, static, edge, segs, nodes) -> None:
        self.snapshots.append(_Snapshot(t, static, edge, tuple(segs), tuple(nodes)))
        self.starts.append(t)

    def _r_at(self, seg: Segment, x: float, t: float) -> float:
        return seg.q.at(x, t) - self.k * seg.h.at(x, t)

    def _next_event(self, t, static, edge, segs, nodes):
        """Earliest event time after t, and an error message if that event is one
        the solver cannot continue through."""
        best, what = self.t_end, None
        t_in = self._next_inflow_break(t)
        best = min(best, t_in)
        r0, dr0 = self._inflow_piece(t)
        if edge is not None and (dr0 < 0.0 or (r0 <= 0.0 and dr0 <= 0.0)):
            t_zero = t + r0 / -dr0 if dr0 < 0.0 else t
            if t_zero <= best:
                best, what = (
                    t_zero,
                    (
                        f"method='exact': the inflow r0 reaches 0 at t = {t_zero!r}; "
                        "a pause of the inflow detaches the rolling layer from the "
                        "wall, which the exact solver does not support yet "
                        "(use method='grid')"
                    ),
                )
        if edge is None or what is not None:
            return best, what
        # Boundaries from the edge to the wall, with their positions and speeds.
        pos = [edge.x(t)] + [n.x(t) for n in nodes] + [0.0]
        spd = [edge.speed] + [n.speed for n in nodes] + [0.0]
        for i in range(len(pos) - 1):
            ds = spd[i] - spd[i + 1]
            if ds > 1e-12 * (self.v + self.vu):
                tc = t + max(pos[i + 1] - pos[i], 0.0) / ds
                if tc < best:
                    best, what = tc, None
        xe = pos[0]
        if edge.speed < 0.0:
            ahead = [x for x in static.x if x < xe - 1e-12 * self.scale_x]
            if ahead:
                ts = t + (ahead[-1] - xe) / edge.speed
                if ts < best:
                    best, what = ts, None
        if edge.mode == "jump":
            seg = segs[0]
            jump = self._r_at(seg, xe, t)
            dj = (seg.q.st + edge.speed * seg.q.sx) - self.k * (
                seg.h.st + edge.speed * seg.h.sx
            )
            if dj < 0.0:
                tj = t + jump / -dj
                if tj < best:
                    best, what = tj, None
        # r at interior nodes is linear in t: a zero would split the rolling layer.
        for i, n in enumerate(nodes):
            seg = segs[i]
            x = n.x(t)
            r = self._r_at(seg, x, t)
            dr = (seg.q.st + n.speed * seg.q.sx) - self.k * (
                seg.h.st + n.speed * seg.h.sx
            )
            if dr < 0.0 and r > 0.0:
                tz = t + r / -dr
                if tz < best * (1 - 1e-12):
                    best, what = (
                        tz,
                        (
                            "method='exact': the rolling layer vanishes inside the "
                            f"pile at t = {tz!r}, x = {x + n.speed * (tz - t)!r} and "
                            "would split into separate rolling regions, which the "
                            "exact solver does not support yet (use method='grid')"
                        ),
                    )
        return best, what

    # ------------------------------------------------------------ rebuilding
    def _classify(self, left: Segment, right: Segment, x: float, t: float, tol: float):
        """Nodes and segments that replace the junction of two segments at x."""
        same_h = left.h.same_as(right.h, x, t, tol)
        same_q = left.q.same_as(right.q, x, t, tol)
        if same_h and same_q:
            return [], []
        if same_q:
            return [Node(x, t, self.vu, "h")], []
        if same_h:
            return [Node(x, t, -self.v, "q")], []
        # Both break here: they part at once, the q break downhill, the h break uphill;
        # between them h continues from the left and q from the right.
        return [Node(x, t, -self.v, "q"), Node(x, t, self.vu, "h")], [
            Segment(left.h, right.q)
        ]

    def _handle(self, t, static, edge, segs, nodes, tol):
        events = self.events
        tol_v = tol
        foot_before = self._foot(t, static, edge, segs)
        # The edge is the foot during the interval that ends now iff it was at its
        # start (edge.x0 is its position then): the foot cannot change in between.
        was_foot = self._edge_is_foot(static, edge, edge.t0)
        speed_before = edge.speed if was_foot else 0.0
        old_edge_mode = edge.mode
        xe = edge.x(t)
        # 1. The edge reached a break of the static pile ahead.
        reached_static = False
        if edge.speed < 0.0:
            # edge.x0 is where the edge was at the previous event.
            hits = [xs for xs in static.x if abs(xs - xe) <= tol and xs < edge.x0 - tol]
            if hits:
                reached_static = True
                xe = hits[0]  # snap onto the break, so no sliver is left
        edge = Edge(xe, t, edge.speed, edge.mode)
        # 2. Nodes that reached the wall leave the rolling region.
        while nodes and nodes[-1].x(t) >= -tol and nodes[-1].speed > 0.0:
            nodes.pop()
            segs.pop()
            events.append(Event(t=t, x=0.0, kind=EventKind.BREAK_REACHES_WALL))
        # 3. Collisions: remove vanished segments, classify the new junctions.
        changed = True
        while changed:
            changed = False
            pos = [edge.x(t)] + [n.x(t) for n in nodes] + [0.0]
            spd = [edge.speed] + [n.speed for n in nodes] + [0.0]
            for i in range(len(segs)):
                gap = pos[i + 1] - pos[i]
                if gap <= tol and spd[i] > spd[i + 1] - 1e-12 * (self.v + self.vu):
                    if len(segs) == 1:
                        break  # the only segment; the wall or the edge handles it
                    if i == 0:
                        # The edge overtakes (or is overtaken by) its first node.
                        node = nodes.pop(0)
                        segs.pop(0)
                        if node.kind == "q":
                            kind = (
                                EventKind.BREAK_REACHES_FRONT
                                if self._edge_is_foot(static, edge, t)
                                else EventKind.BREAK_REACHES_EDGE
                            )
                            events.append(Event(t=t, x=edge.x(t), kind=kind))
                    elif i == len(segs) - 1:
                        nodes.pop()
                        segs.pop()
                    else:
                        x = 0.5 * (pos[i] + pos[i + 1])
                        new_nodes, mid = self._classify(
                            segs[i - 1], segs[i + 1], x, t, tol_v
                        )
                        nodes[i - 1 : i + 1] = new_nodes
                        segs[i - 1 : i + 2] = [segs[i - 1], *mid, segs[i + 1]]
                        if not new_nodes:
                            segs.pop(i)  # identical neighbours merge
                    changed = True
                    break
        # 4. The edge: jump, advancing, receding or still.
        static, edge, segs, nodes = self._rebuild_edge(
            t, static, edge, segs, nodes, tol
        )
        # 5. The wall: q must follow r0(t) + k h(0, t).
        wall = segs[-1]
        q_new = self._wall_q(wall.h, t)
        if not wall.q.same_as(q_new, 0.0, t, tol_v):
            segs.append(Segment(wall.h, q_new))
            nodes.append(Node(0.0, t, -self.v, "q"))
            if abs(t - self._next_inflow_break(t - 1e-9 * (1 + t))) <= 1e-12 * (1 + t):
                events.append(Event(t=t, x=0.0, kind=EventKind.INFLOW_BREAK))
        # 6. The foot: did it stop or restart?
        speed_after = self._foot_speed(static, edge, segs, t)
        if old_edge_mode == "jump" and edge.mode != "jump":
            events.append(Event(t=t, x=edge.x(t), kind=EventKind.JUMP_VANISHES))
        if speed_before < 0.0 and speed_after >= 0.0:
            events.append(Event(t=t, x=foot_before, kind=EventKind.FRONT_STOPS))
            self._stopped_once = True
        elif speed_before >= 0.0 and speed_after < 0.0 and t > 0.0:
            kind = (
                EventKind.FRONT_RESTARTS
                if self._stopped_once
                else EventKind.FRONT_REACHES_PILE_BREAK
            )
            events.append(Event(t=t, x=foot_before, kind=kind))
        elif reached_static and speed_after < 0.0:
            if static.slope_left_of(edge.x(t)) > self.th:
                events.append(Event(t=t, x=edge.x(t), kind=EventKind.EROSION_STARTS))
            elif self._edge_is_foot(static, edge, t):
                events.append(
                    Event(t=t, x=edge.x(t), kind=EventKind.FRONT_REACHES_PILE_BREAK)
                )
        return static, edge, segs, nodes

    def _rebuild_edge(self, t, static, edge, segs, nodes, tol):
        xe = edge.x(t)
        first = segs[0]
        jump = self._r_at(first, xe, t)
        if edge.mode == "jump" and jump > 1e-12 * max(1.0, abs(first.q.at(xe, t))):
            static = static.truncated(xe)
            h_new = self._born_h(static, xe, t, self.v)
            edge = Edge(xe, t, -self.v, "jump")
            return self._prepend(t, static, edge, segs, nodes, h_new, tol)
        # A jumpless edge: r = 0 there.
        if edge.mode == "receding":
            static = static.truncated(xe)  # close the frozen stretch at xe
        elif edge.speed < 0.0 or edge.mode == "jump":
            static = static.truncated(xe)
        hs = static.slope_left_of(xe)
        if hs > self.th * (1 + 1e-12):
            # Ahead the pile is steeper than critical: no jumpless front can enter it
            # ((v - c) r_x = v_u (theta_f - h_x) < 0 would need r_x < 0). The grains go
            # over the brink as a jump front at speed v whose jump grows from zero at
            # the rate v_u (h_x - theta_f) of the erosion it feeds.
            h_new = self._born_h(static, xe, t, self.v)
            edge = Edge(xe, t, -self.v, "jump")
            return self._prepend(t, static, edge, segs, nodes, h_new, tol)
        c = self._advancing_speed(first.q.sx, hs)
        if c is not None:
            h_new = self._born_h(static, xe, t, c)
            edge = Edge(xe, t, -c, "advancing")
            return self._prepend(t, static, edge, segs, nodes, h_new, tol)
        # No front can advance: the edge climbs, freezing what it leaves (or stays).
        r_x = first.q.sx - self.k * first.h.sx
        if r_x <= 1e-14 * (1.0 + abs(first.q.sx)):
            raise ValueError(
                f"method='exact': at t = {t!r}, x = {xe!r} the rolling layer ends with "
                "a flat r = 0 stretch; this degenerate front is not supported"
            )
        speed = -self.v + self.vu * (self.th - first.h.sx) / r_x
        if speed < -1e-9 * self.v:
            raise ValueError(
                f"method='exact': inconsistent front at t = {t!r}, x = {xe!r} "
                f"(speed {speed!r}); please report this case"
            )
        if speed <= 1e-12 * self.v:
            return static, Edge(xe, t, 0.0, "still"), segs, nodes
        # Behind an edge climbing at speed s the frozen slope is
        # h_x + v_u (theta_f - h_x) / s
        # (theta_f when s = v_u, the critical step of case (ii)).
        frozen = first.h.sx + self.vu * (self.th - first.h.sx) / speed
        static = static.truncated(xe, tail=frozen)
        return static, Edge(xe, t, speed, "receding"), segs, nodes

    def _prepend(self, t, static, edge, segs, nodes, h_new: Lin, tol):
        xe = edge.x(t)
        first = segs[0]
        if first.h.same_as(h_new, xe, t, tol):
            return static, edge, segs, nodes
        segs.insert(0, Segment(h_new, first.q))
        nodes.insert(0, Node(xe, t, self.vu, "h"))
        return static, edge, segs, nodes

    # -------------------------------------------------------------- the foot
    def _edge_is_foot(self, static: Static, edge: Edge, t: float) -> bool:
        foot = static.foot(1e-14)
        return foot is None or foot >= edge.x(t) - 1e-12 * self.scale_x

    def _foot(self, t, static, edge, segs) -> float:
        foot = static.foot(1e-14)
        if edge is None:
            return 0.0 if foot is None else min(foot, 0.0)
        xe = edge.x(t)
        return xe if foot is None else min(foot, xe)

    def _foot_speed(self, static, edge, segs, t) -> float:
        if edge is None:
            return 0.0
        return edge.speed if self._edge_is_foot(static, edge, t) else 0.0

    # ---------------------------------------------------------------- output
    def _snapshot_at(self, t: float) -> _Snapshot:
        i = max(bisect.bisect_right(self.starts, t) - 1, 0)
        return self.snapshots[i]

    def front(self, t: float) -> float:
        """Foot of the pile at time t [L]."""
        s = self._snapshot_at(t)
        return self._foot(t, s.static, s.edge, s.segments)

    def state(self, t: float) -> tuple[PiecewiseLinear, PiecewiseLinear]:
        """The exact (r, h) at time t as piecewise-linear profiles."""
        s = self._snapshot_at(t)
        st = s.static
        if s.edge is None:
            xs = list(st.x) + ([0.0] if st.x[-1] < 0.0 else [])
            hs = [st.value(x) for x in xs]
            return PiecewiseLinear(xs, [0.0] * len(xs)), PiecewiseLinear(xs, hs)
        xe = s.edge.x(t)
        # (x, r left limit, r right limit, h); h is continuous.
        pts = [(x, 0.0, 0.0, st.value(x)) for x in st.x if x < xe]
        bounds = [xe] + [min(max(n.x(t), xe), 0.0) for n in s.nodes] + [0.0]
        r_left = 0.0
        for i, seg in enumerate(s.segments):
            a, b = bounds[i], max(bounds[i + 1], bounds[i])
            ra = max(self._r_at(seg, a, t), 0.0)
            h_a = st.value(a) if i == 0 else seg.h.at(a, t)
            pts.append((a, r_left, ra, h_a))
            r_left = max(self._r_at(seg, b, t), 0.0)
        pts.append((0.0, r_left, r_left, s.segments[-1].h.at(0.0, t)))
        # Merge points at one x: the first left limit, the last right limit.
        merged = [list(pts[0])]
        for p in pts[1:]:
            if p[0] == merged[-1][0]:
                merged[-1][2] = p[2]
            else:
                merged.append(list(p))
        xs, rs, hs = [], [], []
        scale = max(1e-300, max(abs(p[2]) for p in merged))
        for x, rl, rr, h in merged:
            if abs(rl - rr) > 1e-12 * scale:
                xs += [x, x]
                rs += [rl, rr]
                hs += [h, h]
            else:
                xs.append(x)
                rs.append(rr)
                hs.append(h)
        return PiecewiseLinear(xs, rs), PiecewiseLinear(xs, hs)


def _quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of a x^2 + b x + c = 0, stable, degenerate cases included."""
    scale = max(abs(a), abs(b), abs(c), 1e-300)
    if abs(a) <= 1e-14 * scale:
        if abs(b) <= 1e-14 * scale:
            return []
        return [-c / b]
    disc = b * b - 4 * a * c
    if disc < 0:
        if disc > -1e-12 * b * b:
            disc = 0.0
        else:
            return []
    sq = math.sqrt(disc)
    qq = -0.5 * (b + math.copysign(sq, b))
    roots = [qq / a]
    if qq != 0:
        roots.append(c / qq)
    else:
        roots.append(0.0)
    return roots


def run_exact(problem: Problem, t_end: float, **options) -> ExactRun:
    """Run the event-driven solver on [0, t_end] and return its state history."""
    return ExactRun(problem, t_end, **options)


def solve_exact(problem: Problem, t_end: float, t_eval=None, nx: int = 401, **options):
    """``solve(..., method="exact")``: the exact evolution as a :class:`Solution`.

    Parameters
    ----------
    problem : Problem
    t_end : float
        Final time [T].
    t_eval : array_like, optional
        Output times [T]; by default 101 times in [0, t_end].
    nx : int
        Number of output positions for the arrays ``r`` and ``h`` (the dense output
        ``sol.sol(t)`` is exact at every x).
    max_events : int
        Safety limit on the number of events.
    """
    from ..solution import Solution

    if not isinstance(nx, int | np.integer) or nx < 2:
        raise ValueError(f"nx = {nx!r}; an integer >= 2 is required")
    unknown = set(options) - {"max_events"}
    if unknown:
        raise ValueError(
            f"unknown option(s) for method='exact': {sorted(unknown)}; allowed: nx, "
            "max_events"
        )
    cpu = time.process_time()
    run = ExactRun(problem, t_end, **options)
    te = np.linspace(0.0, t_end, 101) if t_eval is None else np.asarray(t_eval, float)
    fronts = np.array([run.front(t) for t in te])
    x_min = min(float(np.min(fronts)), min(problem.initial_profile()[0]))
    x_min = x_min * 1.05 if x_min < 0 else -1.0
    x = np.linspace(x_min, 0.0, nx)
    r = np.empty((te.size, nx))
    h = np.empty((te.size, nx))
    total = np.empty(te.size)
    wall = np.empty(te.size)
    for i, t in enumerate(te):
        rp, hp = run.state(float(t))
        r[i] = rp(x)
        h[i] = hp(x)
        total[i] = rp.integral(x_min, 0.0) + hp.integral(x_min, 0.0)
        wall[i] = hp(0.0)
    poured = problem.initial_mass() + problem.poured(te)
    # The static pile beyond x_min (none, by construction) would be missed above.
    return Solution(
        t=te,
        x=x,
        r=r,
        h=h,
        front=fronts,
        events=tuple(e for e in run.events if e.t <= t_end),
        diagnostics={
            "wall_height": wall,
            "total": total,
            "poured": poured,
            "mass_defect": total - poured,
        },
        problem=problem,
        method="exact",
        options={"nx": int(nx), **options},
        status=0,
        message="reached t_end",
        stats={
            "events": len(run.events),
            "snapshots": len(run.snapshots),
            "cpu_time": time.process_time() - cpu,
        },
        dense=run.state,
    )
