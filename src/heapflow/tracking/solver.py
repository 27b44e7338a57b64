"""Exact event-driven solver: piecewise-linear piles and inflows, no grid.

Between two events every node of the state moves at a constant speed and every field
is linear in (x, t) on its segment (see :mod:`heapflow.tracking.state`), so the next
event is the earliest of a few closed-form times: two nodes meet, a node reaches the
wall, an edge reaches a break of the static pile, the jump at the front vanishes, r
reaches zero inside a rolling region (which then splits in two), an inflow break
enters. At an event the structure is rebuilt locally and the march goes on. The front
conditions at the edges are derived in ``docs/method.md``; they live in
:mod:`heapflow.tracking.edges`, and what a run looks like at a time (its foot, its
profiles) in :mod:`heapflow.tracking.view`. This module is the march.

Supported: any number of rolling regions over any static pile (the pile may be
steeper than critical: erosion), regions that split where the layer runs dry while
depositing, tails over eroding layers (a jump at v), the inflow stopping, touching
zero and starting again, a layer rolling at t = 0, a silo's far wall. Unsupported
situations raise a ValueError that names them: a layer that ends in a flat r = 0
stretch, a pile with a vertical step, an edge meeting the h step a far wall sends
uphill.
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import replace

import numpy as np

from ..events import Event, EventKind, paper_labels
from ..params import (
    ConstantInflow,
    CriticalPile,
    EmptyBed,
    LinearInflow,
    Problem,
    TableInflow,
)
from ..physics import layer_width
from .edges import STEP, UNSUPPORTED, EdgeRules
from .sample import Sampler
from .state import Edge, Lin, Node, Region, Segment, Static, rolling_h, rolling_q
from .view import Snapshot, StateView

__all__ = ["ExactRun", "run_exact", "solve_exact"]

#: Breaks one rolling region may hold. The paper's cases need a handful and random
#: 6-piece piles a few dozen; beyond this the breaks are multiplying (a cascade that
#: would otherwise crawl on to max_events).
MAX_NODES = 500


class ExactRun(EdgeRules, StateView):
    """The exact evolution: snapshots between events, the event log, the front."""

    def __init__(self, problem: Problem, t_end: float, max_events: int = 200_000):
        m = problem.material
        self.problem = problem
        self.v, self.vu, self.th = m.v, m.v_u, m.theta_f
        self.k = self.vu / (self.v + self.vu)  # weight of the invariant q = r + k h
        self.a = self.k * self.th  # sink of q along downhill characteristics
        self.t_end = float(t_end)
        if (
            isinstance(max_events, bool)
            or not isinstance(max_events, int | np.integer)
            or max_events < 1
        ):
            raise ValueError(
                f"max_events = {max_events!r}; an integer >= 1 is required"
            )
        self.max_events = int(max_events)
        self.inflow = problem.inflow
        inflow = self.inflow
        if isinstance(inflow, TableInflow):
            r_max = max(inflow.r0)
        elif isinstance(inflow, LinearInflow):
            r_max = inflow.v0 * self.t_end
        else:
            r_max = inflow.r0
        self.r_tiny = 1e-14 * max(r_max, 1e-300)  # r0 below this is no inflow
        xs, hs = problem.initial_profile()
        if hs[0] > 0.0 and xs[0] < 0.0:
            raise ValueError(
                "method='exact' needs a continuous pile, but the TablePile starts "
                f"with a vertical step at x = {xs[0]!r} (h = {hs[0]!r}); add a node "
                "with h = 0 downhill of it, or use method='grid'"
            )
        far = problem.model.far_wall
        self.x_wall = None if far is None else -float(far)  # the silo's far wall
        # Length scale of the position tolerances: the pile, or the layers it will
        # grow (Eq. e8) when they are larger; it follows the foot as the pile spreads
        # (_run). Without the layer width a pile 1e6 long kept 1e-12 as its absolute
        # tolerance, below round-off, and stopped on an r < 0 inconsistency.
        width = layer_width(m, r_max) if r_max > 0.0 else 0.0
        self.scale_x = max(1.0, max(abs(x) for x in xs), width)
        rolling = problem.initial_rolling()
        self.scale_r = max([r_max] + (list(rolling[1]) if rolling else []))
        self.snapshots: list[Snapshot] = []
        self.starts: list[float] = []
        self.events: list[Event] = []
        self._stopped_once = False
        self._run(Static(tuple(xs), tuple(hs)))

    @property
    def scale_v(self) -> float:
        """Scale of r, h and q [L] for their tolerances: the inflow and the pile.

        Values are compared to 1e-9 or 1e-12 of it, not of 1: a pile 1e6 long has
        round-off errors near 1e-9 in q at its foot.
        """
        return self.scale_r + self.th * self.scale_x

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
        if i > 0 and abs(t - ts[i - 1]) <= 1e-14 * (1.0 + t):
            # At a break to round-off: its own value, to go with the slope after it
            # (r0 = 1e-17 left from interpolating 3e-15 before a stop restarted a
            # layer at the wall at every event: a cascade).
            r = float(rs[i - 1])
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

    def _static_value(self, static: Static, regions, x: float, t: float) -> float:
        """Static h at x, including the pieces edges are freezing right now."""
        for reg in regions:
            for e in (reg.lower, reg.upper):
                piece = e.frozen(t) if e is not None else None
                if piece is not None and piece[0] <= x <= piece[2]:
                    return e.h0 + e.freeze * (x - e.x0)
        return static.value(x)

    def _static_slope_left(self, static: Static, regions, x: float, t: float) -> float:
        """Slope of the static pile just downhill of x [-], frozen pieces included."""
        tol = 1e-12 * self.scale_x
        for reg in regions:
            u = reg.upper
            if u is not None and u.freeze is not None and abs(u.x(t) - x) <= tol:
                return u.freeze  # the tail of the region below starts right here
            for e in (reg.lower, reg.upper):
                piece = e.frozen(t) if e is not None else None
                if piece is not None and piece[0] < x <= piece[2] + tol:
                    return e.freeze
        # An edge sits on a node of the static pile (written there at each event):
        # take the piece that ends at that node, whatever the round-off in x.
        near = [xs for xs in static.x if abs(xs - x) <= tol]
        return static.slope_left_of(min(near) if near else x)

    # ------------------------------------------------------------------- march
    def _run(self, static: Static) -> None:
        t = 0.0
        static, regions = self._initial_regions(static)
        while True:
            regions = self._maybe_start(static, regions, t)
            if len(self.snapshots) > self.max_events:
                raise ValueError(
                    f"method='exact': more than max_events = {self.max_events} events "
                    f"before t = {t!r}; raise max_events or shorten t_end"
                )
            self._record(t, static, regions)
            self._check_event_budget(t)
            # A cascade: hundreds of events in a vanishing time (nodes multiplying
            # at one point) would otherwise run on to max_events, slowly.
            window = 400
            if len(self.starts) > window and t - self.starts[-window] <= 1e-9 * (
                1.0 + t
            ):
                span = t - self.starts[-window]
                raise ValueError(
                    f"method='exact': {window} events within {span!r} of t = {t!r} "
                    "(a cascade of breaks at one point), " + UNSUPPORTED
                )
            many = max((len(reg.nodes) for reg in regions), default=0)
            if many > MAX_NODES:
                raise ValueError(
                    f"method='exact': a rolling layer holds {many} breaks at t = {t!r} "
                    f"(more than {MAX_NODES}: breaks multiplying, as seen where r0 "
                    "ramps up from zero over a short layer), " + UNSUPPORTED
                )
            t_next, what = self._next_event(t, static, regions)
            # An event at t_end itself (to round-off) is logged; a transition the
            # solver cannot continue through is only refused if the run needs it.
            if t_next > self.t_end * (1 + END_RTOL):
                break
            if what is not None:
                if t_next >= self.t_end * (1 - END_RTOL):
                    break
                raise ValueError(what)
            # Positions grow like sqrt(t): the tolerance follows the pile's extent.
            extent = max(self.scale_x, -self._foot(t_next, static, regions))
            self.scale_x = extent
            tol = 1e-12 * extent
            if t_next <= t:
                tol = 1e-9 * extent  # no progress in floating point: below round-off
            t = t_next
            static, regions = self._handle(t, static, regions, tol)

    def _pours_for_ever(self) -> bool:
        """True if grains are still poured at t_end (r0(t_end) > 0)."""
        inflow = self.inflow
        if isinstance(inflow, TableInflow):
            return inflow.r0[-1] > 0.0
        if isinstance(inflow, LinearInflow):
            return inflow.v0 > 0.0
        return inflow.r0 > 0.0

    def _check_event_budget(self, t: float) -> None:
        """Refuse early a run that max_events cannot finish.

        While grains are poured the pile keeps growing: an open pile's foot moves
        like sqrt(t) and lays a layer of fixed width per few events (case (i): 67
        events by t = 200, 4,000 by t = 7.4e5), a silo's rises at a constant rate
        (events grow like t). So events grow at least like sqrt(t), and n events by t
        need at least n sqrt(t_end / t) by t_end. Checked at 2,000, 4,000, 8,000, ...
        events (past the initial pile's transients), refused only when that bound
        exceeds max_events tenfold: t_end = 1e12 for case (i) ran for 33 s before
        max_events stopped it.
        """
        n = len(self.snapshots)
        if n < 2000 or n & (n - 1) or t <= 0.0 or not self._pours_for_ever():
            return
        need = n * math.sqrt(self.t_end / t)
        if need > 10 * self.max_events:
            raise ValueError(
                f"method='exact': t_end = {self.t_end!r} needs about {need:.1e} events "
                f"or more ({n} by t = {t:.3g}; while grains are poured they grow at "
                f"least like sqrt(t)), more than max_events = {self.max_events}; "
                "raise max_events or shorten t_end"
            )

    def _initial_regions(self, static: Static):
        """Rolling regions of a layer already rolling at t = 0 (``TablePile.r``).

        Each stretch of pieces where r > 0 is a region: on each piece h and q = r + k h
        are linear, a node sits where either breaks, its ends are edges (a jump at the
        pile's first node if r > 0 there) rebuilt by the front conditions, and if it
        reaches the wall q there follows the inflow.
        """
        nodes = self.problem.initial_rolling()
        if nodes is None:
            return static, []
        xs, rs = nodes
        hs = self.problem.initial_profile()[1]
        t, tol = 0.0, 1e-12 * self.scale_x
        work = []
        n, i = len(xs), 0
        while i < n - 1:
            if rs[i] <= 0.0 and rs[i + 1] <= 0.0:
                i += 1
                continue
            k = i + 1  # the stretch runs over pieces i .. k-1
            while k < n - 1 and rs[k] > 0.0:
                k += 1
            segs, nds = [], []
            for p in range(i, k):
                w = xs[p + 1] - xs[p]
                h_sl = (hs[p + 1] - hs[p]) / w
                q_sl = (rs[p + 1] - rs[p]) / w + self.k * h_sl
                seg = Segment(
                    rolling_h(hs[p], h_sl, xs[p], t, self.vu, self.th),
                    rolling_q(rs[p] + self.k * hs[p], q_sl, xs[p], t, self.v, self.a),
                )
                if segs:
                    new_nodes, mid = self._classify(segs[-1], seg, xs[p], t, tol)
                    if not new_nodes:
                        continue  # the same linear fields: one segment
                    nds += new_nodes
                    segs += mid
                segs.append(seg)
            lower = Edge(xs[i], t, 0.0, "jump" if rs[i] > 0.0 else "advancing", hs[i])
            at_wall = k == n - 1 and rs[k] > 0.0
            upper = None if at_wall else Edge(xs[k], t, 0.0, "tail", hs[k])
            r0, dr0 = self._inflow_piece(t)
            if (
                at_wall
                and r0 <= self.r_tiny
                and (dr0 <= 0.0 or segs[-1].h.sx < self.th * (1 - 1e-12))
            ):
                # Nothing poured: the layer lets go of the wall at once (as in
                # _handle), the last grains leaving it at v.
                upper = Edge(0.0, t, 0.0, "tail jump", hs[k])
            work.append([lower, segs, nds, upper])
            i = k
        if not work:
            return static, []
        view = [Region(w[0], tuple(w[1]), tuple(w[2]), w[3]) for w in work]
        static = self._settle_static(static, view, t)
        for w in work:
            if w[3] is not None:
                w[3] = self._rebuild_tail(w, t)
        frozen_view = [Region(w[0], tuple(w[1]), tuple(w[2]), w[3]) for w in work]
        regions = []
        for j, w in enumerate(work):
            self._rebuild_lower(w, t, static, frozen_view[:j], tol)
            if w[3] is None:  # at the wall q must follow r0(t) + k h(0, t)
                q_new = self._wall_q(w[1][-1].h, t)
                if not w[1][-1].q.same_as(q_new, 0.0, t, tol):
                    w[1].append(Segment(w[1][-1].h, q_new))
                    w[2].append(Node(0.0, t, -self.v, "q"))
            regions.append(Region(w[0], tuple(w[1]), tuple(w[2]), w[3]))
        return static, regions

    def _attached(self, regions) -> bool:
        return bool(regions) and regions[-1].upper is None

    def _maybe_start(self, static: Static, regions, t: float):
        """A new rolling region at the wall when grains are poured and none is there."""
        if self._attached(regions):
            return regions
        r0, dr0 = self._inflow_piece(t)
        if r0 <= self.r_tiny and dr0 <= 0.0:
            return regions
        r0 = r0 if r0 > self.r_tiny else 0.0
        hv = self._static_value(static, regions, 0.0, t)
        hs = self._static_slope_left(static, regions, 0.0, t)
        if r0 > 0.0 or hs > self.th * (1 + 1e-12):
            # A pile steeper than critical at the wall: the grains go over the brink
            # as a jump front whose jump grows from zero (see _rebuild_lower).
            h = self._born_h(hv, hs, 0.0, t, self.v)
            edge = Edge(0.0, t, -self.v, "jump", hv)
        else:
            c = self._start_speed(hs, dr0)
            if c is None:
                raise ValueError(
                    "method='exact': no jumpless front can leave the wall at t = "
                    f"{t!r} (the front condition has no root in (0, v]), " + UNSUPPORTED
                )
            h = self._born_h(hv, hs, 0.0, t, c)
            edge = Edge(0.0, t, -c, "advancing", hv)
        if t > 0.0:
            # Pouring starts again, or a layer restarts over what a cliff left.
            restart = self._inflow_piece(t * (1 - 1e-12))[0] > self.r_tiny
            kind = EventKind.ROLLING_OPENS if restart else EventKind.INFLOW_BREAK
            self.events.append(Event(t=t, x=0.0, kind=kind))
        seg = Segment(h, self._wall_q(h, t))
        return [*regions, Region(edge, (seg,), ())]

    def _record(self, t, static, regions) -> None:
        self.snapshots.append(Snapshot(t, static, tuple(regions)))
        self.starts.append(t)

    def _r_at(self, seg: Segment, x: float, t: float) -> float:
        return seg.q.at(x, t) - self.k * seg.h.at(x, t)

    def _dr_along(self, seg: Segment, speed: float) -> float:
        """d/dt of r at a point moving at ``speed`` inside ``seg`` [L/T]."""
        return (seg.q.st + speed * seg.q.sx) - self.k * (seg.h.st + speed * seg.h.sx)

    def _bounds(self, reg: Region, t: float):
        """Positions and speeds from the lower edge to the upper end of a region."""
        pos = [reg.lower.x(t)] + [n.x(t) for n in reg.nodes]
        spd = [reg.lower.speed] + [n.speed for n in reg.nodes]
        if reg.upper is None:
            pos.append(0.0)
            spd.append(0.0)
        else:
            pos.append(reg.upper.x(t))
            spd.append(reg.upper.speed)
        return pos, spd

    def _next_event(self, t, static, regions):
        """Earliest event time after t, and an error message if that event is one
        the solver cannot continue through; inf if nothing happens."""
        best, what = math.inf, None
        best = min(best, self._next_inflow_break(t))
        r0, dr0 = self._inflow_piece(t)
        if self._attached(regions) and dr0 < 0.0:
            best = min(best, t + r0 / -dr0)  # the inflow stops: the layer detaches
        vs = 1e-12 * (self.v + self.vu)
        flat_pos, flat_spd = [], []
        for j, reg in enumerate(regions):
            pos, spd = self._bounds(reg, t)
            flat_pos.append(pos)
            flat_spd.append(spd)
            for i in range(len(pos) - 1):
                ds = spd[i] - spd[i + 1]
                if ds > vs:
                    best = min(best, t + max(pos[i + 1] - pos[i], 0.0) / ds)
            lo = reg.lower
            xe = pos[0]
            if self.x_wall is not None and lo.speed < 0.0:
                best = min(best, t + (self.x_wall - xe) / lo.speed)
            if lo.speed < 0.0:
                # The tail of the region below retreats faster than v, so every
                # static node from its current position up is one this edge can reach
                # (the one at the tail itself starts the piece the tail is freezing).
                tol_x = 1e-12 * self.scale_x
                floor = regions[j - 1].upper.x(t) - tol_x if j > 0 else -np.inf
                ahead = [x for x in static.x if floor <= x < xe - tol_x]
                if ahead:
                    best = min(best, t + (ahead[-1] - xe) / lo.speed)
            if lo.mode in ("jump", "cliff"):
                seg = reg.segments[0]
                dj = self._dr_along(seg, lo.speed)
                if dj < 0.0:
                    best = min(best, t + max(self._r_at(seg, xe, t), 0.0) / -dj)
            up = reg.upper
            if up is not None and up.mode == "tail jump":
                seg = reg.segments[-1]
                dj = self._dr_along(seg, up.speed)
                if dj < 0.0:  # the jump behind an eroding tail shrinks to zero
                    best = min(best, t + max(self._r_at(seg, up.x(t), t), 0.0) / -dj)
            # r at interior nodes is linear in t: where it reaches zero the region
            # splits in two.
            # Both sides of a node: a q node can carry a jump of r (in a silo, the
            # step reflected at the pouring wall comes back down as one).
            sides = [
                (reg.segments[i + side], n)
                for i, n in enumerate(reg.nodes)
                for side in (0, 1)
            ]
            r_sides = [self._r_at(seg, n.x(t), t) for seg, n in sides]
            r_floor = 1e-12 * max([abs(r) for r in r_sides] + [1e-300])
            for (seg, n), r in zip(sides, r_sides, strict=True):
                dr = self._dr_along(seg, n.speed)
                # r already at round-off zero is not a new event (a flat stretch, or
                # a split handled at this very instant).
                # (Where the side below erodes, the split leaves an eroding tail and
                # a lower edge that jumps over the tail's steep frozen slope, both
                # moving at v at the same point: together they are a jump of r
                # moving with the grains, which is what the equations give there.)
                if dr < 0.0 and r > r_floor:
                    tz = t + r / -dr
                    if tz < best * (1 - 1e-12):
                        best, what = tz, None
        # Two regions meeting (the upper end of one, the lower edge of the next). Tails
        # move downhill at v or faster and lower edges at v or slower, so this is a
        # safety net that should never fire.
        for j in range(len(regions) - 1):
            u, lo = regions[j].upper, regions[j + 1].lower
            ds = u.speed - lo.speed
            if ds > vs:
                tc = t + max(lo.x(t) - u.x(t), 0.0) / ds
                if tc < best:
                    best, what = (
                        tc,
                        (
                            f"method='exact': two rolling regions meet at t = {tc!r}, "
                            + UNSUPPORTED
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

    def _settle_static(self, static: Static, regions, t: float) -> Static:
        """Write the frozen pieces in; keep static nodes only outside the regions."""
        # Pin the pile ahead of each lower edge first: the stale node that anchors
        # the piece ahead may lie where a tail has frozen new grains since. An edge
        # within round-off of a node is pinned at the node: the end of the piece a
        # tail below has frozen up to it (an edge 1 ulp inside that piece lost its
        # pin to the piece, and the piece's end to the merge).
        tol = 1e-12 * self.scale_x
        pins = []
        for reg in regions:
            xl = min(reg.lower.x(t), 0.0)  # a cliff may reach the wall in round-off
            near = [x for x in static.x if abs(x - xl) <= tol]
            if near and reg.lower.mode != "far wall":
                xl = min(near, key=lambda x: abs(x - xl))
            pins.append(xl)
            hl = static.value(xl)
            if reg.lower.mode == "far wall":
                hl = reg.segments[0].h.at(xl, t)  # the bed beyond does not count
            pts = sorted(
                [(x, h) for x, h in zip(static.x, static.h, strict=True) if x != xl]
                + [(xl, hl)]
            )
            static = Static(tuple(p[0] for p in pts), tuple(p[1] for p in pts))
        pins = tuple(pins)
        for reg in regions:
            for e in (reg.lower, reg.upper):
                piece = e.frozen(t) if e is not None else None
                if piece is not None and piece[2] > piece[0]:
                    xa, ha, xb, hb = piece
                    if xb > 0.0:
                        hb = ha + (hb - ha) * (0.0 - xa) / (xb - xa)
                        xb = 0.0
                    static = static.with_piece(xa, ha, xb, hb, merge=True, keep=pins)
        for reg, xl in zip(regions, pins, strict=True):
            xu = 0.0 if reg.upper is None else reg.upper.x(t)
            ends = [(xl, static.value(xl))]
            if reg.upper is not None:  # under a region at the wall nothing is static
                ends.append((xu, static.value(xu)))
            pts = [
                (x, h)
                for x, h in zip(static.x, static.h, strict=True)
                if x < xl or x > xu
            ]
            pts = sorted([*pts, *ends])
            static = Static(tuple(p[0] for p in pts), tuple(p[1] for p in pts))
        return static

    def _handle(self, t, static, regions, tol):
        events = self.events
        foot_before = self._foot(t, static, regions)
        was_foot = bool(regions) and self._edge_is_foot(
            static, regions, regions[0].lower.t0
        )
        speed_before = regions[0].lower.speed if was_foot else 0.0
        old_mode = regions[0].lower.mode if regions else None
        # 1. Lower edges that reached a break of the static pile ahead (before the
        # frozen pieces are written in, which puts a node at every edge).
        snap = []
        for reg in regions:
            lo = reg.lower
            xe = lo.x(t)
            hits = []
            if lo.speed < 0.0:
                hits = [x for x in static.x if abs(x - xe) <= tol and x < lo.x0 - tol]
            snap.append(hits[0] if hits else None)  # snap onto the break: no sliver
        reached = [x is not None for x in snap]
        static = self._settle_static(static, regions, t)
        work = []
        for reg, xs in zip(regions, snap, strict=True):
            xl = min(reg.lower.x(t), 0.0) if xs is None else xs
            if self.x_wall is not None and xl <= self.x_wall + tol:
                xl = self.x_wall
            lo = Edge(xl, t, reg.lower.speed, reg.lower.mode, static.value(xl))
            up = reg.upper
            if up is not None:
                xu = up.x(t)
                up = Edge(xu, t, up.speed, up.mode, static.value(xu))
            work.append([lo, list(reg.segments), list(reg.nodes), up])
        # 2. Nodes that reached the wall leave the region attached to it.
        if work and work[-1][3] is None:
            segs, nodes = work[-1][1], work[-1][2]
            while nodes and nodes[-1].x(t) >= -tol and nodes[-1].speed > 0.0:
                nodes.pop()
                segs.pop()
                events.append(Event(t=t, x=0.0, kind=EventKind.BREAK_REACHES_WALL))
        # 3. Collisions inside each region; a region whose edges meet is gone.
        alive = []
        for w in work:
            if self._collide(w, t, tol, static, work):
                alive.append(w)
            else:
                static = self._freeze_region(static, w, t)
                events.append(Event(t=t, x=w[0].x(t), kind=EventKind.ROLLING_CLOSES))
        work = alive
        # 4. The inflow stopped: the top region lets go of the wall.
        # It also lets go when r0 only touches zero over a depositing layer: r would
        # go below zero on the characteristic leaving the wall (dr/dt = v_u (h_x -
        # theta_f) < 0 there), so a dry stretch opens and a new front starts.
        r0, dr0 = self._inflow_piece(t)
        if work and work[-1][3] is None and r0 <= self.r_tiny:
            wall_hx = work[-1][1][-1].h.sx
            if dr0 <= 0.0 or wall_hx < self.th * (1 - 1e-12):
                work[-1][3] = Edge(0.0, t, 0.0, "tail", work[-1][1][-1].h.at(0.0, t))
        # 5. A region that no longer carries any grains freezes where it is; one
        # whose r reached zero at an interior minimum splits in two.
        split = []
        for w in work:
            if w[3] is not None and self._drained(w, t):
                static = self._freeze_region(static, w, t)
                events.append(Event(t=t, x=w[0].x(t), kind=EventKind.ROLLING_CLOSES))
                continue
            parts, dried = self._dry_segments(w, t)
            for piece in dried:
                static = static.with_piece(*piece)
            for part in parts:
                split.extend(self._split(part, t, tol))
        work = split
        # 6. The edges: each tail first (the lower edge above it may start on it).
        regs: list[Region] = []
        for w in work:
            if w[3] is not None:
                w[3] = self._rebuild_tail(w, t)
        frozen_view = [Region(w[0], tuple(w[1]), tuple(w[2]), w[3]) for w in work]
        for j, w in enumerate(work):
            below = frozen_view[:j]
            self._rebuild_lower(w, t, static, below, tol)
            regs.append(Region(w[0], tuple(w[1]), tuple(w[2]), w[3]))
        # 7. The wall: q must follow r0(t) + k h(0, t).
        if regs and regs[-1].upper is None:
            reg = regs[-1]
            wall = reg.segments[-1]
            q_new = self._wall_q(wall.h, t)
            if not wall.q.same_as(q_new, 0.0, t, tol):
                regs[-1] = replace(
                    reg,
                    segments=(*reg.segments, Segment(wall.h, q_new)),
                    nodes=(*reg.nodes, Node(0.0, t, -self.v, "q")),
                )
                if abs(t - self._next_inflow_break(t - 1e-9 * (1 + t))) <= 1e-12 * (
                    1 + t
                ):
                    events.append(Event(t=t, x=0.0, kind=EventKind.INFLOW_BREAK))
        # Never return a state that Eq. (e1) forbids: r < 0 anywhere would mean an
        # event was missed, and the answer would be silently wrong.
        for reg in regs:
            bounds = [reg.lower.x(t)] + [n.x(t) for n in reg.nodes]
            for seg, x in zip(reg.segments, bounds, strict=True):
                if self._r_at(seg, x, t) < -1e-9 * (self.scale_v + abs(seg.q.at(x, t))):
                    raise ValueError(
                        f"method='exact': internal inconsistency at t = {t!r}, "
                        f"x = {x!r} (r < 0); please report this case and use "
                        "method='grid'"
                    )
        # 8. The foot: did it stop or restart?
        speed_after = self._foot_speed(static, regs, t)
        at_far_wall = bool(regs) and regs[0].lower.mode in ("far wall", "cliff")
        if at_far_wall:
            pass  # reaching the far wall is its own event (_rebuild_far_wall)
        elif old_mode == "jump" and regs and regs[0].lower.mode != "jump":
            events.append(
                Event(t=t, x=regs[0].lower.x(t), kind=EventKind.JUMP_VANISHES)
            )
        if at_far_wall:
            pass
        elif speed_before < 0.0 and speed_after >= 0.0:
            events.append(Event(t=t, x=foot_before, kind=EventKind.FRONT_STOPS))
            self._stopped_once = True
        elif speed_before >= 0.0 and speed_after < 0.0 and t > 0.0:
            kind = (
                EventKind.FRONT_RESTARTS
                if self._stopped_once
                else EventKind.FRONT_REACHES_PILE_BREAK
            )
            events.append(Event(t=t, x=foot_before, kind=kind))
        elif regs and reached[0] and speed_after < 0.0:
            xe = regs[0].lower.x(t)
            if self._static_slope_left(static, [], xe, t) > self.th:
                events.append(Event(t=t, x=xe, kind=EventKind.EROSION_STARTS))
            elif self._edge_is_foot(static, regs, t):
                events.append(Event(t=t, x=xe, kind=EventKind.FRONT_REACHES_PILE_BREAK))
        return static, regs

    def _collide(self, w, t, tol, static, work) -> bool:
        """Remove vanished segments of one region; False if the region vanished."""
        events = self.events
        vs = 1e-12 * (self.v + self.vu)
        changed = True
        while changed:
            changed = False
            lo, segs, nodes, up = w
            pos = [lo.x(t)] + [n.x(t) for n in nodes] + [0.0 if up is None else up.x(t)]
            spd = (
                [lo.speed]
                + [n.speed for n in nodes]
                + [0.0 if up is None else up.speed]
            )
            for i in range(len(segs)):
                gap = pos[i + 1] - pos[i]
                if gap > tol or spd[i] <= spd[i + 1] - vs:
                    continue
                if len(segs) == 1:
                    if lo.speed > 0.0:  # a climbing edge (a cliff) reached the top
                        if up is not None and self._r_at(segs[0], pos[0], t) > 1e-9 * (
                            self.scale_v + abs(segs[0].q.at(pos[0], t))
                        ):
                            raise ValueError(
                                f"method='exact': at t = {t!r} a tail meets the cliff "
                                "a far wall sent uphill (an edge at a step of h: no "
                                "front condition covers it), " + UNSUPPORTED
                            )
                        return False  # the cliff reached the wall or met the tail
                    if up is not None:
                        return False  # lower and upper edge met: the region is gone
                    break  # the only segment at the wall; the edge handles it
                if i in (0, len(segs) - 1):
                    # An edge that meets the h step a silo's far wall sent uphill
                    # would freeze it into a vertical step of the static pile.
                    j = 0 if i == 0 else len(nodes) - 1
                    xn = pos[j + 1]
                    dh = segs[j + 1].h.at(xn, t) - segs[j].h.at(xn, t)
                    if abs(dh) > 1e-9 * (self.scale_v + abs(segs[j].h.at(xn, t))):
                        raise ValueError(
                            f"method='exact': at t = {t!r}, x = {xn!r} an edge of the "
                            "rolling layer " + STEP + UNSUPPORTED
                        )
                if i == 0:
                    node = nodes.pop(0)
                    segs.pop(0)
                    if node.kind == "q":
                        regions = [
                            Region(x[0], tuple(x[1]), tuple(x[2]), x[3]) for x in work
                        ]
                        kind = (
                            EventKind.BREAK_REACHES_FAR_WALL
                            if lo.mode == "far wall"
                            else EventKind.BREAK_REACHES_FRONT
                            if self._edge_is_foot(static, regions, t) and w is work[0]
                            else EventKind.BREAK_REACHES_EDGE
                        )
                        events.append(Event(t=t, x=lo.x(t), kind=kind))
                elif i == len(segs) - 1:
                    nodes.pop()
                    segs.pop()
                else:
                    x = 0.5 * (pos[i] + pos[i + 1])
                    new_nodes, mid = self._classify(segs[i - 1], segs[i + 1], x, t, tol)
                    nodes[i - 1 : i + 1] = new_nodes
                    segs[i - 1 : i + 2] = [segs[i - 1], *mid, segs[i + 1]]
                    if not new_nodes:
                        segs.pop(i)  # identical neighbours merge
                changed = True
                break
        return True

    def _drained(self, w, t) -> bool:
        """True if r is zero (to round-off) everywhere in the region.

        Zero relative to the region's own q, or, for a sliver (narrower than 1e-9 of
        the pile), relative to the problem's scale: a region whose tail is about to
        catch its lower edge at the foot of the pile, where h, hence q, is itself
        near zero (the tail rule then met r_x > 0 at r ~ 1e-15 and refused it as a
        flat r = 0 stretch).
        """
        lo, segs, nodes, up = w
        xs = [lo.x(t)] + [n.x(t) for n in nodes] + [up.x(t)]
        vals = [self._r_at(segs[0], xs[0], t)]
        vals += [self._r_at(segs[i], xs[i + 1], t) for i in range(len(nodes))]
        vals.append(self._r_at(segs[-1], xs[-1], t))
        scale = (
            max(abs(sg.q.at(x, t)) for sg, x in zip(segs, xs, strict=False)) + 1e-300
        )
        if max(vals) <= 1e-10 * scale:
            return True
        width = max(xs[-1] - xs[0], 0.0)
        return (
            max(abs(v) for v in vals) <= 1e-12 * self.scale_v
            and width <= 1e-9 * self.scale_x
        )

    def _freeze_region(self, static: Static, w, t) -> Static:
        """Write the static h of a region that stops rolling into the static pile."""
        lo, segs, nodes, up = w
        xs = [lo.x(t)] + [n.x(t) for n in nodes] + [0.0 if up is None else up.x(t)]
        if lo.mode == "cliff" and xs[-1] - xs[0] <= 1e-12 * self.scale_x:
            return static  # a cliff at the wall: its own frozen piece is the pile
        for i, seg in enumerate(segs):
            a, b = xs[i], max(xs[i + 1], xs[i])
            if b > a:
                static = static.with_piece(a, seg.h.at(a, t), b, seg.h.at(b, t))
        return static

    def _dry_segments(self, w, t):
        """Cut out segments where r has just reached zero all along at once.

        With r_x = 0 in a segment (q_x = k h_x) and grains depositing there, the
        whole segment runs dry at the same instant: it freezes, the part below gets a
        tail at its lower end and the part above a lower edge at its upper end.
        Returns the remaining parts and the frozen pieces (x_a, h_a, x_b, h_b).
        """
        lo, segs, nodes, up = w
        if len(segs) < 2:
            return [w], []
        bounds = [lo.x(t)] + [n.x(t) for n in nodes] + [0.0 if up is None else up.x(t)]
        scale = max(abs(sg.q.at(bounds[i], t)) for i, sg in enumerate(segs)) + 1e-300
        last = len(segs) - 1 if up is not None else len(segs) - 2
        for i in range(last + 1):
            seg, a, b = segs[i], bounds[i], bounds[i + 1]
            dry = all(
                abs(self._r_at(seg, x, t)) <= 1e-10 * scale
                for x in (a, 0.5 * (a + b), b)
            )
            if not dry or b <= a or seg.q.st - self.k * seg.h.st >= 0.0:
                continue
            for j, x in ((i - 1, a), (i + 1, b)):
                if 0 <= j < len(segs) and abs(segs[j].h.at(x, t) - seg.h.at(x, t)) > (
                    1e-9 * (self.scale_v + abs(seg.h.at(x, t)))
                ):
                    raise ValueError(
                        f"method='exact': at t = {t!r}, x = {x!r} an edge of the "
                        "rolling layer " + STEP + UNSUPPORTED
                    )
            self.events.append(Event(t=t, x=a, kind=EventKind.ROLLING_CLOSES))
            piece = (a, seg.h.at(a, t), b, seg.h.at(b, t))
            parts = []
            if i > 0:
                parts.append(
                    [lo, segs[:i], nodes[: i - 1], Edge(a, t, 0.0, "tail", 0.0)]
                )
            if i < len(segs) - 1:
                edge = Edge(b, t, 0.0, "advancing", seg.h.at(b, t))
                rest, more = self._dry_segments(
                    [edge, segs[i + 1 :], nodes[i + 1 :], up], t
                )
                return parts + rest, [piece, *more]
            return parts, [piece]
        return [w], []

    def _split(self, w, t, tol):
        """Split a region where r has just reached zero at an interior node.

        Only a true minimum splits: r ~ 0 at the node and r > 0 inside the segments on
        both sides (a segment that carries no grains at all is left alone).
        """
        lo, segs, nodes, up = w
        if not nodes:
            return [w]
        bounds = [lo.x(t)] + [n.x(t) for n in nodes] + [0.0 if up is None else up.x(t)]
        scale = (
            max(
                abs(self._r_at(sg, 0.5 * (bounds[i] + bounds[i + 1]), t))
                for i, sg in enumerate(segs)
            )
            + 1e-300
        )
        i = 0
        while i < len(nodes):
            # Nodes that sit together (an h and a q break just parted) form one
            # junction; look at the segments on either side of the group.
            j = i
            while j + 1 < len(nodes) and bounds[j + 2] - bounds[i + 1] <= tol:
                j += 1
            x = bounds[i + 1]
            mid_l = 0.5 * (bounds[i] + x)
            mid_r = 0.5 * (bounds[j + 1] + bounds[j + 2])
            r_l = self._r_at(segs[i], x, t)
            r_r = self._r_at(segs[j + 1], x, t)
            if (
                min(r_l, r_r) <= 1e-10 * scale
                and self._r_at(segs[i], mid_l, t) > 1e-8 * scale
                and self._r_at(segs[j + 1], mid_r, t) > 1e-8 * scale
            ):
                h_l, h_r = segs[i].h.at(x, t), segs[j + 1].h.at(x, t)
                if abs(h_l - h_r) > 1e-9 * (self.scale_v + abs(h_l)):
                    raise ValueError(
                        f"method='exact': at t = {t!r}, x = {x!r} an edge of the "
                        "rolling layer " + STEP + UNSUPPORTED
                    )
                # Where r jumps at the node, the side that is not dry keeps its
                # jump: a tail or a front that moves with it at v.
                self.events.append(Event(t=t, x=x, kind=EventKind.ROLLING_CLOSES))
                tail_mode = "tail jump" if r_l > 1e-10 * scale else "tail"
                tail = Edge(x, t, 0.0, tail_mode, segs[i].h.at(x, t))
                left = [lo, segs[: i + 1], nodes[:i], tail]
                front_mode = "jump" if r_r > 1e-10 * scale else "advancing"
                right = [
                    Edge(x, t, 0.0, front_mode, segs[j + 1].h.at(x, t)),
                    segs[j + 1 :],
                    nodes[j + 1 :],
                    up,
                ]
                return [left, *self._split(right, t, tol)]
            i = j + 1
        return [w]


def _paper_case(problem: Problem) -> str | None:
    """ "i" or "ii" when the problem is one of the paper's cases, else None."""
    if problem.model.far_wall is not None or not isinstance(
        problem.inflow, ConstantInflow
    ):
        return None
    if isinstance(problem.initial, EmptyBed):
        return "i"
    if isinstance(problem.initial, CriticalPile):
        return "ii" if problem.initial.d > 0.0 else "i"  # d = 0: the empty bed
    return None


def run_exact(problem: Problem, t_end: float, **options) -> ExactRun:
    """Run the event-driven solver on [0, t_end] and return its state history."""
    return ExactRun(problem, t_end, **options)


#: Relative tolerance of "at t_end" for events.
END_RTOL = 1e-12

#: Largest relative mass defect a returned exact solution may have.
MASS_RTOL = 1e-8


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
    # All output times at once, snapshot by snapshot (tracking/sample.py).
    sampler = Sampler(run, te)
    fronts = sampler.front
    x_min = min(float(np.min(fronts)), min(problem.initial_profile()[0]))
    x_min = x_min * 1.05 if x_min < 0 else -1.0
    if run.x_wall is not None:
        x_min = max(x_min, run.x_wall)  # nothing lies beyond a silo's far wall
    x = np.linspace(x_min, 0.0, nx)
    samples = sampler.on(x)
    r, h, total, wall = samples.r, samples.h, samples.total, samples.wall
    poured = problem.initial_mass() + problem.poured(te)
    events = tuple(e for e in run.events if e.t <= t_end * (1 + END_RTOL))
    scale = max(float(np.max(np.abs(poured))), 1e-300)
    worst = float(np.max(np.abs(total - poured)))
    if worst > MASS_RTOL * scale:
        # The march conserves grains to round-off (1e-11 in every random family
        # tested): a larger defect means a transition went wrong. Say so rather than
        # return a wrong pile.
        j = int(np.argmax(np.abs(total - poured)))
        raise ValueError(
            f"method='exact': internal inconsistency, grains not conserved (defect "
            f"{worst / scale:.2g} of the grains at t = {float(te[j])!r}); please "
            "report this case and use method='grid'"
        )
    case = _paper_case(problem)
    if case is not None:
        labels = paper_labels(events, case)
        events = tuple(
            replace(e, label=lab) if lab else e
            for e, lab in zip(events, labels, strict=True)
        )
    # The static pile beyond x_min (none, by construction) would be missed above.
    return Solution(
        t=te,
        x=x,
        r=r,
        h=h,
        front=fronts,
        events=events,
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
