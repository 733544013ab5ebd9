"""The tank scene: what one ``rgb_array`` frame shows (:class:`RenderFrame`), where the world lands in the
picture (:class:`RenderLayout`) and the drawing of it onto a :mod:`~dogwalk_env.render.raster` canvas.

One image, top to bottom:

* **top view** (x right, y up): tank, obstacles, planned surface path and target, trails, sonar fan,
  camera footprints and both robots;
* **side view** (x right, z up, same scale in metres per pixel): air, surface line, water, floor,
  obstacles as their x-extent x [z_min, z_max] rectangles, the AUV trail and both robots at their depth;
* **status bar**: ``t=12.3s  running  asv tag:yes  auv tag:no`` in a built-in 3x5 bitmap font.

Everything the renderer needs arrives in a :class:`RenderFrame`; :func:`render_rgb` is a pure function of
it. World frame, Euler convention and obstacle packing follow the README's "Frames" section (z up, surface z = 0,
R_world_from_body = Rz(yaw) Ry(pitch) Rx(roll), obstacle rows [shape, x, y, hx, hy, z_min, z_max, yaw]).
Pixel convention: that of :mod:`dogwalk_env.render.raster` (u = column, v = row, pixel centres at + 0.5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dogwalk_env.geometry import (
    OBS_HX,
    OBS_HY,
    OBS_X,
    OBS_Y,
    OBS_YAW,
    OBS_ZMAX,
    OBS_ZMIN,
    SHAPE_CYLINDER,
    rot_world_from_body,
)
from dogwalk_env.hulls import ASV_HULL, AUV_HULL
from dogwalk_env.render.raster import (
    CANVAS_DTYPE,
    FONT_ADVANCE,
    FONT_H,
    Clip,
    Colour,
    Lines,
    convex_hull,
    draw_dots,
    draw_segments,
    draw_text,
    fill_convex_polygon,
    fill_disc,
    fill_rect,
    pack,
    to_rgb,
)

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
DEFAULT_WIDTH = 800  # image width (pixels) when none is asked for
_WIDTH_PER_FONT_SCALE = 400  # one more image pixel per font pixel for each 400 px of image width
_BAR_PAD = 2  # font pixels of status bar above and below the text
_BAR_FIELD_GAP = 2  # blank characters between the fields of the status bar
_CYLINDER_EDGE = 1.0  # pixels: dark rim of a cylinder's disc
# Radii in line-width units (``RenderLayout.line_width``): dots at sonar beam ends, waypoints, the target.
_SONAR_MISS_DOT = 0.5  # beam end with no return
_SONAR_HIT_DOT = 1.5  # beam end at a return
_WAYPOINT_DOT = 1.5
_TARGET_RING = 4.0  # outer radius of the target bullseye ...
_TARGET_WHITE_FRAC, _TARGET_CENTRE_FRAC = 0.6, 0.3  # ... then a white disc and the centre, as fractions of it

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


def render_layout(tank: tuple[float, float, float], width: int = DEFAULT_WIDTH) -> RenderLayout:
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
    font_scale = max(1, width // _WIDTH_PER_FONT_SCALE)
    bar_h = (FONT_H + 2 * _BAR_PAD) * font_scale  # glyph plus padding above and below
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
# World geometry
# ---------------------------------------------------------------------------------------------------
# Corners of a unit box centred at the origin, [8, 3]; scaled by the hull (length, beam, height).
_BOX_CORNERS = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)])


def _box_corners_xy(row: np.ndarray) -> np.ndarray:
    """World xy corners [4, 2] of a box obstacle row (the packing of Scenario.obstacle_array)."""
    c, s = np.cos(row[OBS_YAW]), np.sin(row[OBS_YAW])
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=np.float64) * row[OBS_HX : OBS_HY + 1]
    return row[OBS_X : OBS_Y + 1] + local @ np.array([[c, s], [-s, c]])


def _x_half_extent(row: np.ndarray) -> float:
    """Half of an obstacle's extent along world x (m)."""
    if row[0] == SHAPE_CYLINDER:
        return float(row[OBS_HX])
    return float(abs(row[OBS_HX] * np.cos(row[OBS_YAW])) + abs(row[OBS_HY] * np.sin(row[OBS_YAW])))


# ---------------------------------------------------------------------------------------------------
# Picture
# ---------------------------------------------------------------------------------------------------
def _robot_shapes(
    pose: np.ndarray, hull: tuple[float, float, float], axes: list[int], to_px: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel outline of a robot's oriented hull box projected on ``axes``, and its heading tick ends.

    The tick runs ahead of the bow so it never covers the hull.
    """
    rot = rot_world_from_body(pose[3], pose[4], pose[5])
    corners = pose[:3] + (_BOX_CORNERS * np.asarray(hull)) @ rot.T
    bow = pose[:3] + rot[:, 0] * (0.5 * hull[0])
    tip = bow + rot[:, 0] * (_HEADING_TICK_FRAC * hull[0])
    return convex_hull(to_px(corners[:, axes])), to_px(bow[axes]), to_px(tip[axes])


def _draw_robots(canvas: np.ndarray, clip: Clip, frame: RenderFrame, axes: list[int], to_px: Any, lw: int) -> None:
    """Both robots in one view: AUV, then the ASV above it, then the AUV outline so it shows through."""
    auv, auv_bow, auv_tip = _robot_shapes(frame.auv_pose, AUV_HULL, axes, to_px)
    asv, asv_bow, asv_tip = _robot_shapes(frame.asv_pose, ASV_HULL, axes, to_px)
    fill_convex_polygon(canvas, clip, auv, AUV_COLOUR)
    fill_convex_polygon(canvas, clip, asv, ASV_COLOUR)
    lines = Lines()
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
    border, tank_top, air, water_side, floor, bar = range(6)  # one template row per kind of band
    templates = np.empty((6, lay.width), dtype=CANVAS_DTYPE)
    templates[:] = pack(FRAME_COLOUR)  # every band starts as frame; tank bands get water between the walls
    templates[tank_top, c0:c1] = pack(WATER_COLOUR)  # top view, tank rows
    templates[air] = pack(AIR_COLOUR)
    templates[water_side, c0:c1] = pack(WATER_COLOUR)  # side view, water rows
    templates[floor] = pack(FLOOR_COLOUR)
    templates[bar] = pack(BAR_COLOUR)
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
    kinds = [border, tank_top, border, air, water_side, floor, bar]  # band between consecutive edges
    return templates[np.repeat(kinds, np.diff(edges))]


def render_rgb(frame: RenderFrame, width: int = DEFAULT_WIDTH) -> np.ndarray:
    """Render ``frame`` into a fresh uint8 [H, W, 3] image (W = ``width``); a pure function of ``frame``.

    H follows from the tank shape (see :func:`render_layout`).
    """
    lay = render_layout(frame.tank, width)
    length, tank_w, depth = lay.tank
    lw = lay.line_width
    canvas = _background(lay)
    top: Clip = (lay.top_rows[0], lay.top_rows[1], 0, lay.width)
    side: Clip = (lay.side_rows[0], lay.side_rows[1], 0, lay.width)
    auv_z = float(frame.auv_pose[2])
    top_thin, side_thin = Lines(), Lines()  # 1 px: obstacle edges, path
    top_lines, side_lines = Lines(), Lines()  # line-width px: walls, trails, footprints

    # --- obstacles, lowest top first so taller ones cover them; edges all drawn on top afterwards
    for row in frame.obstacles[np.argsort(frame.obstacles[:, OBS_ZMAX], kind="stable")]:
        colour = OBSTACLE_BLOCKING_COLOUR if row[OBS_ZMAX] > auv_z else OBSTACLE_BELOW_COLOUR
        if row[0] == SHAPE_CYLINDER:  # vertical cylinder: a dark disc, then the fill a rim smaller
            centre, radius = lay.top_px(row[OBS_X : OBS_Y + 1]), row[OBS_HX] * lay.scale
            fill_disc(canvas, top, centre, radius, OBSTACLE_EDGE_COLOUR)
            fill_disc(canvas, top, centre, radius - _CYLINDER_EDGE, colour)
        else:  # box
            poly = lay.top_px(_box_corners_xy(row))
            fill_convex_polygon(canvas, top, poly, colour)
            top_thin.polyline(poly, OBSTACLE_EDGE_COLOUR, closed=True)
        ex = _x_half_extent(row)
        x, z_min, z_max = row[OBS_X], row[OBS_ZMIN], row[OBS_ZMAX]
        (u0, v0), (u1, v1) = lay.side_px(np.array([[x - ex, z_min], [x + ex, z_max]]))
        fill_rect(canvas, side, u0, v0, u1, v1, colour)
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
        draw_segments(canvas, top, origin_px, rays, SONAR_RAY_COLOUR, 1, alpha=_SONAR_RAY_ALPHA)
        hit = ranges < frame.sonar_max_range * (1.0 - _HIT_TOLERANCE)
        draw_dots(canvas, top, ends_px[~hit], _SONAR_MISS_DOT * lw, SONAR_RAY_COLOUR)
        draw_dots(canvas, top, ends_px[hit], _SONAR_HIT_DOT * lw, SONAR_HIT_COLOUR)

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
        draw_dots(canvas, top, path_px[:-1], _WAYPOINT_DOT * lw, PATH_COLOUR)
        ring = _TARGET_RING * lw  # pixels
        fill_disc(canvas, top, path_px[-1], ring, TARGET_COLOUR)
        fill_disc(canvas, top, path_px[-1], _TARGET_WHITE_FRAC * ring, PATH_COLOUR)
        fill_disc(canvas, top, path_px[-1], _TARGET_CENTRE_FRAC * ring, TARGET_COLOUR)

    # --- robots, in both views
    _draw_robots(canvas, top, frame, [0, 1], lay.top_px, lw)
    _draw_robots(canvas, side, frame, [0, 2], lay.side_px, lw)

    # --- status bar: "t=12.3s  running  asv tag:yes  auv tag:no"
    bar: Clip = (lay.bar_rows[0], lay.bar_rows[1], 0, lay.width)
    fs = lay.font_scale
    row = bar[0] + _BAR_PAD * fs
    gap = _BAR_FIELD_GAP * fs * FONT_ADVANCE
    col = draw_text(canvas, bar, row, lay.margin, f"t={frame.time:.1f}s", fs, TEXT_COLOUR)
    if frame.status:
        status_colour = _STATUS_COLOURS.get(frame.status.lower(), TEXT_COLOUR)
        col = draw_text(canvas, bar, row, col + gap, frame.status, fs, status_colour)
    for name, seen in (("asv", frame.asv_sees_tag), ("auv", frame.auv_sees_tag)):
        colour = FOOTPRINT_SEEN_COLOUR if seen else FOOTPRINT_UNSEEN_COLOUR
        col = draw_text(canvas, bar, row, col + gap, f"{name} tag:{'yes' if seen else 'no'}", fs, colour)
    return to_rgb(canvas)

