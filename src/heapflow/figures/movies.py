"""Animated "movies" of r(x, t) and h(x, t), with the event times marked.

The paper calls Figs. 1 and 5 movies of the profiles; here they are real ones. MP4
when ffmpeg is on PATH, otherwise an animated GIF through Pillow.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from . import _style as S
from ._source import as_source

__all__ = ["movie_suffix", "write_movie"]


def movie_suffix() -> str:
    """ ".mp4" if ffmpeg is available, else ".gif"."""
    return ".mp4" if shutil.which("ffmpeg") else ".gif"


def write_movie(
    obj,
    t_max: float,
    path: str | Path,
    *,
    title: str = "",
    n_frames: int = 40,
    fps: int = 8,
    dpi: int = 72,
) -> Path:
    """Write a movie of r and h of ``obj`` (a closed form or an exact Solution).

    Parameters
    ----------
    obj : closed form or Solution
    t_max : float
        Last instant [T].
    path : str or Path
        Output file; the suffix decides the format (".gif" or ".mp4").
    title : str
        Text above the plot.
    n_frames, fps, dpi : int
        Frames, frames per second, resolution.

    Returns
    -------
    Path
        The file written.
    """
    from matplotlib.animation import FFMpegWriter, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    src = as_source(obj)
    path = Path(path)
    times = np.linspace(t_max / n_frames, t_max, n_frames)
    events = [e for e in src.events(t_max) if e.label]
    seen: dict[str, float] = {}
    for e in events:
        seen.setdefault(e.label, e.t)
    states = [src.state(float(t)) for t in times]
    x_lo = 1.05 * float(min(np.min(src.front(times)), -1e-12))
    y_hi = 1.1 * max(max(np.max(s[1]), np.max(s[2])) for s in states)
    with S.style():
        fig = S.new_figure(S.COLUMN * 1.3, 3.0, layout="constrained")
        FigureCanvasAgg(fig)
        ax, bar = fig.subplots(2, 1, gridspec_kw={"height_ratios": [5.0, 1.0]})
        (line_h,) = ax.plot([], [], color=S.C_H, lw=1.3, label="static $h$")
        (line_r,) = ax.plot([], [], color=S.C_R, ls="--", lw=1.2, label="rolling $r$")
        ax.set_xlim(x_lo, 0.0)
        ax.set_ylim(0.0, y_hi)
        ax.set_xlabel("position $x$ [L]")
        ax.set_ylabel("[L]")
        ax.legend(loc="upper left")
        stamp = ax.text(0.98, 0.95, "", transform=ax.transAxes, ha="right", va="top")
        if title:
            ax.set_title(title, fontsize=8)
        # The time bar: every labelled event as a tick, the present as a red cursor.
        bar.set_xlim(0.0, t_max)
        bar.set_ylim(0.0, 1.0)
        bar.set_yticks([])
        bar.set_xlabel("time $t$ [T]")
        bar.tick_params(top=False)
        for k, (label, t) in enumerate(sorted(seen.items(), key=lambda kv: kv[1])):
            bar.axvline(t, color="0.4", lw=0.6)
            tex = label[1:].rstrip("-")
            name = f"$t_{{{tex}}}" + ("^-$" if label.endswith("-") else "$")
            bar.text(t, 0.15 + 0.45 * (k % 2), name, fontsize=6, ha="center")
        cursor = bar.axvline(0.0, color=S.C_UP, lw=1.5)
        fill = [None]

        def draw(i: int):
            x, r, h, t = states[i]
            line_h.set_data(x, h)
            line_r.set_data(x, r)
            if fill[0] is not None:
                fill[0].remove()
            fill[0] = ax.fill_between(x, 0.0, h, color=S.C_H_FILL, lw=0, zorder=0)
            last = [lab for lab, te in seen.items() if te <= t]
            stamp.set_text(
                f"$t = {t:.3f}$" + (f"   (after {last[-1]})" if last else "")
            )
            cursor.set_xdata([t, t])

        writer = (
            FFMpegWriter(fps=fps) if path.suffix == ".mp4" else PillowWriter(fps=fps)
        )
        with writer.saving(fig, str(path), dpi=dpi):
            for i in range(n_frames):
                draw(i)
                writer.grab_frame()
    return path
