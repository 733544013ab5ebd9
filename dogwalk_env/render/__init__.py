"""Rendering of a dogwalk_env frame: ``rgb_array`` images and the ``human`` window.

Modules, each importing only those below it:

* :mod:`~dogwalk_env.render.viewer`: :class:`HumanViewer`, the matplotlib window (``render_mode="human"``);
* :mod:`~dogwalk_env.render.scene`: :class:`RenderFrame` (what one picture shows), :func:`render_layout`
  (where the world lands) and :func:`render_rgb` (the tank, obstacles, path, sonar, footprints and robots in a
  top view, a side view and a status bar), plus the palette;
* :mod:`~dogwalk_env.render.raster`: the generic packed-RGB canvas, fills, lines, dots and the 3x5 pixel font.

This package re-exports the names the rest of the repository uses.
"""

from __future__ import annotations

from dogwalk_env.render.raster import Colour, text_mask
from dogwalk_env.render.scene import (
    AIR_COLOUR,
    ASV_COLOUR,
    ASV_TRAIL_COLOUR,
    AUV_COLOUR,
    AUV_TRAIL_COLOUR,
    BAR_COLOUR,
    FLOOR_COLOUR,
    FOOTPRINT_SEEN_COLOUR,
    FOOTPRINT_UNSEEN_COLOUR,
    FRAME_COLOUR,
    HEADING_COLOUR,
    HULL_EDGE_COLOUR,
    OBSTACLE_BELOW_COLOUR,
    OBSTACLE_BLOCKING_COLOUR,
    OBSTACLE_EDGE_COLOUR,
    PATH_COLOUR,
    SONAR_HIT_COLOUR,
    SONAR_RAY_COLOUR,
    SURFACE_COLOUR,
    TARGET_COLOUR,
    TEXT_COLOUR,
    WALL_COLOUR,
    WATER_COLOUR,
    DEFAULT_WIDTH,
    RenderFrame,
    RenderLayout,
    render_layout,
    render_rgb,
)
from dogwalk_env.render.viewer import HumanViewer

__all__ = [
    "AIR_COLOUR",
    "ASV_COLOUR",
    "ASV_TRAIL_COLOUR",
    "AUV_COLOUR",
    "AUV_TRAIL_COLOUR",
    "BAR_COLOUR",
    "FLOOR_COLOUR",
    "FOOTPRINT_SEEN_COLOUR",
    "FOOTPRINT_UNSEEN_COLOUR",
    "FRAME_COLOUR",
    "HEADING_COLOUR",
    "HULL_EDGE_COLOUR",
    "OBSTACLE_BELOW_COLOUR",
    "OBSTACLE_BLOCKING_COLOUR",
    "OBSTACLE_EDGE_COLOUR",
    "PATH_COLOUR",
    "SONAR_HIT_COLOUR",
    "SONAR_RAY_COLOUR",
    "SURFACE_COLOUR",
    "TARGET_COLOUR",
    "TEXT_COLOUR",
    "WALL_COLOUR",
    "WATER_COLOUR",
    "DEFAULT_WIDTH",
    "Colour",
    "HumanViewer",
    "RenderFrame",
    "RenderLayout",
    "render_layout",
    "render_rgb",
    "text_mask",
]
