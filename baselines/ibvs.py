"""The VET/IBVS baseline (ERRATA 7): the formation of Yao et al. 2023/2024 without dog walking.

u^S = K_P P u^S + K_V V u^S with fixed K_P = K_V (no weighting) and no Algorithm I;
u^U = O u^U + V u^U + P u^U with the Level 1 repulsion at a fixed lambda (no Level 2 cue).
Same blocks and parameters as :mod:`dogwalk_policies.dog_walking`, so the comparison isolates the dog
walking mechanisms. ``make_ibvs`` (single env) and ``make_batched_ibvs`` (N tanks) run the same kernels.
"""

from __future__ import annotations

from typing import Any, Final

from dogwalk_policies.base import MultiAgentPolicy
from dogwalk_policies.batched import BatchedASVController, BatchedAUVController, BatchedPolicy
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import ASVController, AUVController
from dogwalk_policies.spec import PolicySpec

#: The dog walking mechanisms the baseline leaves out (ERRATA 7).
ASV_OPTIONS: Final[dict[str, bool]] = {"weighting": False, "level2": False}
AUV_OPTIONS: Final[dict[str, bool]] = {"level2": False}


def make_ibvs(env: Any, config: DogWalkingConfig | None = None) -> MultiAgentPolicy:
    """The VET/IBVS baseline policy for ``env`` (fixed lambda = ``config.lam0``)."""
    cfg = config or DogWalkingConfig()
    dt, safe = env.config.dt, tuple(env.config.safe_area)
    return MultiAgentPolicy(
        {"asv": ASVController(env.observation_fields("asv"), dt, safe, cfg, **ASV_OPTIONS),
         "auv": AUVController(env.observation_fields("auv"), dt, safe, cfg, **AUV_OPTIONS)},
        name="ibvs",
    )


def make_batched_ibvs(env: Any, n_envs: int | None = None, config: DogWalkingConfig | None = None) -> BatchedPolicy:
    """The VET/IBVS baseline over ``n_envs`` tanks (default ``env.n_envs``) of a batched ``env``."""
    cfg = config or DogWalkingConfig()
    dt, safe, n = env.config.dt, tuple(env.config.safe_area), int(n_envs if n_envs is not None else env.n_envs)
    return BatchedPolicy(
        {"asv": BatchedASVController(env.observation_fields("asv"), dt, safe, cfg, n, **ASV_OPTIONS),
         "auv": BatchedAUVController(env.observation_fields("auv"), dt, safe, cfg, n, **AUV_OPTIONS)},
        name="ibvs",
    )


#: The VET/IBVS baseline with the default :class:`DogWalkingConfig` (fixed lambda = ``lam0``).
IBVS = PolicySpec(
    "ibvs",
    make_ibvs,
    lambda env, n: make_batched_ibvs(env, n),
    description="the VET/IBVS baseline: the formation without the dog walking mechanisms",
)
