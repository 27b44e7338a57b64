"""What an exact run looks like at a time: its foot and its (r, h) profiles.

:class:`StateView` is a mixin of :class:`heapflow.tracking.solver.ExactRun`: it reads
the snapshots the march records. Core module: NumPy only.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ..profiles import PiecewiseLinear
from .sample import clamp_roundoff
from .state import Region, Static, gap_edges

__all__ = ["Snapshot", "StateView"]


@dataclass(frozen=True, slots=True)
class Snapshot:
    """The state on [t_start, next event): all positions move linearly inside."""

    t_start: float
    static: Static
    regions: tuple[Region, ...]


class StateView:
    """The foot of the pile and the exact profiles, at any time."""

    # -------------------------------------------------------------- the foot
    def _static_value_at(self, static, edges, x: float, t: float) -> float:
        """Static h at x in a gap between regions, bounded by ``edges`` (gap_edges)."""
        for e in edges:
            piece = e.frozen(t) if e is not None else None
            if piece is not None and piece[0] <= x <= piece[2]:
                return e.h0 + e.freeze * (x - e.x0)
        return static.value(x)

    def _static_points(self, static, edges, a: float, b: float, t: float):
        """(x, h) of the static pile on [a, b], a gap between rolling regions, sorted.

        ``edges`` bound the gap (:func:`gap_edges`); only their frozen pieces lie in
        it. A piece of another edge may reach into the gap where two edges move
        together (a tail and the lower edge above it, both at v): that part of it is
        under a region, and reading it put the wrong static h under the next region
        up (grains gained by 1e-3 between two events, caught by the mass check).
        """
        pieces = []
        for e in edges:
            piece = e.frozen(t) if e is not None else None
            if piece is not None:
                pieces.append(piece)
        # (x, rank, h): where two sources give a point, a piece being frozen right
        # now wins over a stale node of the pile (the bed at a silo's far wall).
        pts = []
        for x, h in zip(static.x, static.h, strict=True):
            if a < x < b and not any(p[0] < x < p[2] for p in pieces):
                pts.append((x, 2, h))
        for p in pieces:
            for x, h in ((p[0], p[1]), (p[2], p[3])):
                if a <= x <= b:
                    pts.append((x, 0, h))
        for x in (a, b):
            if np.isfinite(x):
                pts.append((x, 1, self._static_value_at(static, edges, x, t)))
        pts.sort()
        out = []
        for x, _, h in pts:
            if not out or x > out[-1][0]:
                out.append((x, h))
        return out

    def _static_foot(self, static, regions, t, below: float) -> float | None:
        pts = self._static_points(static, gap_edges(regions, 0), -np.inf, below, t)
        for i, (x, h) in enumerate(pts):
            if h > 1e-14:
                return pts[i - 1][0] if i > 0 else x
        return None

    def _edge_is_foot(self, static, regions, t) -> bool:
        if not regions:
            return False
        xe = regions[0].lower.x(t)
        foot = self._static_foot(static, regions, t, xe)
        return foot is None or foot >= xe - 1e-12 * self.scale_x

    def _foot(self, t, static, regions) -> float:
        if not regions:
            foot = self._static_foot(static, regions, t, 0.0)
            return 0.0 if foot is None else foot
        xe = regions[0].lower.x(t)
        foot = self._static_foot(static, regions, t, xe)
        return xe if foot is None else min(foot, xe)

    def _foot_speed(self, static, regions, t) -> float:
        if not regions:
            return 0.0
        return regions[0].lower.speed if self._edge_is_foot(static, regions, t) else 0.0

    # ---------------------------------------------------------------- output
    def _snapshot_at(self, t: float) -> Snapshot:
        i = max(bisect.bisect_right(self.starts, t) - 1, 0)
        return self.snapshots[i]

    def _check_time(self, t) -> float:
        """``t`` as a float in [0, t_end]; a ValueError otherwise.

        The march stops at t_end: beyond it the last snapshot's nodes would be moved
        on past events that were never handled (nodes crossing, r < 0), and before 0
        the first one's run backwards. Both gave a wrong (r, h) without an error.
        """
        try:
            value = float(t)
        except (TypeError, ValueError):
            raise ValueError(
                f"t = {t!r}; the exact solution takes one time (a number) at a time"
            ) from None
        if not (math.isfinite(value) and 0.0 <= value <= self.t_end * (1 + 1e-12)):
            raise ValueError(
                f"t = {value!r}; the exact solution is known on [0, t_end] = "
                f"[0, {self.t_end!r}] only (solve to a later t_end)"
            )
        return min(value, self.t_end)

    def front(self, t: float) -> float:
        """Foot of the pile at time t [L], 0 <= t <= t_end."""
        t = self._check_time(t)
        s = self._snapshot_at(t)
        return self._foot(t, s.static, s.regions)

    def state(self, t: float) -> tuple[PiecewiseLinear, PiecewiseLinear]:
        """The exact (r, h) at time t as piecewise-linear profiles.

        r jumps at a jump front, behind an eroding tail and where a q node carries a
        jump; h is continuous except for the step a silo's far wall sends uphill.
        Only 0 <= t <= t_end (a ValueError otherwise).
        """
        xs, rs, hs = self.state_nodes(self._check_time(t))
        return PiecewiseLinear(xs, rs), PiecewiseLinear(xs, hs)

    def state_nodes(self, t: float) -> tuple[list, list, list]:
        """The nodes (x, r, h) of :meth:`state` at a checked time t [L].

        x is non-decreasing; a jump of r or h is two nodes at one x (left limit,
        then right limit).
        """
        s = self._snapshot_at(t)
        st, regions = s.static, s.regions
        pts = []  # (x, r left, r right, h left, h right)
        left = -np.inf
        for j, reg in enumerate(regions):
            xl = reg.lower.x(t)
            gap = gap_edges(regions, j)
            pts += [
                (x, 0.0, 0.0, h, h)
                for x, h in self._static_points(st, gap, left, xl, t)
                if x < xl
            ]
            xu = 0.0 if reg.upper is None else reg.upper.x(t)
            bounds = [xl] + [min(max(n.x(t), xl), xu) for n in reg.nodes] + [xu]
            r_left = 0.0
            h_left = None
            for i, seg in enumerate(reg.segments):
                a, b = bounds[i], max(bounds[i + 1], bounds[i])
                ra = max(self._r_at(seg, a, t), 0.0)
                h_a = seg.h.at(a, t)
                if i == 0 and reg.lower.mode == "cliff":
                    h_left = self._static_value_at(st, gap, a, t)
                elif i == 0 and reg.lower.mode != "far wall":
                    h_a = self._static_value_at(st, gap, a, t)
                pts.append((a, r_left, ra, h_a if h_left is None else h_left, h_a))
                r_left = max(self._r_at(seg, b, t), 0.0)
                h_left = seg.h.at(b, t)
            end_r = r_left if reg.upper is None else 0.0
            pts.append((xu, r_left, end_r, h_left, h_left))
            left = xu
        if left < 0.0:
            pts += [
                (x, 0.0, 0.0, h, h)
                for x, h in self._static_points(
                    st, gap_edges(regions, len(regions)), left, 0.0, t
                )
                if x > left
            ]
        if not pts:
            h0 = st.value(0.0)
            pts = [(0.0, 0.0, 0.0, h0, h0)]
        merged = [list(pts[0])]
        for p in pts[1:]:
            if p[0] == merged[-1][0]:
                merged[-1][2] = p[2]
                merged[-1][4] = p[4]
            else:
                merged.append(list(p))
        xs, rs, hs = [], [], []
        scale_r = max(1e-300, max(abs(p[2]) for p in merged))
        scale_h = max(1e-300, max(abs(p[4]) for p in merged))
        for x, rl, rr, hl, hr in merged:
            if abs(rl - rr) > 1e-12 * scale_r or abs(hl - hr) > 1e-12 * scale_h:
                xs += [x, x]
                rs += [rl, rr]
                hs += [hl, hr]
            else:
                xs.append(x)
                rs.append(rr)
                hs.append(hr)
        # h computed as a difference comes out as -1e-16 where it is zero.
        hs = clamp_roundoff(hs, 1e-12 * self.scale_v).tolist()
        return xs, rs, hs
