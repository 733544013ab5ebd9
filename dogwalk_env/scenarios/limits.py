"""Physical bounds on every scenario number, each with its reason.

A value outside these bounds is refused with a :class:`~dogwalk_env.scenarios.fields.ScenarioError` that
names the field and the allowed range; nothing is clipped, except a yaw within :data:`YAW_SLACK` of
+-pi on either side (a rounded pi such as 3.1415926 or 3.14159265359), which is stored as exactly +-pi.
"""

from __future__ import annotations

from typing import Final

__all__ = [
    "MAX_CURRENT",
    "MAX_DESCRIPTION_CHARS",
    "MAX_NAME_CHARS",
    "MAX_OBSTACLES",
    "MAX_TANK_DEPTH",
    "MAX_TANK_SIDE",
    "MAX_TIME_LIMIT",
    "MAX_WAYPOINTS",
    "MIN_TANK_DEPTH",
    "MIN_TANK_SIDE",
    "START_CLEARANCE",
    "YAW_SLACK",
]

# Tank length and width (m). The observation bounds are computed from the tank (the ASV's pose in
# [0, length] x [0, width], waypoint and target offsets within +-hypot(length, width), the AUV depth in
# [0, depth]) and read as float32, and corridor_exists grids the floor plan in 0.05 m cells (a 100 m tank
# is 2000 x 2000 cells), so a 1e40 m tank breaks both. 100 m is a large test basin; below 1 m the
# robots (footprint radii 0.37-0.38 m) have no room to move.
MIN_TANK_SIDE: Final[float] = 1.0
MAX_TANK_SIDE: Final[float] = 100.0
# Tank depth (m): the ASV draws 0.1 m and the AUV hull is 0.254 m tall, so under 0.5 m there is no water
# column to dive in; 50 m is deeper than any test tank, and the same observation-bound argument applies.
MIN_TANK_DEPTH: Final[float] = 0.5
MAX_TANK_DEPTH: Final[float] = 50.0

# Water current speed |(vx, vy, vz)| (m/s). The robots' top speeds are 0.25 m/s (ASV) and 0.5 m/s (AUV
# surge) under the velocity autopilot, and about 1 m/s at full thrust: against a current faster than the
# AUV's top speed neither robot makes headway and both are swept into a wall whatever they command, so
# no controller can be tested there (a 27 m/s current is accepted by nothing physical).
MAX_CURRENT: Final[float] = 0.5

# Episode length (s). The episode runner records per-step traces (about 80 bytes per tank and step, and
# time_limit / dt steps: 36 001 at dt = 0.1 s) and sizes its batches by the longest episode, so an hour
# keeps one episode's buffers at a few MB; the longest built-in is 300 s.
MAX_TIME_LIMIT: Final[float] = 3600.0

# Counts. The batched engine pads every tank's obstacle and path arrays to the largest count in the batch,
# and its kernels test every obstacle for every sensor ray and hull at every substep: 100 obstacles is ten
# times the densest random family, and 100 waypoints is far more than a planner path in one tank needs.
MAX_OBSTACLES: Final[int] = 100
MAX_WAYPOINTS: Final[int] = 100

# Text fields: the name is printed in one-line messages, tables and file names; the description is free
# text (the built-ins use about 300 characters).
MAX_NAME_CHARS: Final[int] = 100
MAX_DESCRIPTION_CHARS: Final[int] = 10_000

# Yaws (rad) are angles in [-pi, pi] and are not wrapped: 4.71 is refused (write -1.571), so a file says
# what it means. A value within YAW_SLACK of +-pi (pi rounded to a few decimals) is stored as +-pi.
YAW_SLACK: Final[float] = 1e-6
#: Water kept at the start between the AUV's hull and the floor, and between its top and the ASV's hull
#: when it starts under it (m): a hull that starts touching either settles into it within the first step
#: and the episode ends in a collision nobody asked for.
START_CLEARANCE: Final[float] = 0.01
