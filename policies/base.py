"""The policy interface shared by the scripted controllers, the baselines and learned agents.

A :class:`MultiAgentPolicy` is one :class:`Controller` per agent. Each controller is built for its
agent from static metadata only (the observation field map and the control step) and, at every step,
receives that agent's observation and nothing else: no global state, no infos, no other agent's
observation, and the two controllers share no mutable object. This is the paper's "fully distributed"
setting (no communication, no underwater localisation).
"""

from __future__ import annotations

import abc
import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np


@dataclass(frozen=True, kw_only=True)
class ControllerRecord:
    """What a controller was doing at its last ``act`` (for plots and tests; never fed back).

    Attributes:
        level: Active level of the dog walking hierarchy: 0 visual connection, 1 the AUV pulling
            (avoidance / weighting), 2 the ASV yanking back (Algorithm I / lambda flip).
        lam: The AUV's avoidance direction lambda (+1 left, -1 right; docs/paper.md R1). NaN for the ASV.
        k_ratio: K_P / K_V of the ASV's weighting (eq. (5)); 1.0 when balanced. NaN for the AUV.
        zone: Where the other robot's tag is in this robot's image: "safe" (Omega_S),
            "integration" (Omega_I) or "lost".
        avoiding: Obstacle repulsion active (AUV), or the ASV's weighting/turn active.
        extra: Further named values (controller specific), e.g. timers.
    """

    level: int = 0
    lam: float = float("nan")
    k_ratio: float = float("nan")
    zone: str = "safe"
    avoiding: bool = False
    extra: Mapping[str, float] = field(default_factory=dict)


class Controller(abc.ABC):
    """One agent's controller. Subclasses implement :meth:`reset` and :meth:`act`.

    Args:
        agent: ``"asv"`` or ``"auv"``.
        fields: The env's ``observation_fields(agent)``: field name -> slice.
        dt: Control step (s), for the controller's own timers.
    """

    agents: ClassVar[tuple[str, ...]] = ("asv", "auv")

    def __init__(self, agent: str, fields: Mapping[str, slice], dt: float) -> None:
        if agent not in self.agents:
            raise ValueError(f"{type(self).__name__} controls {list(self.agents)}, not {agent!r}")
        if dt <= 0:
            raise ValueError(f"dt must be > 0 s, got {dt}")
        self.agent = agent
        self.fields: dict[str, slice] = dict(fields)
        self.dt = float(dt)
        self.record = ControllerRecord()

    def read(self, observation: np.ndarray, name: str) -> np.ndarray:
        """A named field of the observation (a view of the float32 array)."""
        return observation[self.fields[name]]

    @abc.abstractmethod
    def reset(self, seed: int | None = None) -> None:
        """Clear internal state (timers, memories) at the start of an episode."""

    @abc.abstractmethod
    def act(self, observation: np.ndarray) -> np.ndarray:
        """The action for this agent's own observation (float32, in the agent's action space)."""


class MultiAgentPolicy:
    """One controller per agent; maps ``{agent: obs}`` to ``{agent: action}``.

    Each controller is called with its own agent's observation alone. The controllers are deep
    copies, so they cannot share mutable state through the objects passed in.
    """

    def __init__(self, controllers: Mapping[str, Controller], name: str = "policy") -> None:
        self.name = name
        self.controllers = {agent: copy.deepcopy(c) for agent, c in controllers.items()}
        for agent, c in self.controllers.items():
            if c.agent != agent:
                raise ValueError(f"controller for {agent!r} was built for {c.agent!r}")

    def reset(self, seed: int | None = None) -> None:
        """Reset every controller; each gets its own child seed."""
        seeds = np.random.SeedSequence(seed).spawn(len(self.controllers)) if seed is not None else None
        for i, c in enumerate(self.controllers.values()):
            c.reset(None if seeds is None else int(seeds[i].generate_state(1)[0]))

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """One action per agent present in ``observations``."""
        return {agent: self.controllers[agent].act(obs) for agent, obs in observations.items()}

    def records(self) -> dict[str, ControllerRecord]:
        """Each controller's record of its last ``act``."""
        return {agent: c.record for agent, c in self.controllers.items()}


class RandomController(Controller):
    """Uniform random actions (a floor for comparisons)."""

    def __init__(self, agent: str, fields: Mapping[str, slice], dt: float, action_dim: int) -> None:
        super().__init__(agent, fields, dt)
        self.action_dim = int(action_dim)
        self._rng = np.random.default_rng()

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, observation: np.ndarray) -> np.ndarray:
        self.record = ControllerRecord(zone="safe")
        return self._rng.uniform(-1.0, 1.0, self.action_dim).astype(np.float32)
