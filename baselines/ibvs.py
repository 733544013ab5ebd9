"""The VET/IBVS baseline (ERRATA 7): the formation of Yao et al. 2023/2024 without dog walking.

u^S = K_P P u^S + K_V V u^S with fixed K_P = K_V (no weighting) and no Algorithm I;
u^U = O u^U + V u^U + P u^U with the Level 1 repulsion at a fixed lambda (no Level 2 cue).
Same blocks and parameters as :mod:`policies.dog_walking`, so the comparison isolates the dog
walking mechanisms.
"""

from __future__ import annotations

from typing import Any

from policies.base import MultiAgentPolicy
from policies.config import DogWalkingConfig
from policies.dog_walking import ASVController, AUVController


def make_ibvs(env: Any, config: DogWalkingConfig | None = None) -> MultiAgentPolicy:
    """The VET/IBVS baseline policy for ``env`` (fixed lambda = ``config.lam0``)."""
    cfg = config or DogWalkingConfig()
    dt, safe = env.config.dt, tuple(env.config.safe_area)
    return MultiAgentPolicy(
        {"asv": ASVController(env.observation_fields("asv"), dt, safe, cfg, weighting=False, level2=False),
         "auv": AUVController(env.observation_fields("auv"), dt, safe, cfg, level2=False)},
        name="ibvs",
    )
