"""A named policy in both of its forms: one episode (:class:`MultiAgentPolicy`) and N tanks at once.

Every policy the project ships is a :class:`PolicySpec` defined beside its code (``DOG_WALKING`` and
``DOG_WALKING_PAPER`` in :mod:`dogwalk_policies.dog_walking`, ``RANDOM`` here, ``IBVS`` in
:mod:`dogwalk_baselines.ibvs`, learned ones from :func:`dogwalk_policies.learned.learned_spec`); the application's registry
(:mod:`dogwalk.registry`) only maps names to these objects. A policy without a compiled batched form
runs in a batch as :class:`PerTankPolicy`, one independent copy per tank, which gives the same actions
as running each episode on its own.

Factories read only the env's static metadata (``observation_fields``, ``config.dt``,
``config.safe_area``, ``action_space``, ``possible_agents``), never its state, so they work on the single
and the batched env alike.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from gymnasium import spaces

from dogwalk_policies.base import ControllerRecord, MultiAgentPolicy, RandomController


class BatchedPolicyLike(Protocol):
    """What the episode runner needs of a policy over N tanks."""

    name: str
    n_envs: int

    def reset(self, mask: np.ndarray | None = None, seeds: Sequence[int] | None = None) -> None: ...

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]: ...

    def levels(self) -> dict[str, np.ndarray]: ...

    def records(self, i: int) -> dict[str, ControllerRecord]: ...


SingleFactory = Callable[[Any], MultiAgentPolicy]
BatchedFactory = Callable[[Any, int], BatchedPolicyLike]


@dataclass(frozen=True)
class PolicySpec:
    """A policy by name: how to build it for one episode and for N tanks.

    Attributes:
        name: The name tables and records use.
        single: ``env -> MultiAgentPolicy``.
        batched: ``(env, n_envs) -> batched policy`` with compiled kernels, or None (then
            :meth:`make_batched` runs ``n_envs`` independent copies of the single form).
        description: One line for ``dogwalk`` listings.
    """

    name: str
    single: SingleFactory
    batched: BatchedFactory | None = None
    description: str = ""

    def make(self, env: Any) -> MultiAgentPolicy:
        """A fresh policy for one episode of ``env``."""
        return self.single(env)

    def make_batched(self, env: Any, n_envs: int | None = None) -> BatchedPolicyLike:
        """A fresh policy for ``n_envs`` tanks (default ``env.n_envs``)."""
        n = int(n_envs if n_envs is not None else env.n_envs)
        if self.batched is not None:
            return self.batched(env, n)
        if getattr(env, "tanks_differ", False):  # each copy sees its own tank's spaces, as in its own env
            bounds = {a: env.tank_observation_bounds(a) for a in env.possible_agents}
            views = [TankView(env, {a: spaces.Box(lo[i], hi[i], dtype=np.float32) for a, (lo, hi) in bounds.items()})
                     for i in range(n)]
            return PerTankPolicy([self.single(view) for view in views], name=self.name)
        return PerTankPolicy([self.single(env) for _ in range(n)], name=self.name)

    @property
    def compiled_batch(self) -> bool:
        """Whether the batched form steps every tank in one compiled call."""
        return self.batched is not None


class TankView:
    """One tank of a batched env as a single env's factory sees it: the batched env's attributes, with
    that tank's observation spaces (its own bounds where the batch's tanks differ in size)."""

    def __init__(self, env: Any, observation_spaces: Mapping[str, Any]) -> None:
        self._env = env
        self._spaces = dict(observation_spaces)

    def observation_space(self, agent: str) -> Any:
        self._env.observation_space(agent)  # the batched env's check of the name
        return self._spaces[agent]

    def __getattr__(self, name: str) -> Any:
        return getattr(self._env, name)


class PerTankPolicy:
    """N independent :class:`MultiAgentPolicy` copies behind the batched interface (tank i -> copy i).

    ``reset(seeds=...)`` seeds copy i with ``seeds[i]``, as the single env's episode would be, so tank i
    acts exactly as the policy does in an episode of its own.
    """

    def __init__(self, policies: Sequence[MultiAgentPolicy], name: str | None = None) -> None:
        if not policies:
            raise ValueError("PerTankPolicy needs at least one policy")
        self.policies = list(policies)
        self.name = name or self.policies[0].name
        self.n_envs = len(self.policies)

    def reset(self, mask: np.ndarray | None = None, seeds: Sequence[int] | None = None) -> None:
        if mask is None:
            rows: Any = range(self.n_envs)
        else:
            m = np.asarray(mask)
            rows = np.flatnonzero(m) if m.dtype == bool else m
        for i in rows:
            self.policies[int(i)].reset(None if seeds is None else int(seeds[int(i)]))

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        out: dict[str, list[np.ndarray]] = {a: [] for a in observations}
        for i, pol in enumerate(self.policies):
            actions = pol.act({a: obs[i] for a, obs in observations.items()})
            for a in observations:
                out[a].append(actions[a])
        return {a: np.stack(rows).astype(np.float32) for a, rows in out.items()}

    def levels(self) -> dict[str, np.ndarray]:
        agents = self.policies[0].controllers
        return {a: np.array([p.controllers[a].record.level for p in self.policies], dtype=np.int64) for a in agents}

    def records(self, i: int) -> dict[str, ControllerRecord]:
        return self.policies[i].records()


def _make_random(env: Any) -> MultiAgentPolicy:
    return MultiAgentPolicy(
        {a: RandomController(a, env.observation_fields(a), env.config.dt, env.action_space(a).shape[0])
         for a in env.possible_agents},
        name="random",
    )


#: Uniform random actions for both robots (a floor for comparisons; seeded per episode).
RANDOM = PolicySpec("random", _make_random, description="uniform random actions (a floor)")
