"""Former home of the tank kernels, kept only for imports not yet moved.

The kernels are in :mod:`dogwalk_env.engine` (``tank``: physics, sensing, observations, collisions;
``scoring``: rewards, planner, episode ends; ``batch``: N tanks per call) and every packed layout is in
:mod:`dogwalk_env.layout`. Import from there; this module re-exports the names code outside the engine
still reads (``policies.runner`` reads COLLISION_NAMES) and goes once nothing imports it.
"""

from __future__ import annotations

from dogwalk_env.layout import COLLISION_NAMES, REWARD_TERMS

__all__ = ["COLLISION_NAMES", "REWARD_TERMS"]
