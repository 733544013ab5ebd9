"""Scenarios: the tank, its obstacles, the robots' start poses, the ASV's surface path and the time limit.

The public API is re-exported here; each concern lives in its own module (imports point down only:
``limits`` <- ``fields`` <- ``shapes`` <- ``schema`` <- ``corridor`` <- ``random_tanks``, ``surface`` <-
``schema``, and ``schema`` <- ``files``):

* :mod:`~dogwalk_env.scenarios.limits`: the physical bound on every number (tank size, current, time
  limit, counts, yaws), each with its reason.
* :mod:`~dogwalk_env.scenarios.fields`: :class:`ScenarioError` and the field-level checks (numbers,
  ranges, mappings, sequences) behind every validation message.
* :mod:`~dogwalk_env.scenarios.shapes`: the validated components (:class:`Tank`, :class:`Cylinder`,
  :class:`Box`, :class:`ASVStart`, :class:`AUVStart`).
* :mod:`~dogwalk_env.scenarios.surface`: whether the ASV's hull can get from its start to a point past
  the obstacles that reach its draft (the "target behind a wall" check).
* :mod:`~dogwalk_env.scenarios.schema`: the validated :class:`Scenario`, the frames and the YAML schema.
* :mod:`~dogwalk_env.scenarios.files`: YAML reading (:func:`from_yaml`), the built-in scenarios
  (:func:`names`, whose YAML files sit next to these modules) and :func:`load`. Whatever a file holds,
  loading it raises nothing but :class:`ScenarioError` (or ``FileNotFoundError`` for a missing file).
* :mod:`~dogwalk_env.scenarios.corridor`: :func:`corridor_exists`, the AUV corridor (feasibility) search, and
  :func:`corridor_clearance`, its narrowest point.
* :mod:`~dogwalk_env.scenarios.random_tanks`: :func:`random_scenario`, seeded random cluttered tanks, and
  :func:`random_current`, a random horizontal current for one.
"""

from __future__ import annotations

from dogwalk_env.scenarios.corridor import corridor_clearance, corridor_exists
from dogwalk_env.scenarios.fields import ScenarioError
from dogwalk_env.scenarios.files import from_yaml, load, names
from dogwalk_env.scenarios.random_tanks import random_current, random_scenario
from dogwalk_env.scenarios.schema import (
    ASV_RADIUS,
    AUV_HALF_HEIGHT,
    AUV_RADIUS,
    ASVStart,
    AUVStart,
    Box,
    Cylinder,
    Obstacle,
    Scenario,
    Tank,
)

__all__ = [
    "ASVStart",
    "AUVStart",
    "Box",
    "Cylinder",
    "Obstacle",
    "Scenario",
    "ScenarioError",
    "Tank",
    "corridor_clearance",
    "corridor_exists",
    "from_yaml",
    "load",
    "names",
    "random_current",
    "random_scenario",
]
