"""An RLlib env runner that steps N tanks of the batched engine per call and writes RLlib episodes.

RLlib's ``MultiAgentEnvRunner`` keeps one ``MultiAgentEpisode`` per sub-env and, every step and for
every sub-env, runs its connector pipelines, adds the step to the episode and logs five metrics; that
per-tank Python work, not the simulator, bounds it at a few hundred env steps/s here
(``benchmarks/bench_rllib.py``). :class:`BatchedEnvRunner` is that runner (its RLModule, weights sync,
state, checkpoints and metrics) with its sampling loop replaced: one forward pass per robot's module
on the ``[N, obs_dim]`` batch, one compiled engine step for all tanks, step data kept as arrays, and
at the end of ``sample()`` one ``MultiAgentEpisode`` chunk per tank and per episode, built from the
arrays with RLlib's public constructor (ids, ``env_t_started`` and ``agent_t_started`` continue across
calls as ``MultiAgentEpisode.cut()`` does). PPO's learner reads these episodes as it reads the stock
runner's.

Select it with ``config.env_runners(env_runner_cls=BatchedEnvRunner, num_envs_per_env_runner=N)``;
``config.env_config`` holds :class:`~dogwalk_baselines.rllib.env.BatchedDogWalkVectorEnv`'s keywords.
Agents map to modules of the same name (``asv``, ``auv``).

Exploration: the module's ``forward_exploration``, actions drawn from its exploration distribution
(stored raw, as RLlib stores them; the env clips to the Box), with their log-probabilities and
distribution inputs for PPO's loss. Metrics: RLlib's step and episode counters and episode
length/return, where the return is the team reward counted once (the stock runner sums both robots'
copies of it), per-module returns, and ``dogwalk/success`` (1 per episode that reached the target).
"""

from __future__ import annotations

import math
import time
import uuid
from collections.abc import Mapping
from typing import Any

import numba
import numpy as np
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.env import INPUT_ENV_SINGLE_SPACES, INPUT_ENV_SPACES
from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner
from ray.rllib.env.multi_agent_episode import MultiAgentEpisode
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from ray.rllib.env.utils.infinite_lookback_buffer import InfiniteLookbackBuffer
from ray.rllib.utils.metrics import (
    EPISODE_DURATION_SEC_MEAN,
    EPISODE_LEN_MAX,
    EPISODE_LEN_MEAN,
    EPISODE_LEN_MIN,
    EPISODE_MODULE_RETURN_MEAN,
    EPISODE_RETURN_MAX,
    EPISODE_RETURN_MEAN,
    EPISODE_RETURN_MIN,
    NUM_AGENT_STEPS_SAMPLED,
    NUM_AGENT_STEPS_SAMPLED_LIFETIME,
    NUM_ENV_STEPS_SAMPLED,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    NUM_EPISODES,
    NUM_EPISODES_LIFETIME,
    NUM_MODULE_STEPS_SAMPLED,
    NUM_MODULE_STEPS_SAMPLED_LIFETIME,
    WEIGHTS_SEQ_NO,
)

from dogwalk_baselines.rllib.env import BatchedDogWalkVectorEnv
from dogwalk_env.batched import BatchedDogWalkEnv
from dogwalk_env.env import AGENTS

#: Metric keys of the training episodes' outcomes (means over the smoothing window).
SUCCESS_KEY = "dogwalk/success"
_SUCCESS = BatchedDogWalkEnv.OUTCOMES.index("success")


class BatchedEnvRunner(MultiAgentEnvRunner):
    """``MultiAgentEnvRunner`` over :class:`~dogwalk_baselines.rllib.env.BatchedDogWalkVectorEnv`
    (see the module docstring). ``sample(num_timesteps=T)`` steps every tank ``ceil(T / N)`` times;
    ``sample(num_episodes=K)`` resets and returns the first K episodes to finish."""

    def __init__(self, config: Any, **kwargs: Any) -> None:
        self._track: dict[str, Any] = {}
        super().__init__(config=config, **kwargs)
        if self.worker_index:  # a remote actor: its share of the cores for torch and the engine's threads
            torch.set_num_threads(1)
            numba.set_num_threads(max(1, min(numba.config.NUMBA_NUM_THREADS, int(self.config.num_cpus_per_env_runner))))

    # ------------------------------------------------------------------------------ env, spaces
    def make_env(self) -> None:
        if self.env is not None:
            self.env.close()
        self.env = BatchedDogWalkVectorEnv(self.config.num_envs_per_env_runner, seed=self._seed,
                                           **dict(self.config.env_config))
        self.num_envs = self.env.num_envs
        self._needs_initial_reset = True

    def get_spaces(self) -> dict[str, Any]:
        env = self.env
        if env is None:  # a local runner without an env (remote runners sample): spaces from a 1-tank proto
            env = BatchedDogWalkVectorEnv(1, **dict(self.config.env_config))
        spaces = (env.single_observation_space, env.single_action_space)
        return {INPUT_ENV_SPACES: spaces, INPUT_ENV_SINGLE_SPACES: spaces,
                **{a: (env.single_observation_spaces[a], env.single_action_spaces[a]) for a in AGENTS}}

    def make_module(self) -> None:
        super().make_module()
        if self.module is not None:  # never trained here; forward_exploration() then skips its train() toggle
            self.module.foreach_module(lambda mid, mod: mod.eval())

    def get_metrics(self) -> dict[str, Any]:
        # Episodes are logged as they finish (in _sample); nothing is kept for later.
        return self.metrics.reduce()

    # ------------------------------------------------------------------------------- sampling
    def _new_ids(self, i: int) -> None:
        t = self._track
        t["ids"][i] = uuid.uuid4().hex
        t["agent_ids"][i] = {a: uuid.uuid4().hex for a in AGENTS}
        t["env_t"][i] = 0
        t["ret"][i] = 0.0
        t["len"][i] = 0
        t["start"][i] = time.perf_counter()

    def _reset_all(self) -> None:
        assert self.env is not None
        obs = self.env.reset(seed=self._seed if self._needs_initial_reset else None)
        n = self.num_envs
        self._track = {"obs": obs, "ids": [""] * n, "agent_ids": [{}] * n, "env_t": np.zeros(n, dtype=np.int64),
                       "ret": np.zeros(n), "len": np.zeros(n, dtype=np.int64), "start": np.zeros(n)}
        for i in range(n):
            self._new_ids(i)
        self._needs_initial_reset = False

    def _act(self, obs: Mapping[str, Any], explore: bool, random_actions: bool) -> dict[str, dict[str, np.ndarray]]:
        """Per agent: the env actions and the columns stored with them (raw actions, logp, dist inputs)."""
        out: dict[str, dict[str, np.ndarray]] = {}
        for a in AGENTS:
            own = obs[a]["obs"] if isinstance(obs[a], dict) else obs[a]
            if random_actions:
                space = self.env.single_action_spaces[a]
                act = np.random.uniform(space.low, space.high, (self.num_envs, *space.shape)).astype(np.float32)
                out[a] = {Columns.ACTIONS: act}
                continue
            module = self.module[a]
            # The actor gets the own observation only: a module reading the global state fails here.
            batch = {Columns.OBS: {"obs": torch.from_numpy(own)} if isinstance(obs[a], dict) else torch.from_numpy(own)}
            with torch.no_grad():
                if explore:
                    inputs = module.forward_exploration(batch)[Columns.ACTION_DIST_INPUTS]
                    dist = module.get_exploration_action_dist_cls().from_logits(inputs)
                    act_t = dist.sample()
                    cols = {Columns.ACTION_LOGP: dist.logp(act_t).numpy(), Columns.ACTION_DIST_INPUTS: inputs.numpy()}
                else:
                    inputs = module.forward_inference(batch)[Columns.ACTION_DIST_INPUTS]
                    act_t = module.get_inference_action_dist_cls().from_logits(inputs).to_deterministic().sample()
                    cols = {}
            out[a] = {Columns.ACTIONS: act_t.numpy().astype(np.float32), **cols}
        return out

    def _sample(self, *, num_timesteps: int | None = None, num_episodes: int | None = None, explore: bool,
                random_actions: bool = False, force_reset: bool = False) -> list[MultiAgentEpisode]:
        if force_reset or num_episodes is not None or self._needs_initial_reset or not self._track:
            self._reset_all()
        n = self.num_envs
        steps = math.ceil(num_timesteps / n) if num_timesteps is not None else None
        obs_buf, cols_buf, rew_buf, term_buf, trunc_buf, finals = [self._track["obs"]], [], [], [], [], []
        finished = 0
        t = 0
        while (t < steps) if steps is not None else (finished < (num_episodes or 0)):
            cols = self._act(obs_buf[-1], explore, random_actions)
            actions = {a: np.clip(cols[a][Columns.ACTIONS], -1.0, 1.0) for a in AGENTS}
            with self.metrics.log_time("env_step_timer"):
                obs, rew, term, trunc, final = self.env.step(actions)
            obs_buf.append(obs)
            cols_buf.append(cols)
            rew_buf.append(rew)
            term_buf.append(term)
            trunc_buf.append(trunc)
            finals.append(final)
            finished += int(final["done"].sum())
            t += 1
        self._track["obs"] = obs_buf[-1]
        episodes = self._episodes(obs_buf, cols_buf, np.stack(rew_buf) if rew_buf else np.zeros((0, n)),
                                  term_buf, trunc_buf, finals, keep_ongoing=num_episodes is None)
        if num_episodes is not None:
            self._needs_initial_reset = True
            episodes = episodes[:num_episodes]
        self._log_steps(t * n)
        return episodes

    # ------------------------------------------------------------------------------- episodes
    def _episodes(self, obs_buf: list, cols_buf: list, rew: np.ndarray, term_buf: list, trunc_buf: list,
                  finals: list, keep_ongoing: bool) -> list[MultiAgentEpisode]:
        """Cut the T steps of N tanks into RLlib episodes (finished ones first, then ongoing chunks)."""
        T, n = len(cols_buf), self.num_envs
        if T == 0:
            return []
        term, trunc = np.stack(term_buf), np.stack(trunc_buf)
        done = np.stack([f["done"] for f in finals])
        stacked = {a: _stack([o[a] for o in obs_buf]) for a in AGENTS}  # [T+1, N, ...] per agent
        cols = {a: {k: np.stack([c[a][k] for c in cols_buf]) for k in cols_buf[0][a]} for a in AGENTS}
        ended: list[MultiAgentEpisode] = []
        ongoing: list[MultiAgentEpisode] = []
        tr = self._track
        for i in range(n):
            t0 = 0
            for e in np.flatnonzero(done[:, i]):
                e = int(e)
                last = {a: _row(finals[e]["obs"][a], i) for a in AGENTS}
                ended.append(self._episode(i, t0, e + 1, stacked, cols, rew, last, bool(term[e, i]), bool(trunc[e, i])))
                self._log_episode(i, rew[t0 : e + 1, i], int(finals[e]["outcome"][i]))
                self._new_ids(i)
                t0 = e + 1
            if t0 < T:
                tr["ret"][i] += float(rew[t0:T, i].sum())
                tr["len"][i] += T - t0
                if keep_ongoing:
                    ongoing.append(self._episode(i, t0, T, stacked, cols, rew, None, False, False))
                tr["env_t"][i] += T - t0
        return ended + ongoing

    def _episode(self, i: int, t0: int, t1: int, stacked: dict, cols: dict, rew: np.ndarray,
                 last: dict | None, terminated: bool, truncated: bool) -> MultiAgentEpisode:
        """Tank i's steps t0..t1-1 as a numpy'd MultiAgentEpisode chunk (``last``: the final observation of
        an episode that ended at t1-1; else the observation after step t1-1).

        RLlib's constructor takes the data as one dict per step and agent and re-sorts it in Python; that
        is most of a sample's time at these rates. So the chunk is made by the constructor from its first
        observation only, and each robot's ``SingleAgentEpisode`` from the arrays (RLlib's
        ``InfiniteLookbackBuffer``s, numpy'd as ``to_numpy()`` makes them), with the env-to-agent step map
        of agents that act every step. ``tests/baselines/test_rllib.py`` checks the result equals the constructor's,
        state for state."""
        tr = self._track
        env_t, length = int(tr["env_t"][i]), t1 - t0
        episode = MultiAgentEpisode(
            id_=tr["ids"][i], observations=[{a: _row(stacked[a], t0, i) for a in AGENTS}],
            observation_space=self.env.single_observation_spaces, action_space=self.env.single_action_spaces,
            env_t_started=env_t, agent_t_started={a: env_t for a in AGENTS}, len_lookback_buffer=0,
            agent_episode_ids=dict(tr["agent_ids"][i]), agent_module_ids={a: a for a in AGENTS},
            agent_to_module_mapping_fn=self.config.policy_mapping_fn)
        seq = np.full(length, self._weights_seq_no, dtype=np.int64)
        rewards = rew[t0:t1, i].astype(np.float64)
        for a in AGENTS:
            final = last[a] if last is not None else _row(stacked[a], t1, i)
            observations = _concat(_row(stacked[a], slice(t0, t1), i), final)
            extra = {k: InfiniteLookbackBuffer(np.ascontiguousarray(v[t0:t1, i]))
                     for k, v in cols[a].items() if k != Columns.ACTIONS}
            extra[WEIGHTS_SEQ_NO] = InfiniteLookbackBuffer(seq)
            sa = episode.agent_episodes[a]
            episode.agent_episodes[a] = SingleAgentEpisode(
                id_=sa.id_, agent_id=a, module_id=sa.module_id, multi_agent_episode_id=episode.id_,
                observations=InfiniteLookbackBuffer(observations),
                observation_space=self.env.single_observation_spaces[a],
                infos=InfiniteLookbackBuffer([{} for _ in range(length + 1)]),
                actions=InfiniteLookbackBuffer(np.ascontiguousarray(cols[a][Columns.ACTIONS][t0:t1, i])),
                action_space=self.env.single_action_spaces[a],
                rewards=InfiniteLookbackBuffer(rewards.copy(), space=sa.rewards.space),
                extra_model_outputs=extra, terminated=terminated, truncated=truncated, t_started=env_t,
                len_lookback_buffer=0)
            episode.env_t_to_agent_t[a] = InfiniteLookbackBuffer(list(range(env_t, env_t + length + 1)), lookback=0)
        episode.env_t = env_t + length
        episode.is_terminated, episode.is_truncated = terminated, truncated
        episode.validate()
        return episode

    def _episode_by_constructor(self, i: int, t0: int, t1: int, stacked: dict, cols: dict, rew: np.ndarray,
                                last: dict | None, terminated: bool, truncated: bool) -> MultiAgentEpisode:
        """The same chunk as :meth:`_episode`, by RLlib's constructor from per-step dicts (the reference the
        tests compare with)."""
        tr = self._track
        observations = [{a: _row(stacked[a], k, i) for a in AGENTS} for k in range(t0, t1)]
        observations.append(last if last is not None else {a: _row(stacked[a], t1, i) for a in AGENTS})
        actions = [{a: cols[a][Columns.ACTIONS][k, i] for a in AGENTS} for k in range(t0, t1)]
        rewards = [{a: float(rew[k, i]) for a in AGENTS} for k in range(t0, t1)]
        seq = self._weights_seq_no
        extra = [{a: {**{c: v[k, i] for c, v in cols[a].items() if c != Columns.ACTIONS}, WEIGHTS_SEQ_NO: seq}
                  for a in AGENTS} for k in range(t0, t1)]
        env_t = int(tr["env_t"][i])
        episode = MultiAgentEpisode(
            id_=tr["ids"][i], observations=observations, actions=actions, rewards=rewards, extra_model_outputs=extra,
            terminateds={**{a: terminated for a in AGENTS}, "__all__": terminated},
            truncateds={**{a: truncated for a in AGENTS}, "__all__": truncated},
            observation_space=self.env.single_observation_spaces, action_space=self.env.single_action_spaces,
            env_t_started=env_t, agent_t_started={a: env_t for a in AGENTS}, len_lookback_buffer=0,
            agent_episode_ids=dict(tr["agent_ids"][i]), agent_module_ids={a: a for a in AGENTS},
            agent_to_module_mapping_fn=self.config.policy_mapping_fn)
        return episode.to_numpy()

    # -------------------------------------------------------------------------------- metrics
    def _log_steps(self, steps: int) -> None:
        if steps <= 0:
            return
        m = self.metrics
        m.log_value(NUM_ENV_STEPS_SAMPLED, steps, reduce="sum")
        m.log_value(NUM_ENV_STEPS_SAMPLED_LIFETIME, steps, reduce="lifetime_sum", with_throughput=True)
        for a in AGENTS:
            m.log_value((NUM_AGENT_STEPS_SAMPLED, a), steps, reduce="sum")
            m.log_value((NUM_AGENT_STEPS_SAMPLED_LIFETIME, a), steps, reduce="lifetime_sum")
            m.log_value((NUM_MODULE_STEPS_SAMPLED, a), steps, reduce="sum")
            m.log_value((NUM_MODULE_STEPS_SAMPLED_LIFETIME, a), steps, reduce="lifetime_sum")
        self._log_env_steps(metric=self._metrics_num_env_steps_sampled, num_steps=steps)

    def _log_episode(self, i: int, rewards: np.ndarray, outcome: int) -> None:
        """One finished episode of tank i (its earlier chunks are in the tracker)."""
        tr = self._track
        length = int(tr["len"][i]) + len(rewards)
        ret = float(tr["ret"][i] + rewards.sum())
        win = max(1, math.ceil(self.config.metrics_num_episodes_for_smoothing / (self.config.num_env_runners or 1)))
        m = self.metrics
        m.log_value(NUM_EPISODES, 1, reduce="sum")
        m.log_value(NUM_EPISODES_LIFETIME, 1, reduce="lifetime_sum")
        m.log_dict({EPISODE_LEN_MEAN: length, EPISODE_RETURN_MEAN: ret, SUCCESS_KEY: float(outcome == _SUCCESS),
                    EPISODE_DURATION_SEC_MEAN: time.perf_counter() - float(tr["start"][i]),
                    EPISODE_MODULE_RETURN_MEAN: {a: ret for a in AGENTS}}, window=win)
        m.log_dict({EPISODE_LEN_MIN: length, EPISODE_RETURN_MIN: ret}, reduce="min", window=win)
        m.log_dict({EPISODE_LEN_MAX: length, EPISODE_RETURN_MAX: ret}, reduce="max", window=win)


def _stack(items: list) -> Any:
    """Stack per-step observations (arrays, or dicts of arrays) along a new first axis."""
    if isinstance(items[0], dict):
        return {k: np.stack([x[k] for x in items]) for k in items[0]}
    return np.stack(items)


def _row(data: Any, *index: Any) -> Any:
    """``data[index]`` of an array or of each array of a dict."""
    if isinstance(data, dict):
        return {k: v[index] for k, v in data.items()}
    return data[index]


def _concat(rows: Any, last: Any) -> Any:
    """``rows [L, ...]`` with ``last [...]`` appended (arrays, or dicts of arrays)."""
    if isinstance(rows, dict):
        return {k: np.concatenate([rows[k], last[k][None]]) for k in rows}
    return np.concatenate([rows, last[None]])
