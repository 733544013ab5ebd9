"""A single-agent Gymnasium view of the ParallelEnv: one learner, the other robot scripted.

The learner sees only its own agent's observation and the scripted partner only its own, as in the
multi-agent env; the team reward is the learner's reward. Typical use: train the dog (``agent="auv"``)
with the dog walking walker as its partner.

    env = SingleAgentEnv(agent="auv", partner=DOG_WALKING, scenario="random")

With Gymnasium's registry (importing this module registers the id; the ``"module:id"`` form imports it)::

    env = gymnasium.make("dogwalk_baselines.rl.single_agent:dogwalk_env/SingleAgent-v0", agent="auv")

For training, :class:`dogwalk_baselines.rl.vec_env.DogWalkVecEnv` runs N tanks of the batched engine
in one call and is what ``dogwalk train`` uses; this view is for Gymnasium tools that want one env.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

import dogwalk_env
from dogwalk_env.checks import check_flag
from dogwalk_env.dogwalk_v0 import check_action
from dogwalk_env.env import AGENTS, ENV_PARAMETERS, check_keywords
from dogwalk_policies.dog_walking import DOG_WALKING
from dogwalk_policies.learned import normalize_observation
from dogwalk_policies.spec import PolicySpec


class SingleAgentEnv(gym.Env):
    """``gymnasium.Env`` for one agent of :class:`dogwalk_env.DogWalkParallelEnv`.

    Args:
        agent: The learning agent, ``"auv"`` or ``"asv"``.
        partner: The other agent's policy (a :class:`PolicySpec`, e.g. ``DOG_WALKING``,
            ``dogwalk_baselines.ibvs.IBVS`` or ``dogwalk.registry.get(name)``); its controller for the
            other agent is used.
        normalize_observations: Scale every observation entry from its Box bounds to [-1, 1] (the
            bounds are finite: each reading saturates like its sensor), a fixed, stateless normalisation.
            The bounds are this env's own: position-like entries depend on its tank (the ASV's ``pose``
            on the length and width, its ``waypoint`` and ``target`` on the diagonal, the AUV's
            ``depth`` on the depth), so in a differently sized tank they read as fractions of that
            tank, not as the same metres; see "Observation bounds and other tanks" in
            ``help(dogwalk_env.parallel_env)``.
        **env_kwargs: Arguments of :func:`dogwalk_env.parallel_env` (scenario, control, sensor_noise, ...).

    A rejected action (the env's ValueError: not numeric, wrong shape, not finite) changes nothing: it
    is checked before the scripted partner acts, so the partner's state is as if it had never come.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        agent: str = "auv",
        partner: PolicySpec = DOG_WALKING,
        normalize_observations: bool = True,
        **env_kwargs: Any,
    ) -> None:
        if agent not in AGENTS:
            raise ValueError(f"agent must be one of {list(AGENTS)}, got {agent!r}")
        check_keywords("SingleAgentEnv", env_kwargs, ("agent", "partner", "normalize_observations", *ENV_PARAMETERS))
        if not isinstance(partner, PolicySpec):
            raise TypeError(f"partner must be a PolicySpec (e.g. dogwalk.registry.get('ibvs')), got {partner!r}")
        check_flag("normalize_observations", normalize_observations)
        self.agent = agent
        self.partner_agent = AGENTS[1 - AGENTS.index(agent)]
        self.par_env = dogwalk_env.parallel_env(**env_kwargs)
        self.render_mode = self.par_env.render_mode
        self.metadata = dict(type(self).metadata, render_fps=self.par_env.metadata["render_fps"])
        self.partner_name = partner.name
        self.partner = partner.make(self.par_env).controllers[self.partner_agent]
        self.normalize_observations = bool(normalize_observations)
        raw = self.par_env.observation_space(agent)
        self._lo = raw.low.astype(np.float64)
        self._span = (raw.high - raw.low).astype(np.float64)
        if self.normalize_observations:
            self.observation_space = gym.spaces.Box(-1.0, 1.0, raw.shape, dtype=np.float32)
        else:
            self.observation_space = raw
        self.action_space = self.par_env.action_space(agent)
        self._partner_obs: np.ndarray | None = None

    def _obs(self, raw: np.ndarray) -> np.ndarray:
        if not self.normalize_observations:
            return raw
        return normalize_observation(raw, self._lo, self._span)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs, infos = self.par_env.reset(seed=seed, options=options)
        # Unseeded resets draw the partner's seed from the env's generator, so a random partner stays
        # reproducible over a run seeded once (Gymnasium's convention; SB3's auto-resets pass no seed).
        self.partner.reset(seed if seed is not None else int(self.np_random.integers(2**63)))
        self._partner_obs = obs[self.partner_agent]
        return self._obs(obs[self.agent]), infos[self.agent]

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._partner_obs is None:
            raise RuntimeError("step() called before reset(); call reset() first")
        if not self.par_env.agents:
            raise RuntimeError("the episode has ended; call reset() to start a new one")
        check_action(self.par_env, self.agent, action)  # before the partner acts: a rejection changes nothing
        actions = {self.agent: action, self.partner_agent: self.partner.act(self._partner_obs)}
        obs, rewards, terms, truncs, infos = self.par_env.step(actions)
        self._partner_obs = obs[self.partner_agent]
        info = dict(infos[self.agent])
        info["partner_record"] = self.partner.record
        return self._obs(obs[self.agent]), float(rewards[self.agent]), bool(terms[self.agent]), bool(truncs[self.agent]), info

    def observation(self, raw: np.ndarray) -> np.ndarray:
        """Map a raw observation of the learning agent to what the learner sees."""
        return self._obs(raw)

    def render(self) -> np.ndarray | None:
        return self.par_env.render()

    def close(self) -> None:
        self.par_env.close()


#: The Gymnasium id of :class:`SingleAgentEnv` (its keywords are the class's: ``agent``, ``partner``, ...).
ENV_ID = "dogwalk_env/SingleAgent-v0"


def register_envs() -> None:
    """Register :data:`ENV_ID` with Gymnasium (done when this module is imported; calling it again is a
    no-op). Gymnasium 1.x has no plugin entry points: an id from outside Gymnasium is registered by
    importing its module, e.g. through ``gymnasium.make("<module>:<id>")``."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=f"{__name__}:SingleAgentEnv")  # a string: the spec serialises


register_envs()
