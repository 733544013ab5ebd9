"""The one episode runner: equal to the single env step for step, independent of batching.

The oracle is tests/helpers.reference_episode, a plain loop over DogWalkParallelEnv with the single
form of the policy; the runner steps a batched env with the batched form (compiled, or one copy per
tank). Every comparison here is exact.
"""

from __future__ import annotations

import numpy as np
import pytest

from dogwalk import evaluation, registry
from dogwalk.families import random_tank
from dogwalk_env.scenarios import load
from dogwalk_policies.runner import TRACE_BUDGET, run_episodes, step_cap, tanks_per_batch
from tests.helpers import episode, reference_episode

PAPER = ("case1", "case2", "case3", "obscured_tank")


def _assert_equal_to_reference(result, ref) -> None:  # noqa: ANN001 -- EpisodeResult, dict
    assert result.outcome == ref["outcome"]
    assert result.reward == ref["reward"]
    np.testing.assert_array_equal(result.times, ref["times"])
    for a in ("asv", "auv"):
        np.testing.assert_array_equal((result.asv_poses, result.auv_poses)[a == "auv"], ref["xyz"][a])
        if result.observations:
            np.testing.assert_array_equal(result.observations[a], ref["observations"][a])
    np.testing.assert_array_equal(result.tag_in_safe["asv"], ref["seen"])
    assert result.levels_used == ref["levels"]


@pytest.mark.parametrize("noise", [False, True])
@pytest.mark.parametrize("name", ["dog_walking", "ibvs", "random"])
def test_runner_equals_the_single_env(name: str, noise: bool) -> None:
    """Several episodes in one batch, each equal to its own single-env episode (tank k seeded S + k)."""
    scenarios = [load("case3"), random_tank(2, 0), random_tank(2, 1).replace(time_limit=20.0)]
    seeds = [5, 6, 7]
    results = run_episodes(registry.get(name), scenarios, seeds, sensor_noise=noise, keep_trace=[True, False, True])
    for sc, seed, res in zip(scenarios, seeds, results):
        _assert_equal_to_reference(res, reference_episode(name, sc, seed, noise))
    assert results[1].observations == {} and results[0].observations["auv"].shape[0] == len(results[0].times)
    assert len(results[0].records["asv"]) == len(results[0].times) - 1  # one record per action


def test_records_do_not_depend_on_the_batch() -> None:
    """An episode's record is the same alone, in a batch, or split over batches of two."""
    tanks = [random_tank(4, i) for i in range(5)]
    seeds = list(range(10, 15))
    spec = registry.get("dog_walking")
    together = [r.summary() for r in run_episodes(spec, tanks, seeds, sensor_noise=True)]
    pairs = [r.summary() for r in run_episodes(spec, tanks, seeds, sensor_noise=True, batch_size=2)]
    alone = [episode("dog_walking", t, s, noise=True, keep_trace=False).summary() for t, s in zip(tanks, seeds)]
    assert together == pairs == alone
    assert len({r["outcome"] for r in together} | {r["asv_path_m"] for r in together}) > 2  # varied episodes


def test_step_cap_ends_an_episode_at_its_time_limit() -> None:
    sc = load("empty").replace(time_limit=2.0)
    assert step_cap(2.0, 0.1) == 21
    res = episode("random", sc, seed=0)  # random actions rarely end a 2 s episode early; either way capped
    assert len(res.times) - 1 <= step_cap(sc.time_limit, 0.1)
    if res.outcome == "timeout":
        assert res.time_s == pytest.approx(2.0)


def test_bad_runner_requests() -> None:
    with pytest.raises(ValueError, match="one seed per scenario"):
        run_episodes(registry.get("random"), [load("case1")], [0, 1])
    with pytest.raises(ValueError, match="batch_size"):
        run_episodes(registry.get("random"), [load("case1")], [0], batch_size=0)


# --------------------------------------------------------------------------- evaluation on the runner
@pytest.mark.parametrize("scenarios, episodes, noise", [(["random"], 12, False), (["random"], 8, True),
                                                         (list(PAPER), 1, True)])
def test_evaluation_batched_equals_one_tank_per_env(scenarios: list[str], episodes: int, noise: bool) -> None:
    kwargs = dict(episodes=episodes, seed=5, noise=noise, progress=False)
    one = evaluation.evaluate(["dog_walking", "ibvs", "random"], scenarios, batch=False, **kwargs)
    many = evaluation.evaluate(["dog_walking", "ibvs", "random"], scenarios, batch=True, **kwargs)
    assert many.episodes == one.episodes and many.summary == one.summary
    assert len({r["outcome"] for r in one.episodes}) >= 2  # varied episodes, not one repeated result


def test_noise_changes_the_records() -> None:
    """The per-episode seeds reach the noise: noisy and noiseless records of the same tanks differ."""
    noisy = evaluation.evaluate(["dog_walking"], ["random"], episodes=4, seed=5, noise=True, progress=False)
    clean = evaluation.evaluate(["dog_walking"], ["random"], episodes=4, seed=5, noise=False, progress=False)
    assert [r["asv_path_m"] for r in noisy.episodes] != [r["asv_path_m"] for r in clean.episodes]


def test_kept_traces_match_their_records() -> None:
    ev = evaluation.evaluate(["dog_walking"], ["case1"], episodes=2, seed=0, keep_first_traces=True, progress=False)
    (idx, trace), = ev.traces.items()
    assert ev.specs[idx].episode == 0 and trace.outcome == ev.episodes[0]["outcome"]
    assert round(trace.time_s, 3) == ev.episodes[0]["time_s"]
    assert trace.summary()["levels_used"] == ev.episodes[0]["levels_used"]
    # The controllers' own records: dog walking pulls (Level 1) in case 1.
    assert 1 in {r.level for r in trace.records["auv"]}


def test_long_episodes_get_smaller_batches() -> None:
    """Trace memory per batch stays under TRACE_BUDGET whatever the time limit (no time_limit x episodes
    allocation up front)."""
    short, long = load("case1"), load("case1").replace(time_limit=3600.0)
    assert tanks_per_batch([short] * 2000, 1024, 0.1) == 1024
    n = tanks_per_batch([short, long], 1024, 0.1)
    assert 1 <= n < 1024 and n * (step_cap(3600.0, 0.1) + 1) * 80 <= TRACE_BUDGET


def test_a_collision_record_says_what_was_hit() -> None:
    """collision_with names what the robot hit, and the clearance to that thing is ~0 (no 'min clear
    1.2 m' beside a wall hit without saying so)."""
    tanks = [random_tank(0, i) for i in range(6)]
    results = run_episodes(registry.get("random"), tanks, list(range(6)))
    hits = [r.summary() for r in results if r.outcome == "collision"]
    assert hits  # random actions hit something in these tanks
    for rec in hits:
        (agent, what), = rec["collision_with"].items()
        assert agent in ("asv", "auv") and what in ("wall", "floor", "surface", "obstacle", "robot")
        if what == "wall":
            assert rec["min_wall_clearance_m"] <= 0.02
        if what == "obstacle":
            assert rec["min_clearance_m"] <= 0.02
    assert all(r.summary()["collision_with"] == {} for r in results if r.outcome != "collision")


def test_animation_frames_come_from_the_runner_and_equal_the_single_env() -> None:
    """dogwalk show's GIF frames are drawn from the runner's batched episode (no episode loop of their
    own) and equal, bit for bit, the single env's render() of the same episode."""
    import dogwalk_env
    from dogwalk.animation import render_frames

    sc = load("case3").replace(time_limit=6.0)
    spec = registry.get("dog_walking")
    frames = list(render_frames(spec, sc, seed=3, sensor_noise=True, frame_every_s=0.5))
    env = dogwalk_env.parallel_env(scenario=sc, sensor_noise=True, render_mode="rgb_array")
    pol = spec.make(env)
    obs, _ = env.reset(seed=3)
    pol.reset(3)
    expected = [env.render()]
    for step in range(1, step_cap(sc.time_limit, 0.1) + 1):  # the oracle: the single env's own loop
        obs, *_ = env.step(pol.act(obs))
        if not env.agents or step % 5 == 0:
            expected.append(env.render())
        if not env.agents:
            break
    assert len(frames) == len(expected) == 1 + 60 // 5
    for got, want in zip(frames, expected):
        np.testing.assert_array_equal(got, want)
    partial = render_frames(spec, sc, seed=3)
    next(partial)
    partial.close()  # a consumer that stops early ends the episode's thread
