"""The one episode runner: any policy on any scenarios, one episode per tank of a batched env.

Everything that runs episodes calls :func:`run_episodes` (``dogwalk evaluate``, ``dogwalk show``, the
evaluation of learned policies and training's held-out evaluation); there is one step cap
(:func:`step_cap`) and one record of an episode (:class:`EpisodeResult`). Episode k runs
``scenarios[k]`` with env and policy seed ``seeds[k]``: its tank is reset with ``default_rng(seeds[k])``,
exactly as ``DogWalkParallelEnv.reset(seed=seeds[k])``, and its policy copy with ``seeds[k]``, so an
episode's record does not depend on which other episodes share its batch (tested bit for bit against
the single env).

Ground truth (paths, clearances, whether a tag was in Omega_S) comes from ``infos`` and is used only
here, for analysis; the policies see observations alone. Levels and per-step records come from the
controllers themselves (``levels()`` / ``records(i)`` of the batched policy).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np

from dogwalk_env.batched import BatchedDogWalkEnv
from dogwalk_env.config import EnvConfig
from dogwalk_env.layout import COLLISION_NAMES
from dogwalk_env.scenarios import Scenario
from dogwalk_policies.base import ControllerRecord
from dogwalk_policies.spec import PolicySpec

#: Most tanks per batched env.
BATCH_MAX: Final[int] = 1024
#: Memory the per-step traces of one batch may take (bytes): long episodes get smaller batches, so a
#: large time limit cannot ask for time_limit x episodes of memory up front.
TRACE_BUDGET: Final[int] = 256 * 2**20
#: Bytes per tank and recorded step of the traces (time, clearance, 2 x 3 positions, 2 flags, slack).
_TRACE_BYTES: Final[int] = 8 * 8 + 2 + 14


@dataclass(kw_only=True)
class EpisodeResult:
    """Outcome and traces of one episode.

    Attributes:
        policy, scenario, seed, noise: What was run.
        outcome: "success", "collision", "formation_broken" or "timeout".
        time_s: Simulated time at the end (s).
        times: [T] time of each recorded step (s), starting with the reset at 0.
        asv_poses, auv_poses: [T, 3] true positions (tank frame, m) from infos.
        clearance: [T] AUV hull distance to the nearest obstacle it could hit (m; inf if none).
        tag_in_safe: {agent: [T] bool} whether the other robot's tag was in that camera's Omega_S.
        reward: Sum of the team reward.
        levels_used: Levels any controller was at (from the controllers' own ``levels()``).
        collision_with: {agent: what it hit} at the end ("none" unless the outcome is a collision).
        min_wall_clearance: Least hull distance of either robot to a tank wall over the episode (m).
        observations: {agent: [T, obs_dim]} what each controller saw (kept traces only, else empty).
        records: {agent: [ControllerRecord per action]} (kept traces only, else empty).
        fields: {agent: observation field map} (kept traces only).
        preset: The ``EnvConfig`` preset the episode ran in ("" where not known).
    """

    policy: str
    scenario: str
    seed: int
    noise: bool
    outcome: str
    time_s: float
    times: np.ndarray
    asv_poses: np.ndarray
    auv_poses: np.ndarray
    clearance: np.ndarray
    tag_in_safe: dict[str, np.ndarray]
    reward: float
    levels_used: list[int]
    collision_with: dict[str, str] = field(default_factory=dict)
    min_wall_clearance: float = float("inf")
    observations: dict[str, np.ndarray] = field(default_factory=dict)
    records: dict[str, list[ControllerRecord]] = field(default_factory=dict)
    fields: dict[str, dict[str, slice]] = field(default_factory=dict)
    preset: str = ""

    @property
    def success(self) -> bool:
        return self.outcome == "success"

    @staticmethod
    def _path_length(xyz: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(xyz[:, :3], axis=0), axis=1).sum())

    @property
    def asv_path_m(self) -> float:
        return self._path_length(self.asv_poses)

    @property
    def auv_path_m(self) -> float:
        return self._path_length(self.auv_poses)

    @property
    def min_clearance_m(self) -> float:
        return float(np.min(self.clearance)) if len(self.clearance) else float("inf")

    def time_outside_safe_s(self, agent: str = "asv") -> float:
        """Time the other robot's tag spent outside Omega_S in ``agent``'s camera (s)."""
        dt = float(np.median(np.diff(self.times))) if len(self.times) > 1 else 0.0
        return float(np.sum(~self.tag_in_safe[agent][1:]) * dt)

    def summary(self) -> dict[str, Any]:
        """A JSON-ready record of the episode (the ``dogwalk evaluate --json`` schema's measured keys)."""
        return {
            "policy": self.policy,
            "scenario": self.scenario,
            "seed": self.seed,
            "noise": self.noise,
            "outcome": self.outcome,
            "success": self.success,
            "time_s": round(self.time_s, 3),
            "asv_path_m": round(self.asv_path_m, 3),
            "auv_path_m": round(self.auv_path_m, 3),
            "min_clearance_m": None if not np.isfinite(self.min_clearance_m) else round(self.min_clearance_m, 3),
            "levels_used": self.levels_used,
            "time_outside_safe_s": round(self.time_outside_safe_s("asv"), 3),
            "reward": round(self.reward, 3),
            "auv_time_outside_safe_s": round(self.time_outside_safe_s("auv"), 3),
            # What a collision was with: min_clearance_m is to obstacles only, so a wall hit shows here.
            "collision_with": {a: hit for a, hit in self.collision_with.items() if hit != "none"},
            "min_wall_clearance_m": (None if not np.isfinite(self.min_wall_clearance)
                                     else round(self.min_wall_clearance, 3)),
        }


class EpisodesInterrupted(Exception):
    """``cancel()`` returned True: ``done`` holds the results of the episodes that had ended, by index."""

    def __init__(self, done: dict[int, EpisodeResult]) -> None:
        super().__init__(f"interrupted after {len(done)} episode(s)")
        self.done = done


def step_cap(time_limit: float, dt: float) -> int:
    """Most actions an episode takes: its time limit in control steps, plus one (the env truncates at
    the limit; the extra step only guards the loop)."""
    return int(math.ceil(time_limit / dt)) + 1


#: Called after the reset and after every step with (env, policy, step index, that step's infos: the
#: reset's, then each step's ``final_info`` rows); e.g. to draw frames.
Observer = Callable[[BatchedDogWalkEnv, Any, int, Mapping[str, Any]], None]


def tanks_per_batch(scenarios: Sequence[Scenario], batch_size: int, dt: float) -> int:
    """Tanks per batched env: ``batch_size``, fewer where the longest episode's traces would pass
    ``TRACE_BUDGET`` (at least one)."""
    rows = max(step_cap(sc.time_limit, dt) for sc in scenarios) + 1
    return max(1, min(int(batch_size), TRACE_BUDGET // (rows * _TRACE_BYTES)))


def run_episodes(
    policy: PolicySpec,
    scenarios: Sequence[Scenario],
    seeds: Sequence[int],
    *,
    sensor_noise: bool = False,
    keep_trace: Sequence[bool] | None = None,
    on_done: Callable[[int], None] | None = None,
    batch_size: int = BATCH_MAX,
    observer: Observer | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> list[EpisodeResult]:
    """Run episode k = (``scenarios[k]``, ``seeds[k]``) of ``policy`` for every k; results in that order.

    Args:
        policy: The policy in both forms; its batched form acts in every tank.
        scenarios, seeds: One per episode (the same length).
        sensor_noise: Sensor noise on.
        keep_trace: Per episode, keep the observations and the controllers' per-step records (plots).
        on_done: Called with the number of episodes that ended at each step (progress bars).
        batch_size: Most tanks stepped together (fewer for long episodes, see ``TRACE_BUDGET``); results
            do not depend on it.
        observer: See :data:`Observer` (called for every batch).
        env_kwargs: Further :class:`~dogwalk_env.batched.BatchedDogWalkEnv` arguments (control, overrides).
        cancel: Polled between steps; when it returns True the run stops and raises
            :class:`EpisodesInterrupted` with the episodes that had ended (e.g. on Ctrl-C).

    Raises:
        EpisodesInterrupted: ``cancel()`` returned True.
    """
    if len(scenarios) != len(seeds):
        raise ValueError(f"need one seed per scenario, got {len(seeds)} seeds for {len(scenarios)} scenarios")
    if isinstance(batch_size, bool) or not isinstance(batch_size, (int, np.integer)) or batch_size < 1:
        raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
    keep = list(keep_trace) if keep_trace is not None else [False] * len(scenarios)
    if not scenarios:
        return []
    size = tanks_per_batch(scenarios, int(batch_size), float((env_kwargs or {}).get("dt", EnvConfig().dt)))
    results: list[EpisodeResult] = []
    for start in range(0, len(scenarios), size):
        stop = start + size
        try:
            results += _run_batch(policy, list(scenarios[start:stop]), [int(s) for s in seeds[start:stop]],
                                  bool(sensor_noise), keep[start:stop], on_done, observer, dict(env_kwargs or {}),
                                  cancel)
        except EpisodesInterrupted as stop_early:
            done = dict(enumerate(results))
            done.update({start + k: r for k, r in stop_early.done.items()})
            raise EpisodesInterrupted(done) from None
    return results


def _run_batch(spec: PolicySpec, scenarios: list[Scenario], seeds: list[int], noise: bool, keep: list[bool],
               on_done: Callable[[int], None] | None, observer: Observer | None,
               env_kwargs: dict[str, Any], cancel: Callable[[], bool] | None) -> list[EpisodeResult]:
    """One batched env of ``len(scenarios)`` tanks, one episode each (finished tanks are frozen)."""
    n = len(scenarios)
    if n == 0:
        return []
    env = BatchedDogWalkEnv(n, scenario=scenarios, sensor_noise=noise, auto_reset=False, **env_kwargs)
    policy = spec.make_batched(env, n)
    obs, infos = env.reset(seeds=seeds)
    policy.reset(seeds=seeds)
    agents = env.possible_agents
    caps = np.array([step_cap(sc.time_limit, env.config.dt) for sc in scenarios])
    rows = int(caps.max()) + 1
    times = np.zeros((rows, n))
    xyz = {a: np.zeros((rows, n, 3)) for a in agents}
    clearance = np.zeros((rows, n))
    seen = {a: np.zeros((rows, n), dtype=bool) for a in agents}
    kept = [k for k in range(n) if keep[k]]
    trace_obs: dict[int, dict[str, list[np.ndarray]]] = {k: {a: [obs[a][k].copy()] for a in agents} for k in kept}
    trace_rec: dict[int, dict[str, list[ControllerRecord]]] = {k: {a: [] for a in agents} for k in kept}

    wall = np.full(n, np.inf)

    def store(t: int, info: Mapping[str, Any]) -> None:
        times[t] = info["time"]
        clearance[t] = info["clearance"]["auv"]
        np.minimum(wall, np.minimum(info["wall_clearance"]["asv"], info["wall_clearance"]["auv"]), out=wall)
        for a in agents:
            xyz[a][t] = info["true_pose"][a][:, :3]
            seen[a][t] = info["tag_in_safe_area"][a]

    store(0, infos)
    if observer is not None:
        observer(env, policy, 0, infos)
    active = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)  # actions taken in each tank's episode
    outcome = np.full(n, -1, dtype=np.int64)  # -1: capped (reported as "timeout")
    levels = np.zeros(n, dtype=np.int64)  # bit l set: some controller was at level l
    collided = {a: np.zeros(n, dtype=np.int64) for a in agents}
    total = np.zeros(n)
    interrupted = False
    for t in range(int(caps.max())):
        if cancel is not None and cancel():
            interrupted = True
            break
        actions = policy.act(obs)
        for lv in policy.levels().values():
            levels[active] |= np.left_shift(1, lv[active])
        for k in kept:
            if active[k]:
                for a, rec in policy.records(k).items():
                    trace_rec[k][a].append(rec)
        obs, rewards, _, _, infos = env.step(actions)
        final = infos["final_info"]  # this step's infos in every tank (frozen ones repeat their last)
        total[active] += rewards["asv"][active]
        steps[active] += 1
        store(t + 1, final)
        for k in kept:
            if active[k]:
                for a in agents:
                    trace_obs[k][a].append(obs[a][k].copy())
        ended = active & infos["_final_obs"]
        outcome[ended] = final["outcome"][ended]
        for a in agents:
            collided[a][ended] = final["collision_with"][a][ended]
        if observer is not None:
            observer(env, policy, t + 1, final)
        done = ended | (active & (steps >= caps))
        active &= ~done
        if on_done is not None and done.any():
            on_done(int(done.sum()))
        if not active.any():
            break
    names = BatchedDogWalkEnv.outcome_names(outcome)
    hit_names = collision_names()
    results = []
    for k in range(n):
        if interrupted and active[k]:
            continue
        m = int(steps[k]) + 1
        results.append(EpisodeResult(
            policy=policy.name, scenario=scenarios[k].name, seed=seeds[k], noise=noise, preset=env.config.preset,
            outcome=names[k] if names[k] is not None else "timeout", time_s=float(times[m - 1, k]),
            times=times[:m, k].copy(), asv_poses=xyz["asv"][:m, k].copy(), auv_poses=xyz["auv"][:m, k].copy(),
            clearance=clearance[:m, k].copy(), tag_in_safe={a: seen[a][:m, k].copy() for a in agents},
            reward=float(total[k]), levels_used=[lvl for lvl in range(3) if levels[k] >> lvl & 1],
            collision_with={a: hit_names[int(collided[a][k])] for a in agents}, min_wall_clearance=float(wall[k]),
            observations={a: np.array(v) for a, v in trace_obs[k].items()} if k in trace_obs else {},
            records=trace_rec.get(k, {}),
            fields={a: dict(env.observation_fields(a)) for a in agents} if k in trace_obs else {},
        ))
    env.close()
    if interrupted:
        finished = [k for k in range(n) if not active[k]]
        raise EpisodesInterrupted(dict(zip(finished, results)))
    return results


def collision_names() -> tuple[str, ...]:
    """What ``infos["collision_with"]`` codes mean (index -> name)."""
    return tuple(COLLISION_NAMES)


def run_episode(policy: PolicySpec, scenario: Scenario, seed: int = 0, *, sensor_noise: bool = False,
                keep_trace: bool = True, **kwargs: Any) -> EpisodeResult:
    """One episode (a batch of one), with its trace kept by default."""
    return run_episodes(policy, [scenario], [seed], sensor_noise=sensor_noise, keep_trace=[keep_trace], **kwargs)[0]
