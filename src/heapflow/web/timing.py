"""Browser-side timing of a slider move, for the end-to-end test and the benchmark.

:func:`time_slider_moves` takes a Playwright ``Page`` showing the explorer (it does
not import Playwright itself) and measures, inside the page, the time from setting
the time slider to the first animation frame painted after the profile plot has
received the new state: input event -> websocket -> server (``sol.sol(t)``) ->
websocket -> BokehJS model update -> paint.
"""

from __future__ import annotations

__all__ = ["SLIDER_JS", "time_slider_moves"]

#: Runs in the page with the slider element and a frame number; resolves with
#: [ms to model update, ms to the paint after it].
SLIDER_JS = """
(el, frame) => new Promise((resolve, reject) => {
  const doc = window.Bokeh.documents[0];
  const title = doc.get_model_by_name('profiles').title;
  const before = title.text;
  let done = false;
  const t0 = performance.now();
  const finish = () => {
    if (done) return;
    done = true;
    const t1 = performance.now();
    // Two frames: the first runs BokehJS's pending paint, the second starts
    // after that paint reached the screen.
    requestAnimationFrame(() => requestAnimationFrame(
      () => resolve([t1 - t0, performance.now() - t0])));
  };
  title.properties.text.change.connect(() => { if (title.text !== before) finish(); });
  const poll = () => {
    if (done) return;
    if (title.text !== before) { finish(); return; }
    if (performance.now() - t0 > 10000) {
      reject(new Error('no update in 10 s'));
      return;
    }
    setTimeout(poll, 2);
  };
  el.value = String(frame);
  el.dispatchEvent(new Event('input', {bubbles: true}));
  el.dispatchEvent(new Event('change', {bubbles: true}));
  setTimeout(poll, 2);
})
"""


def time_slider_moves(page, n: int = 10, warmup: int = 2) -> list[float]:
    """Move the explorer's time slider ``n`` times; the latency of each [s].

    Parameters
    ----------
    page : playwright.sync_api.Page
        A page showing ``heapflow explore``, loaded.
    n : int
        Timed moves.
    warmup : int
        Untimed moves first.

    Returns
    -------
    list of float
        Seconds from the input event to the paint after the plot's update.
    """
    slider = page.locator(".hf-player input[type=range]").first
    lo = int(slider.get_attribute("min") or 0)
    hi = int(slider.get_attribute("max") or 200)
    current = int(slider.evaluate("el => el.value"))
    out: list[float] = []
    for i in range(warmup + n):
        # Spread the frames over the run, never the current one.
        frame = lo + (37 * (i + 1) + 11) % (hi - lo + 1)
        if frame == current:
            frame = lo + (frame - lo + 1) % (hi - lo + 1)
        _, paint = slider.evaluate(SLIDER_JS, frame)
        current = frame
        if i >= warmup:
            out.append(paint / 1e3)
    return out
