"""The browser explorer, ``heapflow explore``: a local Panel app on the library.

- :mod:`heapflow.web.model`: the logic in plain Python (no Panel): page values ->
  :class:`~heapflow.Problem` -> :class:`~heapflow.Solution`, headline numbers,
  frames for the time slider, TOML and NetCDF downloads. Unit-tested.
- :mod:`heapflow.web.app`: the thin Panel/Bokeh layout on top, and :func:`serve`.

Panel and Bokeh are imported only by :mod:`heapflow.web.app`, so neither
``import heapflow`` nor ``import heapflow.web.model`` loads them.
"""

from __future__ import annotations

__all__ = ["serve"]


def serve(port: int = 0, *, show: bool = False, address: str = "127.0.0.1") -> None:
    """Serve the explorer on ``address:port`` until interrupted (see :mod:`.app`)."""
    from .app import serve as _serve

    _serve(port=port, show=show, address=address)
