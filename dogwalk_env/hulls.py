"""Hull sizes of the two robots, shared by the physics, sensors, collision and scenario checks.

Sizes are the bounding boxes of the real vehicles (docs/model.md M1 and M2).
"""

from __future__ import annotations

from typing import Final

# BlueROV2 Heavy, length x beam x height (m): Blue Robotics spec sheet as in von Benzon et al. 2022.
AUV_HULL: Final[tuple[float, float, float]] = (0.457, 0.575, 0.254)
# MallARD collision box (m): EEEManchester/MallARD_Sim_2 `mallard_main.xacro`.
ASV_HULL: Final[tuple[float, float, float]] = (0.564, 0.5, 0.152)
# MallARD draft below the waterline (m): the hull tubes (r = 0.057 m) float with buoyancy 1.2 x weight,
# so the submerged depth is about 0.1 m including the thruster pods (estimate).
ASV_DRAFT: Final[float] = 0.10


def footprint_radius(hull: tuple[float, float, float]) -> float:
    """Radius of the circle that circumscribes the hull's horizontal footprint (m)."""
    return 0.5 * float((hull[0] ** 2 + hull[1] ** 2) ** 0.5)
