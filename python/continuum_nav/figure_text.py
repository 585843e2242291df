"""Titles that fit their figure: every figure of the package (run figures, animation frames,
benchmark plots) passes through :func:`fit_titles` before it is saved.

A title wider than the figure is wrapped onto more lines at word boundaries (measured with the
figure's own renderer, so fonts and dpi count), and a figure title that would stick out above the
top edge is moved down into the figure. Nothing here draws data.
"""

from __future__ import annotations

import textwrap
from typing import Any, Iterator

__all__ = ["fit_titles", "title_artists"]

#: Room kept free at the figure's edges [pixels].
MARGIN_PX = 4.0


def title_artists(fig: Any) -> Iterator[Any]:
    """Every non-empty title of ``fig``: its suptitle, those of its subfigures, and the axes titles
    (left, centre, right), subfigures' axes included."""
    stack = [fig]
    while stack:
        f = stack.pop()
        sup = getattr(f, "_suptitle", None)
        if sup is not None and sup.get_text():
            yield sup
        for ax in f.axes if f is fig else f.get_axes():
            for loc in ("title", "_left_title", "_right_title"):
                text = getattr(ax, loc, None)
                if text is not None and text.get_text():
                    yield text
        stack.extend(getattr(f, "subfigs", []))


def _wrap(text: Any, max_px: float, renderer: Any) -> None:
    """Rewraps ``text`` (a matplotlib Text) onto more lines until it is at most ``max_px`` wide."""
    words = " ".join(text.get_text().split("\n")).split()
    if not words:
        return
    original = " ".join(words)
    # at spaces first; then also after hyphens; a word still too long is split as a last resort
    for hyphens, long_words in ((False, False), (True, False), (True, True)):
        width = len(original)
        while width > 8 and text.get_window_extent(renderer).width > max_px:
            width = max(8, int(width * 0.85))
            text.set_text(textwrap.fill(original, width, break_long_words=long_words, break_on_hyphens=hyphens))
        if text.get_window_extent(renderer).width <= max_px:
            return
        text.set_text(original)


def fit_titles(fig: Any) -> Any:
    """Wraps every title of ``fig`` that is wider than the figure and moves a figure title that
    pokes out above it back in; returns ``fig``.

    Axes titles are centred on their axes, so one is wrapped to the smaller of the figure's width
    and twice its distance from the nearer side edge; the layout is drawn once to know where they
    sit (constrained layouts then make room for the extra lines on the next draw).
    """
    renderer = fig.canvas.get_renderer()
    fig_w, fig_h = fig.bbox.width, fig.bbox.height
    for text in title_artists(fig):
        _wrap(text, fig_w - 2 * MARGIN_PX, renderer)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for text in title_artists(fig):
        box = text.get_window_extent(renderer)
        if box.x0 < 0 or box.x1 > fig_w:
            centre = 0.5 * (box.x0 + box.x1)
            room = 2 * min(centre, fig_w - centre) - 2 * MARGIN_PX
            _wrap(text, max(room, 0.3 * fig_w), renderer)
        box = text.get_window_extent(renderer)
        sup: Any = getattr(fig, "_suptitle", None)
        if sup is not None and text is sup and box.y1 > fig_h - MARGIN_PX:
            x, y = sup.get_position()
            sup.set_position((x, y - (box.y1 - fig_h + MARGIN_PX) / fig_h))
    return fig
