"""Generic raster: a packed RGB canvas, fills, lines, dots and a 3x5 bitmap font (NumPy only).

Nothing here knows about tanks or robots; :mod:`dogwalk_env.render.scene` draws those with these primitives.

Canvas: uint32 [H, W], one pixel = bytes R, G, B, 0 in memory (little endian on every platform), so a fill
writes one integer per pixel instead of three bytes; :func:`pack` turns an RGB tuple into that integer and
:func:`to_rgb` turns a canvas into a uint8 [H, W, 3] image.
Pixel convention: u = column (float), v = row (float); pixel (row r, column c) covers [c, c+1) x [r, r+1)
and is inside a shape when its centre (c + 0.5, r + 0.5) is.
"""

from __future__ import annotations

from typing import Any

import numpy as np

Colour = tuple[int, int, int]

FONT_W, FONT_H = 3, 5  # bitmap glyph size in font pixels
FONT_ADVANCE = FONT_W + 1  # one blank font-pixel column between glyphs
_HULL_DECIMALS = 9  # convex_hull merges points equal to this many decimals (pixels)

# fmt: off
_GLYPHS_SRC: dict[str, tuple[str, str, str, str, str]] = {
    "0": ("###", "#.#", "#.#", "#.#", "###"), "1": (".#.", "##.", ".#.", ".#.", "###"),
    "2": ("###", "..#", "###", "#..", "###"), "3": ("###", "..#", ".##", "..#", "###"),
    "4": ("#.#", "#.#", "###", "..#", "..#"), "5": ("###", "#..", "###", "..#", "###"),
    "6": ("###", "#..", "###", "#.#", "###"), "7": ("###", "..#", "..#", ".#.", ".#."),
    "8": ("###", "#.#", "###", "#.#", "###"), "9": ("###", "#.#", "###", "..#", "###"),
    "a": (".#.", "#.#", "###", "#.#", "#.#"), "b": ("##.", "#.#", "##.", "#.#", "##."),
    "c": (".##", "#..", "#..", "#..", ".##"), "d": ("##.", "#.#", "#.#", "#.#", "##."),
    "e": ("###", "#..", "##.", "#..", "###"), "f": ("###", "#..", "##.", "#..", "#.."),
    "g": (".##", "#..", "#.#", "#.#", ".##"), "h": ("#.#", "#.#", "###", "#.#", "#.#"),
    "i": ("###", ".#.", ".#.", ".#.", "###"), "j": ("..#", "..#", "..#", "#.#", ".#."),
    "k": ("#.#", "#.#", "##.", "#.#", "#.#"), "l": ("#..", "#..", "#..", "#..", "###"),
    "m": ("#.#", "###", "###", "#.#", "#.#"), "n": ("##.", "#.#", "#.#", "#.#", "#.#"),
    "o": (".#.", "#.#", "#.#", "#.#", ".#."), "p": ("##.", "#.#", "##.", "#..", "#.."),
    "q": (".#.", "#.#", "#.#", "##.", ".##"), "r": ("##.", "#.#", "##.", "#.#", "#.#"),
    "s": (".##", "#..", ".#.", "..#", "##."), "t": ("###", ".#.", ".#.", ".#.", ".#."),
    "u": ("#.#", "#.#", "#.#", "#.#", "###"), "v": ("#.#", "#.#", "#.#", "#.#", ".#."),
    "w": ("#.#", "#.#", "###", "###", "#.#"), "x": ("#.#", "#.#", ".#.", "#.#", "#.#"),
    "y": ("#.#", "#.#", ".#.", ".#.", ".#."), "z": ("###", "..#", ".#.", "#..", "###"),
    " ": ("...", "...", "...", "...", "..."), ".": ("...", "...", "...", "...", ".#."),
    ":": ("...", ".#.", "...", ".#.", "..."), "=": ("...", "###", "...", "###", "..."),
    "-": ("...", "...", "###", "...", "..."), "+": ("...", ".#.", "###", ".#.", "..."),
    "/": ("..#", "..#", ".#.", "#..", "#.."), "(": (".#.", "#..", "#..", "#..", ".#."),
    ")": (".#.", "..#", "..#", "..#", ".#."), "%": ("#.#", "..#", ".#.", "#..", "#.#"),
    "_": ("...", "...", "...", "...", "###"), ",": ("...", "...", "...", ".#.", "#.."),
    "!": (".#.", ".#.", ".#.", "...", ".#."), "?": ("###", "..#", ".##", "...", ".#."),
}
# fmt: on
_GLYPHS: dict[str, np.ndarray] = {
    ch: np.array([[c == "#" for c in row] for row in rows], dtype=bool) for ch, rows in _GLYPHS_SRC.items()
}


# ---------------------------------------------------------------------------------------------------
# Canvas and primitives. ``clip`` = (row0, row1, col0, col1), half-open; every primitive writes only
# inside it.
# ---------------------------------------------------------------------------------------------------
Clip = tuple[int, int, int, int]
CANVAS_DTYPE = np.dtype("<u4")  # bytes R, G, B, 0 in memory on every platform (little endian)


def pack(colour: Colour) -> int:
    """RGB colour -> the canvas's packed integer."""
    return int(colour[0]) | int(colour[1]) << 8 | int(colour[2]) << 16


def to_rgb(canvas: np.ndarray) -> np.ndarray:
    """Packed canvas [H, W] -> fresh uint8 [H, W, 3]."""
    height, width = canvas.shape
    out = np.empty((height, width, 3), dtype=np.uint8)
    packed = canvas.view(np.uint8).reshape(height, width, 4)
    for k in range(3):  # three plane copies are ~4x faster than one strided [..., :3] copy
        out[..., k] = packed[..., k]
    return out


def blend(old: np.ndarray, colour: Colour, alpha: float) -> np.ndarray:
    """Packed pixels moved a fraction ``alpha`` of the way towards ``colour``.

    Fixed point in 1/256 steps on the red+blue and the green bytes at once (each product < 2**32).
    """
    a = np.uint32(round(256 * min(max(alpha, 0.0), 1.0)))
    ia = np.uint32(256) - a
    c = np.uint32(pack(colour))
    rb_mask, g_mask = np.uint32(0x00FF00FF), np.uint32(0x0000FF00)
    rb = (((old & rb_mask) * ia + (c & rb_mask) * a) >> np.uint32(8)) & rb_mask
    g = (((old & g_mask) * ia + (c & g_mask) * a) >> np.uint32(8)) & g_mask
    return rb | g


def _fill_spans(canvas: np.ndarray, clip: Clip, r0: int, left: np.ndarray, right: np.ndarray, colour: Colour) -> None:
    """On rows r0, r0+1, ... fill the pixels whose centre u satisfies left[i] <= u <= right[i]."""
    ok = left <= right  # False for NaN and for rows the shape misses
    if not ok.any():
        return
    c0 = max(clip[2], int(np.floor(left[ok].min())))
    c1 = min(clip[3], int(np.ceil(right[ok].max())) + 1)
    if c0 >= c1:
        return
    centres = np.arange(c0, c1) + 0.5
    mask = (centres >= left[:, None]) & (centres <= right[:, None])
    canvas[r0 : r0 + len(left), c0:c1][mask] = pack(colour)


def _rows_between(v_lo: float, v_hi: float, clip: Clip) -> tuple[int, int]:
    """[r0, r1) of the rows (clipped) whose centre r + 0.5 lies in [v_lo, v_hi]."""
    r0 = max(clip[0], int(np.ceil(v_lo - 0.5)))
    r1 = min(clip[1], int(np.floor(v_hi - 0.5)) + 1)
    return r0, r1


def fill_convex_polygon(canvas: np.ndarray, clip: Clip, pts: np.ndarray, colour: Colour) -> None:
    """Fill a convex polygon with pixel vertices [k, 2] (u, v), either winding (scanline spans)."""
    if len(pts) < 3 or not np.isfinite(pts).all():
        return
    r0, r1 = _rows_between(pts[:, 1].min(), pts[:, 1].max(), clip)
    if r0 >= r1:
        return
    centres = np.arange(r0, r1) + 0.5
    a, b = pts, np.concatenate((pts[1:], pts[:1]))
    dv = (b[:, 1] - a[:, 1])[:, None]
    # Parameter along each edge where each row centre crosses it; -1 (no crossing) on horizontal edges.
    t = np.divide(centres[None, :] - a[:, 1, None], dv, out=np.full((len(a), len(centres)), -1.0), where=dv != 0)
    crosses = (t >= 0.0) & (t <= 1.0)
    u = a[:, 0, None] + t * (b[:, 0] - a[:, 0])[:, None]
    # A convex polygon meets each row in one span: between the leftmost and rightmost edge crossing.
    left = np.where(crosses, u, np.inf).min(axis=0)
    right = np.where(crosses, u, -np.inf).max(axis=0)
    _fill_spans(canvas, clip, r0, left, right, colour)


def fill_disc(canvas: np.ndarray, clip: Clip, centre: np.ndarray, radius: float, colour: Colour) -> None:
    """Fill a disc of ``radius`` pixels centred at pixel (u, v)."""
    cu, cv = float(centre[0]), float(centre[1])
    if not (np.isfinite(cu) and np.isfinite(cv) and np.isfinite(radius)) or radius <= 0.0:
        return
    r0, r1 = _rows_between(cv - radius, cv + radius, clip)
    if r0 >= r1:
        return
    dv = np.arange(r0, r1) + 0.5 - cv
    half = np.sqrt(np.maximum(radius * radius - dv * dv, 0.0))
    _fill_spans(canvas, clip, r0, cu - half, cu + half, colour)


def fill_rect(canvas: np.ndarray, clip: Clip, u0: float, v0: float, u1: float, v1: float, colour: Colour) -> None:
    """Fill the axis-aligned pixel rectangle [u0, u1] x [v0, v1] (pixel centres inside)."""
    r0, r1 = _rows_between(min(v0, v1), max(v0, v1), clip)
    c0, c1 = _rows_between(min(u0, u1), max(u0, u1), (clip[2], clip[3], 0, 0))
    if r0 < r1 and c0 < c1:
        canvas[r0:r1, c0:c1] = pack(colour)


def _clip_segments(p0: np.ndarray, p1: np.ndarray, clip: Clip) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Liang-Barsky clip of pixel segments to the clip box.

    Returns the kept segments' indices and their clipped end points as (index [m], p0 [m, 2], p1 [m, 2]).
    """
    lo = np.array([clip[2], clip[0]], dtype=np.float64)  # u >= col0, v >= row0
    hi = np.array([clip[3], clip[1]], dtype=np.float64)
    if (p0 >= lo).all() and (p0 < hi).all() and (p1 >= lo).all() and (p1 < hi).all():
        return np.arange(len(p0)), p0, p1  # common case: all inside (NaN fails the test)
    d = p1 - p0
    t0 = np.zeros(len(p0))
    t1 = np.ones(len(p0))
    ok = np.isfinite(p0).all(axis=1) & np.isfinite(p1).all(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis in (0, 1):
            for p, q in ((-d[:, axis], p0[:, axis] - lo[axis]), (d[:, axis], hi[axis] - p0[:, axis])):
                parallel = p == 0
                ok &= ~(parallel & (q < 0))
                r = q / p
                t0 = np.where(~parallel & (p < 0), np.maximum(t0, r), t0)
                t1 = np.where(~parallel & (p > 0), np.minimum(t1, r), t1)
    keep = np.flatnonzero(ok & (t0 <= t1))
    return keep, p0[keep] + t0[keep, None] * d[keep], p0[keep] + t1[keep, None] * d[keep]


def _stamp(
    canvas: np.ndarray, clip: Clip, rows: np.ndarray, cols: np.ndarray, values: Any, alpha: float | None
) -> None:
    """Write packed ``values`` (or blend towards colour tuple ``values``) at integer pixels inside ``clip``.

    Repeated pixels: the last one written wins (opaque), or all read the same old value so each is
    blended once.
    """
    inside = (rows >= clip[0]) & (rows < clip[1]) & (cols >= clip[2]) & (cols < clip[3])
    flat = canvas.reshape(-1)  # a view: the canvas is C-contiguous; flat indexing is ~2x faster
    index = rows[inside] * canvas.shape[1] + cols[inside]
    if alpha is not None:
        flat[index] = blend(flat[index], values, alpha)
    elif np.ndim(values):
        flat[index] = values[inside]
    else:
        flat[index] = values


def draw_segments(
    canvas: np.ndarray,
    clip: Clip,
    p0: np.ndarray,
    p1: np.ndarray,
    colour: Colour | np.ndarray,
    thickness: int = 1,
    alpha: float | None = None,
) -> None:
    """Draw pixel segments p0[i] -> p1[i] ([n, 2]), one pixel per step, later segments on top.

    ``colour`` is one RGB tuple or packed colours [n] (one per segment, opaque only). A thick line
    stacks ``thickness`` pixels across its major axis.
    """
    p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
    if len(p0) == 0:
        return
    keep, p0, p1 = _clip_segments(p0, p1, clip)
    if len(keep) == 0:
        return
    # Integer DDA between the end pixels: the major axis advances exactly one pixel per sample, so the
    # line has no gaps (sampling floats and flooring skips pixels when samples land on pixel edges).
    start = np.floor(p0)
    step = np.floor(p1) - start
    absd = np.abs(step)
    m = absd.max(axis=1)  # samples per segment minus one
    count = (m + 1).astype(np.int64)
    k = np.arange(int(count.sum()), dtype=np.float64) - np.repeat(np.cumsum(count) - count, count)
    slope = step / np.maximum(m, 1.0)[:, None]
    cols = (np.repeat(start[:, 0], count) + np.rint(k * np.repeat(slope[:, 0], count))).astype(np.int64)
    rows = (np.repeat(start[:, 1], count) + np.rint(k * np.repeat(slope[:, 1], count))).astype(np.int64)
    values: Any = colour
    if alpha is None:
        values = pack(colour) if isinstance(colour, tuple) else np.repeat(colour[keep], count)
    if thickness > 1:
        off = np.arange(thickness) - thickness // 2
        across_rows = np.repeat(absd[:, 0] >= absd[:, 1], count)[:, None]  # mostly horizontal: thicken in v
        rows = (rows[:, None] + across_rows * off).ravel()
        cols = (cols[:, None] + ~across_rows * off).ravel()
        if np.ndim(values):
            values = np.repeat(values, thickness)
    _stamp(canvas, clip, rows, cols, values, alpha)


def _polyline_segments(pts: np.ndarray, closed: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points [k-1 or k, 2] of the segments of a polyline through pts [k, 2]."""
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if len(pts) > 2:  # drop points in the same pixel as their predecessor: long trails cost their pixels only
        cells = np.floor(pts)
        pts = pts[np.concatenate(([True], np.any(cells[1:] != cells[:-1], axis=1)))]
    if len(pts) < 2:
        return pts[:0], pts[:0]
    if closed:
        return pts, np.concatenate((pts[1:], pts[:1]))
    return pts[:-1], pts[1:]


def draw_polyline(
    canvas: np.ndarray, clip: Clip, pts: np.ndarray, colour: Colour, thickness: int = 1, closed: bool = False
) -> None:
    """Draw a polyline through pixel points [k, 2]; ``closed`` joins the last point to the first."""
    draw_segments(canvas, clip, *_polyline_segments(pts, closed), colour, thickness)


class Lines:
    """Segments of several colours collected in painting order and drawn in one vectorised call."""

    def __init__(self) -> None:
        self._p0: list[np.ndarray] = []
        self._p1: list[np.ndarray] = []
        self._colours: list[np.ndarray] = []

    def add(self, p0: np.ndarray, p1: np.ndarray, colour: Colour) -> None:
        p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
        self._p0.append(p0)
        self._p1.append(np.asarray(p1, dtype=np.float64).reshape(-1, 2))
        self._colours.append(np.full(len(p0), pack(colour), dtype=CANVAS_DTYPE))

    def polyline(self, pts: np.ndarray, colour: Colour, closed: bool = False) -> None:
        self.add(*_polyline_segments(pts, closed), colour)

    def draw(self, canvas: np.ndarray, clip: Clip, thickness: int) -> None:
        if self._p0:
            p0, p1 = np.concatenate(self._p0), np.concatenate(self._p1)
            draw_segments(canvas, clip, p0, p1, np.concatenate(self._colours), thickness)


def draw_dots(canvas: np.ndarray, clip: Clip, pts: np.ndarray, radius: float, colour: Colour) -> None:
    """Stamp small filled discs of ``radius`` pixels at pixel points [k, 2]."""
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return
    reach = int(np.ceil(radius))
    dv, du = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    disc = du * du + dv * dv <= radius * radius
    cols = (np.floor(pts[:, 0]).astype(np.int64)[:, None] + du[disc][None, :]).ravel()
    rows = (np.floor(pts[:, 1]).astype(np.int64)[:, None] + dv[disc][None, :]).ravel()
    _stamp(canvas, clip, rows, cols, pack(colour), None)



def text_mask(text: str) -> np.ndarray:
    """Boolean bitmap [5, 4 * len(text) - 1] of ``text`` in the 3x5 font (case-folded; unknown chars print '?')."""
    if not text:
        return np.zeros((FONT_H, 0), dtype=bool)
    mask = np.zeros((FONT_H, FONT_ADVANCE * len(text) - 1), dtype=bool)
    for i, ch in enumerate(text.lower()):
        mask[:, i * FONT_ADVANCE : i * FONT_ADVANCE + FONT_W] = _GLYPHS.get(ch, _GLYPHS["?"])
    return mask


def draw_text(canvas: np.ndarray, clip: Clip, row: int, col: int, text: str, scale: int, colour: Colour) -> int:
    """Print ``text`` with its top-left corner at (row, col), ``scale`` image px per font px.

    Returns the column just after the text.
    """
    mask = text_mask(text)
    if mask.size == 0:
        return col
    mask = np.repeat(np.repeat(mask, scale, axis=0), scale, axis=1)
    r0, c0 = max(row, clip[0]), max(col, clip[2])
    r1, c1 = min(row + mask.shape[0], clip[1]), min(col + mask.shape[1], clip[3])
    if r0 < r1 and c0 < c1:
        canvas[r0:r1, c0:c1][mask[r0 - row : r1 - row, c0 - col : c1 - col]] = pack(colour)
    return col + mask.shape[1] + scale




# ---------------------------------------------------------------------------------------------------
# Plane geometry
# ---------------------------------------------------------------------------------------------------
def convex_hull(pts: np.ndarray) -> np.ndarray:
    """Convex hull [h, 2] of 2-D points (Andrew's monotone chain), counter-clockwise."""
    p = sorted(set(map(tuple, np.round(pts, _HULL_DECIMALS).tolist())))
    if len(p) < 3:
        return np.asarray(p, dtype=np.float64).reshape(-1, 2)

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
        h: list[tuple[float, ...]] = []
        for q in seq:
            while len(h) >= 2 and cross(h[-2], h[-1], q) <= 0:
                h.pop()
            h.append(q)
        return h

    return np.asarray(half(p)[:-1] + half(p[::-1])[:-1], dtype=np.float64)
