"""Rendering of a dogwalk_env frame (moved from ``dogwalk_env/render.py``; split into modules next)."""

from dogwalk_env.render.scene import *  # noqa: F401,F403
