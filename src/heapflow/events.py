"""Events: the physical transitions of a pile's evolution, as frozen records.

An :class:`Event` is where and when the structure of the solution changes: a break of
r or h reaches the wall, a downhill break of r overtakes the front, the jump at the
front vanishes, the front stops or restarts, ... ``label`` is the paper's name for the
instant where there is one (``"t3"``, ``"t1-"``). Core module: no heavy imports.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ["Event", "EventKind", "FrontKind"]


class EventKind(enum.Enum):
    """What happens at an event."""

    BREAK_REACHES_WALL = "break reaches the wall"
    BREAK_REACHES_FRONT = "downhill break reaches the front"
    BREAK_REACHES_EDGE = "downhill break reaches the rolling edge above the foot"
    JUMP_VANISHES = "jump at the front vanishes"
    FRONT_STOPS = "front stops"
    FRONT_RESTARTS = "front restarts"
    FRONT_REACHES_PILE_BREAK = "front reaches a break of the static pile"
    ROLLING_OPENS = "rolling region opens in the interior"
    ROLLING_CLOSES = "rolling region closes in the interior"
    INFLOW_BREAK = "a break of the inflow enters"
    EROSION_STARTS = "erosion starts"
    FRONT_KINK = "kink of the front trajectory"
    WALL_KINK = "kink of the wall height"


class FrontKind(enum.Enum):
    """How the foot of the pile moves during an interval."""

    JUMP = "jump front, speed v"
    CONTINUOUS = "continuous advancing front"
    MOTIONLESS = "motionless front"
    STEP = "critical-slope step climbing uphill at v_u"


@dataclass(frozen=True, slots=True, kw_only=True)
class Event:
    """One transition of the solution.

    Parameters
    ----------
    t : float
        Time of the event [T].
    x : float
        Position of the event [L] (the wall is x = 0).
    kind : EventKind
        The physical transition.
    label : str
        The paper's name for the instant (``"t1"``, ``"t2-"``), or ``""``.
    """

    t: float
    x: float
    kind: EventKind
    label: str = ""
