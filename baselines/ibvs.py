"""The VET/IBVS baseline (docs/paper.md R7): the formation of Yao et al. 2023/2024 without dog walking.

u^S = K_P P u^S + K_V V u^S with fixed K_P = K_V (no weighting) and no Algorithm I;
u^U = O u^U + V u^U + P u^U with the Level 1 repulsion at a fixed lambda (no Level 2 cue).
It is the dog walking controller with exactly those three mechanisms switched off
(:func:`dogwalk_policies.dog_walking.mechanism_options`): same blocks, same parameters, so the comparison
isolates the dog walking mechanisms. ``make_ibvs`` (single env) and ``make_batched_ibvs`` (N tanks) run
the same kernels.
"""

from __future__ import annotations

from typing import Any, Final

from dogwalk_policies.base import MultiAgentPolicy
from dogwalk_policies.batched import BatchedPolicy
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec, make_batched_dog_walking, make_dog_walking
from dogwalk_policies.spec import PolicySpec

#: The dog walking mechanisms the baseline leaves out (docs/paper.md R7).
BASELINE_OFF: Final[tuple[str, ...]] = ("algorithm_i", "lambda_inference", "weighting")


def make_ibvs(env: Any, config: DogWalkingConfig | None = None) -> MultiAgentPolicy:
    """The VET/IBVS baseline policy for ``env`` (fixed lambda = ``config.lam0``)."""
    return make_dog_walking(env, config, BASELINE_OFF, name="ibvs")


def make_batched_ibvs(env: Any, n_envs: int | None = None, config: DogWalkingConfig | None = None) -> BatchedPolicy:
    """The VET/IBVS baseline over ``n_envs`` tanks (default ``env.n_envs``) of a batched ``env``."""
    return make_batched_dog_walking(env, n_envs, config, BASELINE_OFF, name="ibvs")


def ibvs_spec(config: DogWalkingConfig | None = None, name: str = "ibvs") -> PolicySpec:
    """The baseline with ``config``, in both forms."""
    spec = dog_walking_spec(config, BASELINE_OFF, name=name)
    return PolicySpec(name, spec.single, spec.batched,
                      description="the VET/IBVS baseline: the formation without the dog walking mechanisms")


#: The VET/IBVS baseline with the default :class:`DogWalkingConfig` (fixed lambda = ``lam0``).
IBVS = ibvs_spec()
