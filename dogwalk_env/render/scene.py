"""Renderer of a dogwalk_env frame: a pure-NumPy rasteriser for ``rgb_array`` and a matplotlib window.

One image, top to bottom:

* **top view** (x right, y up): tank, obstacles, planned surface path and target, trails, sonar fan,
  camera footprints and both robots;
* **side view** (x right, z up, same scale in metres per pixel): air, surface line, water, floor,
  obstacles as their x-extent x [z_min, z_max] rectangles, the AUV trail and both robots at their depth;
* **status bar**: ``t=12.3s  running  asv tag:yes  auv tag:no`` in a built-in 3x5 bitmap font.

Everything the renderer needs arrives in a :class:`RenderFrame`; :func:`render_rgb` is a pure function of
it. World frame, Euler convention and obstacle packing follow the README's "Frames" section (z up, surface z = 0,
R_world_from_body = Rz(yaw) Ry(pitch) Rx(roll), obstacle rows [shape, x, y, hx, hy, z_min, z_max, yaw]).
Pixel convention: u = column (float), v = row (float); pixel (row r, column c) covers
[c, c+1) x [r, r+1) and is inside a shape when its centre (c + 0.5, r + 0.5) is.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from dogwalk_env.hulls import ASV_HULL, AUV_HULL

Colour = tuple[int, int, int]

# ---------------------------------------------------------------------------------------------------
# Palette (RGB). Public so tests and users can read pixels back.
# ---------------------------------------------------------------------------------------------------
FRAME_COLOUR: Colour = (38, 42, 50)  # around the tank
WATER_COLOUR: Colour = (28, 92, 142)
AIR_COLOUR: Colour = (196, 212, 228)  # side view, above the surface
FLOOR_COLOUR: Colour = (142, 122, 88)  # side view, below the floor
WALL_COLOUR: Colour = (235, 235, 235)
SURFACE_COLOUR: Colour = (150, 210, 255)
OBSTACLE_BLOCKING_COLOUR: Colour = (52, 54, 64)  # z_max above the AUV depth: the AUV must go round
OBSTACLE_BELOW_COLOUR: Colour = (138, 150, 166)  # z_max at or below the AUV depth: the AUV passes over
OBSTACLE_EDGE_COLOUR: Colour = (20, 22, 28)
PATH_COLOUR: Colour = (240, 240, 240)
TARGET_COLOUR: Colour = (225, 50, 200)
ASV_COLOUR: Colour = (232, 84, 28)  # orange-red body
ASV_TRAIL_COLOUR: Colour = (255, 168, 64)  # orange
AUV_COLOUR: Colour = (255, 222, 0)  # yellow body
AUV_TRAIL_COLOUR: Colour = (214, 196, 84)  # dull yellow
HULL_EDGE_COLOUR: Colour = (25, 25, 25)
HEADING_COLOUR: Colour = (15, 15, 15)
FOOTPRINT_SEEN_COLOUR: Colour = (60, 222, 90)  # this robot sees the other's tag
FOOTPRINT_UNSEEN_COLOUR: Colour = (232, 48, 48)
SONAR_RAY_COLOUR: Colour = (130, 235, 235)
SONAR_HIT_COLOUR: Colour = (255, 255, 255)
BAR_COLOUR: Colour = (18, 18, 22)
TEXT_COLOUR: Colour = (232, 232, 232)
_STATUS_COLOURS: dict[str, Colour] = {"success": (90, 230, 110), "collision": (240, 80, 80)}

# ---------------------------------------------------------------------------------------------------
# Geometry of the picture (pixels unless stated)
# ---------------------------------------------------------------------------------------------------
_MIN_WIDTH = 64  # below this the margins and font no longer fit
_MARGIN_FRAC = 0.04  # margin around the tank as a fraction of the image width
_MIN_MARGIN = 8  # pixels: room for the 2 px walls and a robot hull poking past them
_LINE_WIDTH_PER_PX = 1.0 / 400.0  # one line-width unit per 400 px of image width (2 px at 800)
_SONAR_RAY_ALPHA = 0.35  # translucency of the sonar rays over the water
_HEADING_TICK_FRAC = 0.5  # heading tick length as a fraction of the hull length, drawn ahead of the bow
_HIT_TOLERANCE = 1e-6  # relative: a range below r_max (1 - tol) is a sonar return
_MAX_SONAR_RAYS = 32  # rays drawn (every k-th beam) so 512-beam sonars stay cheap; all endpoints are drawn
_FONT_W, _FONT_H = 3, 5  # bitmap glyph size in font pixels
_FONT_ADVANCE = _FONT_W + 1  # one blank font-pixel column between glyphs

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
# Input
# ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class RenderFrame:
    """Everything one picture shows; world frame, SI units (m, rad, s).

    Array fields are converted to float64 NumPy arrays (no copy when they already are) and shape-checked.
    Each robot is drawn as its hull box (dogwalk_env.hulls) centred on its pose.
    """

    tank: tuple[float, float, float]  # length, width, depth (m)
    obstacles: np.ndarray  # [n, 8] packed rows [shape, x, y, hx, hy, z_min, z_max, yaw] (README, "Frames")
    path: np.ndarray  # [k, 2] surface waypoints; last = target
    asv_pose: np.ndarray  # [6] x y z roll pitch yaw (world)
    auv_pose: np.ndarray  # [6]
    asv_trail: np.ndarray  # [m, 2] past xy
    auv_trail: np.ndarray  # [m, 3] past xyz
    asv_footprint: np.ndarray  # [4, 2] world xy corners of the ASV camera's view at the AUV depth
    auv_footprint: np.ndarray  # [4, 2] world xy corners of the AUV camera's view at the surface
    sonar_origin: np.ndarray  # [3]
    sonar_bearings: np.ndarray  # [b] world-frame bearings (rad) of each beam
    sonar_ranges: np.ndarray  # [b] ranges (m), r_max when nothing
    sonar_max_range: float
    asv_sees_tag: bool
    auv_sees_tag: bool
    time: float
    status: str = ""  # e.g. "running", "success", "collision"

    def __post_init__(self) -> None:
        tank = tuple(float(v) for v in self.tank)
        if len(tank) != 3 or not all(np.isfinite(v) and v > 0.0 for v in tank):
            raise ValueError(f"tank must be (length, width, depth) with each in (0, inf) m, got {self.tank!r}")
        object.__setattr__(self, "tank", tank)
        # name -> expected shape; None = any length along that axis
        shapes: dict[str, tuple[int | None, ...]] = {
            "obstacles": (None, 8),
            "path": (None, 2),
            "asv_pose": (6,),
            "auv_pose": (6,),
            "asv_trail": (None, 2),
            "auv_trail": (None, 3),
            "asv_footprint": (4, 2),
            "auv_footprint": (4, 2),
            "sonar_origin": (3,),
            "sonar_bearings": (None,),
            "sonar_ranges": (None,),
        }
        for name, shape in shapes.items():
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.size == 0 and arr.ndim == 1 and len(shape) == 2:
                arr = arr.reshape(0, shape[1])  # accept [] for an empty list of rows
            if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
                want = "[" + ", ".join("n" if s is None else str(s) for s in shape) + "]"
                raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
            object.__setattr__(self, name, arr)
        for name in ("asv_pose", "auv_pose", "sonar_origin"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)}")
        if self.sonar_bearings.shape != self.sonar_ranges.shape:
            raise ValueError(
                f"sonar_ranges must match sonar_bearings in shape, got {self.sonar_ranges.shape} "
                f"vs {self.sonar_bearings.shape}"
            )
        if not (np.isfinite(self.sonar_max_range) and self.sonar_max_range > 0.0):
            raise ValueError(f"sonar_max_range must be in (0, inf) m, got {self.sonar_max_range}")
        if not np.isfinite(self.time):
            raise ValueError(f"time must be finite, got {self.time}")


@dataclass(frozen=True, kw_only=True)
class RenderLayout:
    """Where the world lands in the image (derived by :func:`render_layout`); one scale for both views."""

    width: int
    height: int
    margin: int  # pixels left/right of the tank and above/below it in the top view
    side_gap: int  # rows of air above the surface and of ground below the floor in the side view
    scale: float  # pixels per metre
    tank: tuple[float, float, float]
    top_rows: tuple[int, int]  # [start, stop) image rows of the top view
    side_rows: tuple[int, int]  # [start, stop) rows of the side view
    bar_rows: tuple[int, int]  # [start, stop) rows of the status bar
    font_scale: int  # image pixels per font pixel
    line_width: int  # base line thickness (pixels)

    def top_px(self, xy: np.ndarray) -> np.ndarray:
        """World (x, y) [..., 2] -> top-view pixel (u, v) [..., 2]; y grows upwards in the picture."""
        xy = np.asarray(xy, dtype=np.float64)
        u = self.margin + xy[..., 0] * self.scale
        v = self.top_rows[0] + self.margin + (self.tank[1] - xy[..., 1]) * self.scale
        return np.stack([u, v], axis=-1)

    def side_px(self, xz: np.ndarray) -> np.ndarray:
        """World (x, z) [..., 2] -> side-view pixel (u, v) [..., 2]; z grows upwards in the picture."""
        xz = np.asarray(xz, dtype=np.float64)
        u = self.margin + xz[..., 0] * self.scale
        v = self.side_rows[0] + self.side_gap - xz[..., 1] * self.scale
        return np.stack([u, v], axis=-1)


def render_layout(tank: tuple[float, float, float], width: int = 800) -> RenderLayout:
    """Layout of a picture ``width`` pixels wide of a tank (length, width, depth) in metres."""
    if not isinstance(width, (int, np.integer)) or isinstance(width, bool) or width < _MIN_WIDTH:
        raise ValueError(f"width must be an int >= {_MIN_WIDTH} pixels, got {width!r}")
    width = int(width)
    length, tank_w, depth = (float(v) for v in tank)
    if not all(np.isfinite(v) and v > 0.0 for v in (length, tank_w, depth)):
        raise ValueError(f"tank must be (length, width, depth) with each in (0, inf) m, got {tank!r}")
    margin = max(_MIN_MARGIN, round(_MARGIN_FRAC * width))
    scale = (width - 2 * margin) / length
    gap = max(_MIN_MARGIN, margin // 2)  # enough air to show the ASV hull above the surface
    top_h = 2 * margin + int(np.ceil(tank_w * scale))
    side_h = 2 * gap + int(np.ceil(depth * scale))
    font_scale = max(1, width // 400)
    bar_h = (_FONT_H + 4) * font_scale  # glyph plus two font pixels of padding above and below
    return RenderLayout(
        width=width,
        height=top_h + side_h + bar_h,
        margin=margin,
        side_gap=gap,
        scale=scale,
        tank=(length, tank_w, depth),
        top_rows=(0, top_h),
        side_rows=(top_h, top_h + side_h),
        bar_rows=(top_h + side_h, top_h + side_h + bar_h),
        font_scale=font_scale,
        line_width=max(1, round(width * _LINE_WIDTH_PER_PX)),
    )


# ---------------------------------------------------------------------------------------------------
# Raster primitives on a packed canvas: uint32 [H, W], one pixel = bytes R, G, B, 0 in memory (little
# endian on every platform), so a fill writes one integer per pixel instead of three bytes.
# ``clip`` = (row0, row1, col0, col1), half-open; every primitive writes only inside it.
# ---------------------------------------------------------------------------------------------------
Clip = tuple[int, int, int, int]
_CANVAS_DTYPE = np.dtype("<u4")


def _pack(colour: Colour) -> int:
    """RGB colour -> the canvas's packed integer."""
    return int(colour[0]) | int(colour[1]) << 8 | int(colour[2]) << 16


def _to_rgb(canvas: np.ndarray) -> np.ndarray:
    """Packed canvas [H, W] -> fresh uint8 [H, W, 3]."""
    height, width = canvas.shape
    out = np.empty((height, width, 3), dtype=np.uint8)
    packed = canvas.view(np.uint8).reshape(height, width, 4)
    for k in range(3):  # three plane copies are ~4x faster than one strided [..., :3] copy
        out[..., k] = packed[..., k]
    return out


def _blend(old: np.ndarray, colour: Colour, alpha: float) -> np.ndarray:
    """Packed pixels moved a fraction ``alpha`` of the way towards ``colour``.

    Fixed point in 1/256 steps on the red+blue and the green bytes at once (each product < 2**32).
    """
    a = np.uint32(round(256 * min(max(alpha, 0.0), 1.0)))
    ia = np.uint32(256) - a
    c = np.uint32(_pack(colour))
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
    canvas[r0 : r0 + len(left), c0:c1][mask] = _pack(colour)


def _rows_between(v_lo: float, v_hi: float, clip: Clip) -> tuple[int, int]:
    """[r0, r1) of the rows (clipped) whose centre r + 0.5 lies in [v_lo, v_hi]."""
    r0 = max(clip[0], int(np.ceil(v_lo - 0.5)))
    r1 = min(clip[1], int(np.floor(v_hi - 0.5)) + 1)
    return r0, r1


def _fill_convex_polygon(canvas: np.ndarray, clip: Clip, pts: np.ndarray, colour: Colour) -> None:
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


def _fill_disc(canvas: np.ndarray, clip: Clip, centre: np.ndarray, radius: float, colour: Colour) -> None:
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


def _fill_rect(canvas: np.ndarray, clip: Clip, u0: float, v0: float, u1: float, v1: float, colour: Colour) -> None:
    """Fill the axis-aligned pixel rectangle [u0, u1] x [v0, v1] (pixel centres inside)."""
    r0, r1 = _rows_between(min(v0, v1), max(v0, v1), clip)
    c0, c1 = _rows_between(min(u0, u1), max(u0, u1), (clip[2], clip[3], 0, 0))
    if r0 < r1 and c0 < c1:
        canvas[r0:r1, c0:c1] = _pack(colour)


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
        flat[index] = _blend(flat[index], values, alpha)
    elif np.ndim(values):
        flat[index] = values[inside]
    else:
        flat[index] = values


def _draw_segments(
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
        values = _pack(colour) if isinstance(colour, tuple) else np.repeat(colour[keep], count)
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


def _draw_polyline(
    canvas: np.ndarray, clip: Clip, pts: np.ndarray, colour: Colour, thickness: int = 1, closed: bool = False
) -> None:
    """Draw a polyline through pixel points [k, 2]; ``closed`` joins the last point to the first."""
    _draw_segments(canvas, clip, *_polyline_segments(pts, closed), colour, thickness)


class _Lines:
    """Segments of several colours collected in painting order and drawn in one vectorised call."""

    def __init__(self) -> None:
        self._p0: list[np.ndarray] = []
        self._p1: list[np.ndarray] = []
        self._colours: list[np.ndarray] = []

    def add(self, p0: np.ndarray, p1: np.ndarray, colour: Colour) -> None:
        p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
        self._p0.append(p0)
        self._p1.append(np.asarray(p1, dtype=np.float64).reshape(-1, 2))
        self._colours.append(np.full(len(p0), _pack(colour), dtype=_CANVAS_DTYPE))

    def polyline(self, pts: np.ndarray, colour: Colour, closed: bool = False) -> None:
        self.add(*_polyline_segments(pts, closed), colour)

    def draw(self, canvas: np.ndarray, clip: Clip, thickness: int) -> None:
        if self._p0:
            p0, p1 = np.concatenate(self._p0), np.concatenate(self._p1)
            _draw_segments(canvas, clip, p0, p1, np.concatenate(self._colours), thickness)


def _draw_dots(canvas: np.ndarray, clip: Clip, pts: np.ndarray, radius: float, colour: Colour) -> None:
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
    _stamp(canvas, clip, rows, cols, _pack(colour), None)


def text_mask(text: str) -> np.ndarray:
    """Boolean bitmap [5, 4 * len(text) - 1] of ``text`` in the 3x5 font (case-folded; unknown chars print '?')."""
    if not text:
        return np.zeros((_FONT_H, 0), dtype=bool)
    mask = np.zeros((_FONT_H, _FONT_ADVANCE * len(text) - 1), dtype=bool)
    for i, ch in enumerate(text.lower()):
        mask[:, i * _FONT_ADVANCE : i * _FONT_ADVANCE + _FONT_W] = _GLYPHS.get(ch, _GLYPHS["?"])
    return mask


def _draw_text(canvas: np.ndarray, clip: Clip, row: int, col: int, text: str, scale: int, colour: Colour) -> int:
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
        canvas[r0:r1, c0:c1][mask[r0 - row : r1 - row, c0 - col : c1 - col]] = _pack(colour)
    return col + mask.shape[1] + scale


# ---------------------------------------------------------------------------------------------------
# World geometry
# ---------------------------------------------------------------------------------------------------
def _rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_world_from_body = Rz(yaw) Ry(pitch) Rx(roll) (README, "Frames")."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


# Corners of a unit box centred at the origin, [8, 3]; scaled by the hull (length, beam, height).
_BOX_CORNERS = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)])


def _convex_hull(pts: np.ndarray) -> np.ndarray:
    """Convex hull [h, 2] of 2-D points (Andrew's monotone chain), counter-clockwise."""
    p = sorted(set(map(tuple, np.round(pts, 9).tolist())))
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


def _box_corners_xy(row: np.ndarray) -> np.ndarray:
    """World xy corners [4, 2] of a box obstacle row (the packing of Scenario.obstacle_array)."""
    c, s = np.cos(row[7]), np.sin(row[7])
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=np.float64) * row[3:5]
    return row[1:3] + local @ np.array([[c, s], [-s, c]])


def _x_half_extent(row: np.ndarray) -> float:
    """Half of an obstacle's extent along world x (m)."""
    if row[0] == 0:
        return float(row[3])
    return float(abs(row[3] * np.cos(row[7])) + abs(row[4] * np.sin(row[7])))


# ---------------------------------------------------------------------------------------------------
# Picture
# ---------------------------------------------------------------------------------------------------
def _robot_shapes(
    pose: np.ndarray, hull: tuple[float, float, float], axes: list[int], to_px: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel outline of a robot's oriented hull box projected on ``axes``, and its heading tick ends.

    The tick runs ahead of the bow so it never covers the hull.
    """
    rot = _rotation(pose[3], pose[4], pose[5])
    corners = pose[:3] + (_BOX_CORNERS * np.asarray(hull)) @ rot.T
    bow = pose[:3] + rot[:, 0] * (0.5 * hull[0])
    tip = bow + rot[:, 0] * (_HEADING_TICK_FRAC * hull[0])
    return _convex_hull(to_px(corners[:, axes])), to_px(bow[axes]), to_px(tip[axes])


def _draw_robots(canvas: np.ndarray, clip: Clip, frame: RenderFrame, axes: list[int], to_px: Any, lw: int) -> None:
    """Both robots in one view: AUV, then the ASV above it, then the AUV outline so it shows through."""
    auv, auv_bow, auv_tip = _robot_shapes(frame.auv_pose, AUV_HULL, axes, to_px)
    asv, asv_bow, asv_tip = _robot_shapes(frame.asv_pose, ASV_HULL, axes, to_px)
    _fill_convex_polygon(canvas, clip, auv, AUV_COLOUR)
    _fill_convex_polygon(canvas, clip, asv, ASV_COLOUR)
    lines = _Lines()
    lines.polyline(asv, HULL_EDGE_COLOUR, closed=True)
    lines.add(asv_bow, asv_tip, HEADING_COLOUR)
    lines.polyline(auv, AUV_COLOUR, closed=True)
    lines.add(auv_bow, auv_tip, HEADING_COLOUR)
    lines.draw(canvas, clip, lw)


def _background(lay: RenderLayout) -> np.ndarray:
    """Packed canvas with the frame, tank water, air, floor and bar bands (one template row per band)."""
    length, tank_w, depth = lay.tank
    (u0, v_top), (u1, v_bottom) = lay.top_px(np.array([[0.0, tank_w], [length, 0.0]]))
    (_, v_surface), (_, v_floor) = lay.side_px(np.array([[0.0, 0.0], [length, -depth]]))
    c0, c1 = int(round(u0)), int(round(u1))
    templates = np.empty((6, lay.width), dtype=_CANVAS_DTYPE)
    templates[:] = _pack(FRAME_COLOUR)
    templates[1, c0:c1] = _pack(WATER_COLOUR)  # top view, tank rows
    templates[2] = _pack(AIR_COLOUR)
    templates[3, c0:c1] = _pack(WATER_COLOUR)  # side view, water rows
    templates[4] = _pack(FLOOR_COLOUR)
    templates[5] = _pack(BAR_COLOUR)
    edges = [
        lay.top_rows[0],
        int(round(v_top)),
        int(round(v_bottom)),
        lay.side_rows[0],
        int(round(v_surface)),
        int(round(v_floor)),
        lay.bar_rows[0],
        lay.bar_rows[1],
    ]
    kinds = [0, 1, 0, 2, 3, 4, 5]  # template of each band between consecutive edges
    return templates[np.repeat(kinds, np.diff(edges))]


def render_rgb(frame: RenderFrame, width: int = 800) -> np.ndarray:
    """Render ``frame`` into a fresh uint8 [H, W, 3] image (W = ``width``); pure, NumPy only.

    H follows from the tank shape (see :func:`render_layout`).
    """
    lay = render_layout(frame.tank, width)
    length, tank_w, depth = lay.tank
    lw = lay.line_width
    canvas = _background(lay)
    top: Clip = (lay.top_rows[0], lay.top_rows[1], 0, lay.width)
    side: Clip = (lay.side_rows[0], lay.side_rows[1], 0, lay.width)
    auv_z = float(frame.auv_pose[2])
    top_thin, side_thin = _Lines(), _Lines()  # 1 px: obstacle edges, path
    top_lines, side_lines = _Lines(), _Lines()  # line-width px: walls, trails, footprints

    # --- obstacles, lowest top first so taller ones cover them; edges all drawn on top afterwards
    for row in frame.obstacles[np.argsort(frame.obstacles[:, 6], kind="stable")]:
        colour = OBSTACLE_BLOCKING_COLOUR if row[6] > auv_z else OBSTACLE_BELOW_COLOUR
        if row[0] == 0:  # vertical cylinder: a dark disc, then the fill one pixel smaller
            centre, radius = lay.top_px(row[1:3]), row[3] * lay.scale
            _fill_disc(canvas, top, centre, radius, OBSTACLE_EDGE_COLOUR)
            _fill_disc(canvas, top, centre, radius - 1.0, colour)
        else:  # box
            poly = lay.top_px(_box_corners_xy(row))
            _fill_convex_polygon(canvas, top, poly, colour)
            top_thin.polyline(poly, OBSTACLE_EDGE_COLOUR, closed=True)
        ex = _x_half_extent(row)
        (u0, v0), (u1, v1) = lay.side_px(np.array([[row[1] - ex, row[5]], [row[1] + ex, row[6]]]))
        _fill_rect(canvas, side, u0, v0, u1, v1, colour)
        side_thin.polyline(np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]]), OBSTACLE_EDGE_COLOUR, closed=True)

    # --- planned path (thin), drawn under everything but the obstacles
    path_px = lay.top_px(frame.path)
    top_thin.polyline(path_px, PATH_COLOUR)
    top_thin.draw(canvas, top, 1)
    side_thin.draw(canvas, side, 1)

    # --- sonar fan: translucent rays, bright endpoints where a beam returned
    if len(frame.sonar_bearings):
        ranges = np.where(np.isfinite(frame.sonar_ranges), frame.sonar_ranges, frame.sonar_max_range)
        ranges = np.clip(ranges, 0.0, frame.sonar_max_range)
        directions = np.stack([np.cos(frame.sonar_bearings), np.sin(frame.sonar_bearings)], axis=1)
        ends_px = lay.top_px(frame.sonar_origin[:2] + ranges[:, None] * directions)
        rays = ends_px[:: -(-len(ends_px) // _MAX_SONAR_RAYS)]  # ceil division: at most _MAX_SONAR_RAYS
        origin_px = np.broadcast_to(lay.top_px(frame.sonar_origin[:2]), rays.shape)
        _draw_segments(canvas, top, origin_px, rays, SONAR_RAY_COLOUR, 1, alpha=_SONAR_RAY_ALPHA)
        hit = ranges < frame.sonar_max_range * (1.0 - _HIT_TOLERANCE)
        _draw_dots(canvas, top, ends_px[~hit], 0.5 * lw, SONAR_RAY_COLOUR)
        _draw_dots(canvas, top, ends_px[hit], 1.5 * lw, SONAR_HIT_COLOUR)

    # --- walls, trails, camera footprints (green when that robot sees the other's tag)
    corners = np.array([[0.0, 0.0], [length, 0.0], [length, tank_w], [0.0, tank_w]])
    top_lines.polyline(lay.top_px(corners), WALL_COLOUR, closed=True)
    walls = lay.side_px(np.array([[0.0, 0.0], [0.0, -depth], [length, -depth], [length, 0.0]]))
    side_lines.polyline(walls, WALL_COLOUR)  # end walls and floor
    side_lines.add(walls[0], walls[3], SURFACE_COLOUR)
    top_lines.polyline(lay.top_px(frame.asv_trail), ASV_TRAIL_COLOUR)
    top_lines.polyline(lay.top_px(frame.auv_trail[:, :2]), AUV_TRAIL_COLOUR)
    side_lines.polyline(lay.side_px(frame.auv_trail[:, [0, 2]]), AUV_TRAIL_COLOUR)
    for poly, seen in ((frame.asv_footprint, frame.asv_sees_tag), (frame.auv_footprint, frame.auv_sees_tag)):
        top_lines.polyline(lay.top_px(poly), FOOTPRINT_SEEN_COLOUR if seen else FOOTPRINT_UNSEEN_COLOUR, closed=True)
    top_lines.draw(canvas, top, lw)
    side_lines.draw(canvas, side, lw)

    # --- waypoints and the target bullseye
    if len(path_px):
        _draw_dots(canvas, top, path_px[:-1], 1.5 * lw, PATH_COLOUR)
        ring = 4.0 * lw  # outer radius (px); then white at 0.6 and a centre at 0.3 of it
        _fill_disc(canvas, top, path_px[-1], ring, TARGET_COLOUR)
        _fill_disc(canvas, top, path_px[-1], 0.6 * ring, PATH_COLOUR)
        _fill_disc(canvas, top, path_px[-1], 0.3 * ring, TARGET_COLOUR)

    # --- robots, in both views
    _draw_robots(canvas, top, frame, [0, 1], lay.top_px, lw)
    _draw_robots(canvas, side, frame, [0, 2], lay.side_px, lw)

    # --- status bar: "t=12.3s  running  asv tag:yes  auv tag:no"
    bar: Clip = (lay.bar_rows[0], lay.bar_rows[1], 0, lay.width)
    fs = lay.font_scale
    row = bar[0] + 2 * fs
    gap = 2 * fs * _FONT_ADVANCE  # two blank characters
    col = _draw_text(canvas, bar, row, lay.margin, f"t={frame.time:.1f}s", fs, TEXT_COLOUR)
    if frame.status:
        status_colour = _STATUS_COLOURS.get(frame.status.lower(), TEXT_COLOUR)
        col = _draw_text(canvas, bar, row, col + gap, frame.status, fs, status_colour)
    for name, seen in (("asv", frame.asv_sees_tag), ("auv", frame.auv_sees_tag)):
        colour = FOOTPRINT_SEEN_COLOUR if seen else FOOTPRINT_UNSEEN_COLOUR
        col = _draw_text(canvas, bar, row, col + gap, f"{name} tag:{'yes' if seen else 'no'}", fs, colour)
    return _to_rgb(canvas)


# ---------------------------------------------------------------------------------------------------
# Human window
# ---------------------------------------------------------------------------------------------------
_NON_INTERACTIVE_BACKENDS = frozenset({"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"})  # matplotlib's


class HumanViewer:
    """One matplotlib window showing successive RGB frames (``render_mode="human"``).

    Raises RuntimeError at construction when no display is available or matplotlib is missing.
    """

    def __init__(self, title: str = "dogwalk_env") -> None:
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise RuntimeError(
                "render_mode='human' needs a display, but neither DISPLAY nor WAYLAND_DISPLAY is set; "
                "run in a desktop session (or under xvfb-run), or use render_mode='rgb_array'"
            )
        try:
            import matplotlib
            import matplotlib.pyplot as plt
        except ImportError as exc:
            raise RuntimeError(
                "render_mode='human' needs matplotlib: pip install matplotlib (or pip install 'dogwalk-env[viz]')"
            ) from exc
        backend = str(matplotlib.get_backend()).lower()
        if backend in _NON_INTERACTIVE_BACKENDS:
            raise RuntimeError(
                f"render_mode='human' needs an interactive matplotlib backend and a display, but the backend is "
                f"'{backend}'; install a GUI toolkit (e.g. tkinter or PyQt) or set MPLBACKEND, "
                "or use render_mode='rgb_array'"
            )
        self._plt: Any = plt
        self._title = title
        self._fig: Any = None
        self._image: Any = None

    def show(self, rgb: np.ndarray) -> None:
        """Show ``rgb`` (uint8 [H, W, 3]) in the window, creating or re-creating it when needed."""
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be a uint8 array of shape [H, W, 3], got {rgb.dtype} {rgb.shape}")
        plt = self._plt
        height, width = rgb.shape[:2]
        if self._fig is None or not plt.fignum_exists(self._fig.number):
            dpi = 100.0  # matplotlib's default: one figure inch per 100 image pixels
            self._fig = plt.figure(self._title, figsize=(width / dpi, height / dpi), dpi=dpi)
            ax = self._fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._image = ax.imshow(rgb, interpolation="nearest")
            plt.show(block=False)
        else:
            if self._image.get_array().shape[:2] != (height, width):
                self._image.set_extent((-0.5, width - 0.5, height - 0.5, -0.5))
                self._image.axes.set_xlim(-0.5, width - 0.5)
                self._image.axes.set_ylim(height - 0.5, -0.5)
            self._image.set_data(rgb)
        self._fig.canvas.draw_idle()
        self._fig.canvas.flush_events()

    def close(self) -> None:
        """Close the window (no-op when none is open)."""
        if self._fig is not None:
            self._plt.close(self._fig)
        self._fig = None
        self._image = None

    def __enter__(self) -> HumanViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
