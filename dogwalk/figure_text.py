"""Titles that fit their figure: :func:`fit_titles` breaks a title that would run past the figure's edge
(``dogwalk.plotting.save_figure`` calls it before saving)."""

from __future__ import annotations

import re
from typing import Any

#: An unescaped "$": where mathtext begins or ends.
_DOLLAR = re.compile(r"(?<!\\)\$")


def _words(line: str) -> list[tuple[str, str]]:
    """``line`` as (joiner, piece) pairs to break between: its words (joined by a space), a path's parts
    after each "/" (joined by nothing), and a mathtext span (``$...$``) kept whole. Matplotlib reads a line
    as mathtext only where its unescaped "$" are even in number; otherwise a "$" is plain text."""
    math = len(_DOLLAR.findall(line)) % 2 == 0
    words: list[str] = []
    for word in line.split(" "):
        if math and words and len(_DOLLAR.findall(words[-1])) % 2:  # inside a $...$ span: no break here
            words[-1] += " " + word
        else:
            words.append(word)
    pieces: list[tuple[str, str]] = []
    for word in words:
        parts = [word] if math and _DOLLAR.search(word) else re.split(r"(?<=/)(?=.)", word)
        pieces += [(" " if k == 0 and pieces else "", part) for k, part in enumerate(parts)]
    return pieces


def _greedy(pieces: list[tuple[str, str]], room: float, width: Any) -> list[str]:
    """``pieces`` filled into lines no wider than ``room`` (a piece wider than it alone on its line)."""
    lines: list[str] = []
    for joiner, piece in pieces:
        if lines and width(lines[-1] + joiner + piece) <= room:
            lines[-1] += joiner + piece
        else:
            lines.append(piece)
    return lines


def _titles(fig: Any) -> list[Any]:
    """Every title ``fig`` may carry (its own and each axes' centre, left and right ones), in a fixed order."""
    return [getattr(fig, "_suptitle", None)] + [getattr(ax, name, None) for ax in fig.axes
                                                for name in ("title", "_left_title", "_right_title")]


def _room(box: Any, edge: Any, align: str) -> float:
    """The width a title of extent ``box`` and horizontal alignment ``align`` has inside ``edge``."""
    if align == "left":
        return edge.x1 - box.x0 - 6
    if align == "right":
        return box.x1 - edge.x0 - 6
    mid = 0.5 * (box.x0 + box.x1)  # centred: as far as the nearer edge on both sides
    return 2 * min(mid - edge.x0, edge.x1 - mid) - 6


def fit_titles(fig: Any) -> None:
    """Break every title (the figure's and each axes') at spaces, or after a path's "/", where it would run
    past the figure's edge, measured as drawn: a long scenario path or study condition once cut a title at
    the border. Each broken line is filled as evenly as the breaks allow.

    The measuring draw is made on a copy: a second constrained-layout pass moves a figure's axes by a
    pixel, so drawing ``fig`` itself would change every saved figure, not only those whose titles break.
    A figure that cannot be copied (an artist that does not pickle) is measured itself, and takes that
    pixel's move.
    """
    import pickle

    try:
        probe = pickle.loads(pickle.dumps(fig))
    except Exception:
        probe = fig
    if probe is not fig and getattr(probe.canvas, "manager", None) is not None:
        import matplotlib.pyplot as plt

        plt.close(probe)  # a pyplot figure's copy registered itself with pyplot: not another open figure
    probe.draw_without_rendering()
    renderer = probe._get_renderer()
    edge = probe.bbox
    for text, target in zip(_titles(probe), _titles(fig)):
        if text is None or target is None or not text.get_visible() or not text.get_text():
            continue
        box = text.get_window_extent(renderer)
        if box.x0 >= edge.x0 and box.x1 <= edge.x1:
            continue
        room = _room(box, edge, text.get_horizontalalignment())

        def width(s: str) -> float:
            text.set_text(s)
            return float(text.get_window_extent(renderer).width)

        lines = []
        for line in target.get_text().split("\n"):
            words, whole = _words(line), width(line)
            if whole <= room:
                lines.append(line)
                continue
            # As many lines as the room needs, then as even as they go (no one-word last line).
            wanted = len(_greedy(words, room, width))
            even = whole / wanted
            while len(_greedy(words, min(even, room), width)) > wanted:
                even *= 1.05
            lines += _greedy(words, min(even, room), width)
        target.set_text("\n".join(lines))  # savefig's own draw lays the figure out for the new lines
