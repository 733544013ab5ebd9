"""The batched env: same trajectories as the single env, auto-reset, seeding, action checks, SB3 VecEnv."""

from __future__ import annotations

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env.layout import REWARD_TERMS
from dogwalk_env.batched import BatchedDogWalkEnv
from dogwalk_env.scenarios import load, random_scenario
from dogwalk_env.sensors import lidar_nearest_wall, lidar_wall_distance
from tests.helpers import compare_batched_with_single

MAX_STEPS = 400  # step cap for every loop in this file
AGENTS = ("asv", "auv")


def _random_actions(env: BatchedDogWalkEnv, rng: np.random.Generator, scale: float) -> dict[str, np.ndarray]:
    return {a: scale * rng.uniform(-1, 1, (env.n_envs, env.action_space(a).shape[0])) for a in AGENTS}


@pytest.mark.parametrize("noise", [False, True])
def test_batched_equals_single_env_fixed_scenario(noise):
    resets = compare_batched_with_single("obscured_tank", n=3, steps=300, scale=1.0, sensor_noise=noise)
    assert resets >= 1  # full-scale random actions end episodes early: auto-reset is exercised


def test_batched_equals_single_env_random_family_with_noise():
    resets = compare_batched_with_single("random", n=3, steps=300, scale=1.0, sensor_noise=True)
    assert resets >= 1


def test_batched_equals_single_env_list_of_scenarios():
    scenarios = [load("case1"), load("case2"), random_scenario(4, n_obstacles=5)]
    compare_batched_with_single(scenarios, n=3, steps=60, scale=0.3, sensor_noise=True)


def test_auto_reset_on_time_limit_restarts_the_episode():
    sc = load("empty").replace(time_limit=2.0)
    env = BatchedDogWalkEnv(4, scenario=sc)
    obs0, _ = env.reset(seed=0)
    zero = {a: np.zeros((4, env.action_space(a).shape[0])) for a in AGENTS}
    for step in range(1, MAX_STEPS):
        obs, rew, term, trunc, infos = env.step(zero)
        if infos["_final_obs"].any():
            break
    assert step == 20  # 2.0 s at dt = 0.1 s
    assert trunc["asv"].all() and not term["asv"].any()
    assert (infos["final_info"]["outcome"] == dogwalk_env.OUTCOMES.index("timeout")).all()
    assert np.allclose(infos["final_info"]["time"], 2.0) and (infos["time"] == 0.0).all()
    # Noiseless and deterministic: the new episode starts exactly where the first one did.
    for a in AGENTS:
        assert obs[a].tobytes() == obs0[a].tobytes()
        assert not np.array_equal(infos["final_obs"][a], obs[a])
    obs, *_ = env.step(zero)
    assert (env.time == 0.1).all()


def test_reward_terms_sum_to_reward():
    env = BatchedDogWalkEnv(8, scenario="case2", sensor_noise=True)
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(50):
        _, rew, _, _, infos = env.step(_random_actions(env, rng, 1.0))
        total = sum(infos["final_info"]["reward_terms"].values())
        np.testing.assert_allclose(total, rew["asv"], atol=1e-12)


def _trace(seed, noise=True, steps=40):
    env = BatchedDogWalkEnv(4, scenario="random", sensor_noise=noise)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(9)
    out = [obs["asv"], obs["auv"]]
    for _ in range(steps):
        obs, rew, *_ = env.step(_random_actions(env, rng, 0.5))
        out += [obs["asv"], obs["auv"], rew["asv"][:, None]]
    return np.concatenate([x.ravel().astype(np.float64) for x in out])


def test_seeding_is_deterministic_and_seed_dependent():
    a, b, c = _trace(5), _trace(5), _trace(6)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)


def test_tanks_have_independent_noise_streams():
    env = BatchedDogWalkEnv(3, scenario="case1", sensor_noise=True)
    obs, _ = env.reset(seed=0)
    assert not np.array_equal(obs["asv"][0], obs["asv"][1])
    # reset() without a seed continues each tank's generator: a new, different draw.
    again, _ = env.reset()
    assert not np.array_equal(again["asv"][0], obs["asv"][0])
    # The constructor's seed is used by a first reset without one.
    e1 = BatchedDogWalkEnv(2, scenario="case1", sensor_noise=True, seed=0)
    assert e1.reset()[0]["asv"].tobytes() == obs["asv"][:2].tobytes()


def test_action_validation_names_tank_agent_and_element():
    env = BatchedDogWalkEnv(3, scenario="case1")
    env.reset(seed=0)
    good = {a: np.zeros((3, env.action_space(a).shape[0])) for a in AGENTS}
    bad = dict(good, auv=good["auv"].copy())
    bad["auv"][2, 4] = np.nan
    with pytest.raises(ValueError, match=r"'auv': tank 2 element 4 \(pitch\)"):
        env.step(bad)
    with pytest.raises(ValueError, match=r"shape \(3, 3\)"):
        env.step(dict(good, asv=np.zeros(3)))
    with pytest.raises(ValueError, match="'asv' must be a numeric array .* got strings, not real numbers"):
        env.step(dict(good, asv=good["asv"].astype(str)))  # numpy would parse "0.0"
    with pytest.raises(ValueError, match="missing actions for agent 'auv'"):
        env.step({"asv": good["asv"]})
    with pytest.raises(ValueError, match="unknown agent"):
        env.step(dict(good, dog=good["auv"]))
    with pytest.raises(RuntimeError, match="before reset"):
        BatchedDogWalkEnv(1).step(good)
    with pytest.raises(ValueError, match="n_envs"):
        BatchedDogWalkEnv(0)


def test_actions_are_clipped_like_the_single_env():
    env = BatchedDogWalkEnv(1, scenario="case1")
    env.reset(seed=0)
    big = {a: np.full((1, env.action_space(a).shape[0]), 5.0) for a in AGENTS}
    one = {a: np.ones((1, env.action_space(a).shape[0])) for a in AGENTS}
    o_big = env.step(big)[0]
    env.reset(seed=0)
    o_one = env.step(one)[0]
    assert o_big["auv"].tobytes() == o_one["auv"].tobytes()


def test_fast_lidar_equals_full_scan():
    rng = np.random.default_rng(0)
    for k in range(3000):
        length, width = rng.uniform(1.0, 8.0, 2)
        x, y = rng.uniform(0.0, length), rng.uniform(0.0, width)
        yaw = rng.uniform(-4.0, 4.0) if k % 4 else rng.integers(-8, 8) * np.pi / 4  # exact diagonals too
        n = int(rng.choice([360, 361, 90, 16]))
        r_max = float(rng.choice([10.0, 1.0]))
        assert lidar_nearest_wall(x, y, yaw, n, r_max, length, width) == \
            lidar_wall_distance(x, y, yaw, n, r_max, length, width)[0]


def _path_variants(p: np.ndarray) -> dict[str, np.ndarray]:
    """The packed vehicle with its fast paths switched off: dense (any M), diagonal (no planar path)."""
    from dogwalk_env.physics.vehicles import OFFSETS

    dense = p.copy()
    dense[OFFSETS["DIAG"]] = 0.0
    dense[OFFSETS["PLANAR"]] = 0.0
    diagonal = p.copy()
    diagonal[OFFSETS["PLANAR"]] = 0.0
    return {"dense": dense, "diagonal": diagonal, "default": p}


@pytest.mark.parametrize("vehicle", ["asv", "auv"])
def test_fast_physics_paths_equal_the_dense_loop_bit_for_bit(vehicle):
    from dogwalk_env.physics import bluerov2_heavy, mallard, pack, vehicle_step
    from dogwalk_env.physics.vehicles import OFFSETS

    model = mallard() if vehicle == "asv" else bluerov2_heavy()
    p = pack(model)
    assert p[OFFSETS["DIAG"]] == 1.0 and p[OFFSETS["PLANAR"]] == (1.0 if vehicle == "asv" else 0.0)
    variants = _path_variants(p)
    rng = np.random.default_rng(1)
    n_thr = model.n_thrusters
    for k in range(200):
        eta, nu = rng.normal(0.0, 1.0, 6), rng.normal(0.0, 0.3, 6)
        if vehicle == "asv" and k % 4:  # mostly at rest in heave/roll/pitch (the planar path's case)
            eta[3:5] = 0.0
            nu[2:5] = 0.0
        thrust = np.zeros(8)
        thrust[:n_thr] = rng.normal(0.0, 3.0, n_thr)
        if k % 5 == 0:
            thrust[n_thr:] = rng.normal(0.0, 1.0, 8 - n_thr)  # padded slots decay as in the dense loop
        integral = rng.normal(0.0, 0.2, 6)
        command = rng.uniform(-1.0, 1.0, 6)
        current = rng.normal(0.0, 0.1, 3) * (k % 2)
        if k % 3 == 0:
            current[2] = 0.0
        mode = k % 2
        out = {name: vehicle_step(q, eta, nu, thrust, integral, command, mode, 10, 0.01, current)
               for name, q in variants.items()}
        for name in ("diagonal", "default"):
            for a, b in zip(out["dense"], out[name]):
                assert a.tobytes() == b.tobytes(), (name, k)


def test_fast_physics_paths_equal_the_dense_loop_in_an_episode():
    """Whole noisy episodes with the dense loop forced give the same observations bit for bit."""
    scenario = load("obscured_tank")
    fast = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True)
    dense = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True)
    physics = dense._physics
    dense._physics = physics._replace(asv=_path_variants(physics.asv)["dense"], auv=_path_variants(physics.auv)["dense"])
    rng = np.random.default_rng(2)
    o1, _ = fast.reset(seed=5)
    o2, _ = dense.reset(seed=5)
    for _ in range(MAX_STEPS):
        acts = {a: 0.5 * rng.uniform(-1, 1, fast.action_space(a).shape) for a in AGENTS}
        o1, *_ = fast.step(acts)
        o2, *_ = dense.step(acts)
        for a in AGENTS:
            assert o1[a].tobytes() == o2[a].tobytes()
        if not fast.agents:
            break


def _assert_rows_equal(obs: dict, infos: dict, i: int, o: dict, info: dict) -> None:
    for a in AGENTS:
        assert o[a].tobytes() == obs[a][i].tobytes()
        assert info[a]["true_pose"].tobytes() == infos["true_pose"][a][i].tobytes()


@pytest.mark.parametrize("scenario", ["random", "obscured_tank"])
def test_reset_seeds_equals_single_envs_over_full_episodes(scenario):
    """Tank i reset with seeds[i] is a single env reset with seed=seeds[i], noise on, to the episode's end;
    then it is frozen, and reset() continues every tank's generators as the single env's reset() does."""
    seeds = [7, 0, 7, 123456789]  # tanks 0 and 2 share a seed: the same episode bit for bit
    n = len(seeds)
    batch = BatchedDogWalkEnv(n, scenario=scenario, sensor_noise=True, auto_reset=False)
    singles = [dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True) for _ in range(n)]
    rng = np.random.default_rng(5)
    for episode in range(2):
        obs, infos = batch.reset(seeds=seeds) if episode == 0 else batch.reset()
        for i, env in enumerate(singles):
            _assert_rows_equal(obs, infos, i, *(env.reset(seed=seeds[i]) if episode == 0 else env.reset()))
        assert obs["asv"][0].tobytes() == obs["asv"][2].tobytes()
        assert not np.array_equal(obs["asv"][0], obs["asv"][1])  # different seeds: different noise
        last = [None] * n
        for step in range(1, MAX_STEPS + 1):
            acts = _random_actions(batch, rng, 1.0)
            acts = {a: np.where(np.arange(n)[:, None] == 2, acts[a][0], acts[a]) for a in AGENTS}  # 2 copies 0
            obs, rew, term, trunc, infos = batch.step(acts)
            for i, env in enumerate(singles):
                if env.agents:  # running: the batch row equals the single env's step
                    o, r, te, tr, info = env.step({a: acts[a][i] for a in AGENTS})
                    _assert_rows_equal(obs, infos, i, o, info)
                    assert rew["asv"][i] == r["asv"] and term["asv"][i] == te["asv"] and tr["asv"] == trunc["asv"][i]
                    assert bool(infos["_final_obs"][i]) == (not env.agents)
                    assert bool(infos["_final_info"][i]) == (not env.agents)  # Gymnasium's second mask
                    if not env.agents:
                        assert infos["outcome"][i] == dogwalk_env.OUTCOMES.index(env.outcome)
                        last[i] = (o, info, te["asv"], tr["asv"])
                else:  # frozen: its last step's rows, no reward, still ended
                    o, info, te, tr = last[i]
                    _assert_rows_equal(obs, infos, i, o, info)
                    assert rew["asv"][i] == 0.0 and not infos["_final_obs"][i]
                    assert (term["asv"][i], trunc["asv"][i]) == (te, tr) and te != tr
                    assert all(infos["reward_terms"][k][i] == 0.0 for k in REWARD_TERMS)
            assert batch.finished.tolist() == [not env.agents for env in singles]
            if batch.finished.all():
                break
        assert batch.finished.all(), f"episodes still running after {MAX_STEPS} steps"
        assert obs["asv"][0].tobytes() == obs["asv"][2].tobytes()


def test_auto_reset_false_freezes_finished_tanks():
    """Tanks with 1 s and 2 s time limits stop moving at 10 and 20 steps while a 3 s tank drives on."""
    base = load("empty")
    limits = [1.0, 2.0, 3.0]
    env = BatchedDogWalkEnv(3, scenario=[base.replace(time_limit=t) for t in limits], auto_reset=False)
    obs0, _ = env.reset(seed=0)
    forward = {a: np.zeros((3, env.action_space(a).shape[0])) for a in AGENTS}
    forward["asv"][:, 0] = 0.5  # surge: the ASV keeps moving while simulated
    ends = {}
    poses = []
    for step in range(1, MAX_STEPS):
        obs, rew, term, trunc, infos = env.step(forward)
        poses.append(infos["true_pose"]["asv"][:, 0].copy())
        for i in np.flatnonzero(infos["_final_obs"]):
            ends[int(i)] = step
        if env.finished.all():
            break
    assert ends == {0: 10, 1: 20, 2: 30}  # time_limit / dt, each reported once
    assert trunc["asv"].all() and not term["asv"].any() and (rew["asv"][:2] == 0.0).all()  # 2 ended just now
    np.testing.assert_allclose(env.time, limits)  # the clocks stopped at the episode ends
    x = np.array(poses)
    assert (x[9:, 0] == x[9, 0]).all() and (x[19:, 1] == x[19, 1]).all()  # frozen: no physics
    assert (np.diff(x[:, 2]) > 0).all()  # the live tank moved forward every step
    assert (infos["outcome"] == dogwalk_env.OUTCOMES.index("timeout")).all()
    obs, infos = env.reset()  # noiseless: every tank starts over where it first did
    assert not env.finished.any() and (infos["time"] == 0.0).all()
    for a in AGENTS:
        assert obs[a].tobytes() == obs0[a].tobytes()
    env.step(forward)
    np.testing.assert_allclose(env.time, 0.1)


def test_reset_seeds_validation():
    env = BatchedDogWalkEnv(2, scenario="case1", sensor_noise=True)
    for bad, match in [([1], "n_envs = 2 entries"), ([1, -1], r"seeds\[1\] must be an integer >= 0"),
                       ([1, 2.0], r"seeds\[1\]"), ([True, 1], r"seeds\[0\]"), ("ab", "sequence"), (3, "sequence")]:
        with pytest.raises(ValueError, match=match):
            env.reset(seeds=bad)
    with pytest.raises(ValueError, match="not both"):
        env.reset(seed=0, seeds=[0, 1])
    with pytest.raises(ValueError, match="auto_reset"):
        BatchedDogWalkEnv(2, auto_reset="no")
    # numpy integers are seeds too; the same seeds give the same draws as tank_seed does not.
    a = env.reset(seeds=np.array([3, 4]))[0]["asv"]
    b = env.reset(seeds=[3, 4])[0]["asv"]
    c = env.reset(seed=3)[0]["asv"]
    assert a.tobytes() == b.tobytes() and not np.array_equal(a[0], c[0])


def test_frozen_tank_draws_no_noise_before_its_next_reset():
    """An episode of 255 steps (noise rows 0..255) then frozen steps: a frozen tank draws no noise row
    and keeps its episode key, so the next reset() starts the noise episode a single env's reset() does."""
    sc = load("case1").replace(time_limit=25.5)  # 255 steps at dt = 0.1 s
    seeds = [1, 2]
    batch = BatchedDogWalkEnv(2, scenario=sc, sensor_noise=True, auto_reset=False)
    batch.reset(seeds=seeds)
    singles = [dogwalk_env.parallel_env(scenario=sc, sensor_noise=True) for _ in seeds]
    for env, s in zip(singles, seeds):
        env.reset(seed=s)
    zero = {a: np.zeros((2, batch.action_space(a).shape[0])) for a in AGENTS}
    for step in range(1, MAX_STEPS):
        batch.step(zero)
        if batch.finished.all():
            break
    assert step == 255 and (batch._tanks.noise_row == 256).all()
    keys = batch._tanks.noise_key.copy()
    for _ in range(3):
        batch.step(zero)  # frozen steps
    assert (batch._tanks.noise_row == 256).all() and (batch._tanks.noise_key == keys).all()
    for env in singles:
        for _ in range(MAX_STEPS):
            env.step({a: zero[a][0] for a in AGENTS})
            if not env.agents:
                break
        assert env.outcome == "timeout"
    obs, infos = batch.reset()
    for i, env in enumerate(singles):
        _assert_rows_equal(obs, infos, i, *env.reset())


def test_a_diverging_tank_ends_alone_in_wrench_mode():
    """Random wrench actions send some AUVs into the Euler singularity (issue 14 item 9): only those tanks
    end, with outcome physics_error at their last valid step, auto-reset, and the others go on."""
    n = 256
    env = BatchedDogWalkEnv(n, scenario="empty", control="wrench", seed=0)
    obs, _ = env.reset()
    rng = np.random.default_rng(0)
    errors = 0
    for _ in range(MAX_STEPS):
        acts = {a: rng.uniform(-1, 1, (n, env.action_space(a).shape[0])).astype(np.float32)
                for a in env.possible_agents}
        obs, rew, term, trunc, infos = env.step(acts)  # never raises for a diverging tank
        names = BatchedDogWalkEnv.outcome_names(infos["final_info"]["outcome"])
        hit = np.array([x == "physics_error" for x in names]) & infos["_final_obs"]
        if hit.any():
            errors += int(hit.sum())
            assert term["asv"][hit].all() and not trunc["asv"][hit].any()
            assert np.all(rew["asv"][hit] == 0.0)
            assert np.all(np.isfinite(infos["final_obs"]["auv"][hit]))  # the last valid step's rows
            assert np.all(infos["time"][hit] == 0.0)  # auto-reset: a new episode started
        assert np.all(np.isfinite(obs["auv"])) and np.all(np.isfinite(obs["asv"]))
    assert errors > 0  # the case happened (8 % of batch steps at N = 256 in the probe)


def test_tanks_of_different_sizes_keep_every_row_in_the_declared_space() -> None:
    """Position-like bounds follow the tank's size: the declared space spans the tanks', each tank's own
    bounds are its single env's, and a policy built per tank (a learned one) sees its own tank's."""
    from dogwalk_policies.spec import PolicySpec

    names = ["case1", "obscured_tank"]  # 5 x 4 m and 12 x 6 m
    batch = BatchedDogWalkEnv(2, scenario=names, seed=0)
    singles = [dogwalk_env.parallel_env(scenario=s) for s in names]
    same = BatchedDogWalkEnv(2, scenario="case1")
    assert batch.tanks_differ and not same.tanks_differ
    assert same.observation_space("asv") is same._proto.observation_space("asv")  # unchanged where the tanks agree
    rng = np.random.default_rng(0)
    for a in AGENTS:
        lo, hi = batch.tank_observation_bounds(a)
        for i, single in enumerate(singles):
            np.testing.assert_array_equal(lo[i], single.observation_space(a).low)
            np.testing.assert_array_equal(hi[i], single.observation_space(a).high)
    obs, _ = batch.reset()
    for _ in range(30):
        for a in AGENTS:
            assert all(batch.observation_space(a).contains(obs[a][i]) for i in range(2)), a
        obs = batch.step(_random_actions(batch, rng, 1.0))[0]
    seen = []  # the ASV space each per-tank copy is built with
    PolicySpec("probe", lambda env: seen.append(env.observation_space("asv"))).make_batched(batch)
    assert [s.high[0] for s in seen] == [singles[0].observation_space("asv").high[0],
                                         singles[1].observation_space("asv").high[0]]


def test_a_render_mode_is_refused_not_ignored() -> None:
    """The single env takes render_mode, and the batched env passed it on to a prototype nothing draws."""
    with pytest.raises(TypeError, match="takes no render_mode: it draws one tank on request, render_tank"):
        BatchedDogWalkEnv(2, scenario="case1", render_mode="rgb_array")


def test_a_partial_reset_is_refused_not_done_whole() -> None:
    env = BatchedDogWalkEnv(3, scenario="case1", auto_reset=False)
    with pytest.raises(ValueError, match="partial reset"):
        env.reset(seed=0, options={"reset_mask": np.array([True, False, True])})
    env.reset(seed=0, options={"other": 1})  # other options are not read, as the single env's
    for reset in (env.reset, dogwalk_env.parallel_env(scenario="case1").reset):
        with pytest.raises(ValueError, match="options must be None or a dict, got str 'x'"):
            reset(seed=0, options="x")


@pytest.mark.parametrize("auto_reset", [True, False])
def test_writing_into_the_returned_infos_moves_no_episode(auto_reset) -> None:
    """The infos' time and waypoint arrays are copies: the next step reads the env's own (they were the
    engine's, and a caller zeroing its infos moved every tank's clock and planner)."""
    actions = {"asv": np.full((2, 3), 0.3), "auv": np.full((2, 6), 0.1)}
    runs = []
    for write in (False, True):
        env = BatchedDogWalkEnv(2, scenario="case3", seed=0, auto_reset=auto_reset)
        _, infos = env.reset()
        rewards = []
        for _ in range(40):
            if write:
                infos["time"][:] = 50.0
                infos["waypoint_index"][:] = 1
                infos["true_pose"]["asv"][:] = 0.0
            _, reward, _, _, infos = env.step(actions)
            rewards.append(reward["asv"].copy())
        runs.append((env.time, np.array(rewards), infos["waypoint_index"].copy()))
    for fresh, written in zip(*runs):
        np.testing.assert_array_equal(fresh, written)


def test_render_tank_draws_the_single_env_s_frame_and_names_a_bad_tank() -> None:
    """Tank k is drawn as the single env draws it (an RGB frame of its size); a tank index that is not an
    integer in range is named (1.7 and "1" raised numpy's IndexError)."""
    batch = BatchedDogWalkEnv(2, scenario=["case1", "case3"], seed=0)
    with pytest.raises(RuntimeError, match="before reset"):
        batch.render_tank(0, [], [])
    batch.reset()
    single = dogwalk_env.parallel_env(scenario="case3", render_mode="rgb_array")
    single.reset(seed=0)
    frame = batch.render_tank(1, [], [])
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.shape == single.render().shape
    assert batch.render_tank(np.array(1), [], []).shape == frame.shape  # a 0-d integer array is an index
    for bad in (1.7, "1", 2, -1, True, np.array(1.0)):
        with pytest.raises(ValueError, match=r"tank must be an integer in 0\.\.1, got "):
            batch.render_tank(bad, [], [])
