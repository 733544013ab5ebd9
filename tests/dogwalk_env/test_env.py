"""The ParallelEnv: PettingZoo conformance, determinism, episode ends, rewards, bad input, decentralisation."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import dogwalk_env
from dogwalk_env import PhysicsError
from dogwalk_env.scenarios import ASVStart, AUVStart, Scenario, Tank, load

MAX_STEPS = 3000  # step cap for every loop in this file


def _zero(env):
    return {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}


@pytest.mark.parametrize("scenario", ["case1", "obscured_tank"])
def test_pettingzoo_parallel_api(scenario):
    parallel_api_test(dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True), num_cycles=200)
    # PettingZoo's checker does not test that observations lie in their spaces: every reset and step here.
    env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=5)
    steps = 0
    while env.agents and steps < 300:
        assert all(env.observation_space(a).contains(o) for a, o in obs.items()), steps
        actions = {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents}
        obs, *_ = env.step(actions)
        steps += 1
    assert steps > 10 and all(env.observation_space(a).contains(o) for a, o in obs.items())


def test_pettingzoo_parallel_seed_test():
    parallel_seed_test(lambda: dogwalk_env.parallel_env(scenario="case2", sensor_noise=True), num_cycles=100)


def test_pettingzoo_aec_api():
    api_test(dogwalk_env.env(scenario="case3"), num_cycles=200)


@pytest.mark.parametrize("noise", [False, True])
def test_multi_step_determinism_bit_for_bit(noise):
    def rollout():
        env = dogwalk_env.parallel_env(scenario="obscured_tank", sensor_noise=noise, control="velocity")
        obs, _ = env.reset(seed=123)
        rng = np.random.default_rng(7)
        trace = [np.concatenate([obs["asv"], obs["auv"]])]
        for _ in range(300):
            acts = {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents}
            obs, rew, term, trunc, info = env.step(acts)
            trace.append(np.concatenate([obs["asv"], obs["auv"], [rew["asv"]], info["auv"]["true_pose"]]))
            if not env.agents:
                break
        return np.concatenate(trace)

    a, b = rollout(), rollout()
    assert a.tobytes() == b.tobytes()


def test_different_seeds_give_different_noise():
    envs = [dogwalk_env.parallel_env(scenario="case1", sensor_noise=True) for _ in range(2)]
    o1, _ = envs[0].reset(seed=1)
    o2, _ = envs[1].reset(seed=2)
    assert not np.array_equal(o1["asv"], o2["asv"])


def test_truncation_at_time_limit():
    sc = load("empty").replace(time_limit=2.0)
    env = dogwalk_env.parallel_env(scenario=sc)
    env.reset(seed=0)
    for step in range(1, MAX_STEPS):
        obs, rew, term, trunc, info = env.step(_zero(env))
        if trunc["asv"]:
            break
    assert step == 20  # 2.0 s at dt = 0.1 s
    assert trunc == {"asv": True, "auv": True} and term == {"asv": False, "auv": False}
    assert info["asv"]["outcome"] == "timeout" and env.agents == []
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step({"asv": np.zeros(3), "auv": np.zeros(6)})


def test_reward_terms_sum_to_reward():
    env = dogwalk_env.parallel_env(scenario="case2", sensor_noise=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    names = {"progress", "formation", "effort", "collision", "formation_break", "success"}
    for _ in range(MAX_STEPS):
        acts = {a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.agents}
        _, rew, _, _, info = env.step(acts)
        for a in rew:
            assert set(info[a]["reward_terms"]) == names
            assert rew[a] == pytest.approx(sum(info[a]["reward_terms"].values()), abs=1e-12)
        assert rew["asv"] == rew["auv"]  # team reward
        if not env.agents:
            break


def _follow_policy(env, obs):
    """A tiny proportional pair, for episode-end tests: the ASV heads for its waypoint, the AUV
    centres the ASV's tag (observations only)."""
    fa, fu = env.observation_fields("asv"), env.observation_fields("auv")
    wp = obs["asv"][fa["waypoint"]]
    asv = np.clip([0.8 * wp[0], 0.8 * wp[1], 0.0], -1, 1)
    px = obs["auv"][fu["tag_pixel"]]
    # Up camera: image +x is the AUV's left, image +y is aft.
    auv = np.clip([-2.0 * px[1], 2.0 * px[0], 0.0, 0.0, 0.0, 0.0], -1, 1)
    auv[2] = np.clip(2.0 * (obs["auv"][fu["depth"]][0] - 1.5), -1, 1)
    return {"asv": asv.astype(np.float32), "auv": auv.astype(np.float32)}


def test_success_in_the_empty_tank():
    env = dogwalk_env.parallel_env(scenario="empty")
    obs, _ = env.reset(seed=0)
    for _ in range(MAX_STEPS):
        obs, rew, term, trunc, info = env.step(_follow_policy(env, obs))
        if not env.agents:
            break
    assert info["asv"]["outcome"] == "success"
    assert term["asv"] and not trunc["asv"]
    assert rew["asv"] > 5.0  # includes the success bonus
    target = np.array(load("empty").target)
    assert np.hypot(*(info["asv"]["true_pose"][:2] - target)) <= env.config.success_radius


def test_collision_ends_the_episode():
    env = dogwalk_env.parallel_env(scenario="case2", terminate_on_formation_break=False)
    env.reset(seed=0)
    for _ in range(MAX_STEPS):
        _, rew, term, _, info = env.step({"asv": np.zeros(3), "auv": np.array([1.0, 0, 0, 0, 0, 0])})
        if not env.agents:
            break
    assert info["auv"]["outcome"] == "collision" and info["auv"]["collision_with"] == "obstacle"
    assert term["auv"] and info["auv"]["reward_terms"]["collision"] < 0
    assert info["auv"]["clearance"] == 0.0


def test_formation_break_and_the_flag_that_disables_it():
    for flag in (True, False):
        env = dogwalk_env.parallel_env(scenario="empty", terminate_on_formation_break=flag)
        env.reset(seed=0)
        steps = 0
        for steps in range(1, 120):  # 12 s: the ASV is 3 m ahead, short of the far wall
            _, _, _, _, info = env.step({"asv": np.array([1.0, 0, 0]), "auv": np.zeros(6)})
            if not env.agents:
                break
        if flag:
            assert info["asv"]["outcome"] == "formation_broken"
            assert not info["asv"]["tag_visible"]
        else:
            assert env.agents  # still running after the tag was lost
            assert not info["asv"]["tag_visible"] and info["asv"]["outcome"] is None


def test_observation_fields_cover_the_observation_in_order():
    env = dogwalk_env.parallel_env(preset="ideal")  # its camera sees at reset (honest: after its latency)
    obs, _ = env.reset(seed=0)
    for agent in env.possible_agents:
        fields = env.observation_fields(agent)
        stops = [s.stop for s in fields.values()]
        starts = [s.start for s in fields.values()]
        assert starts[0] == 0 and starts[1:] == stops[:-1] and stops[-1] == obs[agent].shape[0]
        assert env.observation_space(agent) is env.observation_space(agent)
        assert env.observation_space(agent).contains(obs[agent])
    assert "pose" not in env.observation_fields("auv")
    # At the start the AUV is right below the ASV: each sees the other's tag at the image centre.
    for agent in env.possible_agents:
        f = env.observation_fields(agent)
        assert obs[agent][f["tag_detected"]][0] == 1.0
        np.testing.assert_allclose(obs[agent][f["tag_pixel"]], [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(obs["auv"][env.observation_fields("auv")["depth"]], [1.5], atol=1e-6)


def test_auv_observation_does_not_depend_on_global_position():
    """The AUV cannot localise: the same relative situation at two places in a big tank reads the same."""
    readings = []
    for x0 in (4.0, 9.0):
        sc = Scenario(name="big", tank=Tank(length=20.0, width=12.0, depth=2.5), obstacles=(),
                      asv=ASVStart(x=x0, y=6.0), auv=AUVStart(x=x0, y=6.0, z=-1.5), path=((x0 + 5.0, 6.0),),
                      time_limit=60.0)
        env = dogwalk_env.parallel_env(scenario=sc, sonar_max_range=3.0)
        obs, _ = env.reset(seed=0)
        trace = [obs["auv"]]
        for _ in range(30):
            obs, *_ = env.step({"asv": np.array([0.5, 0.2, 0.1]), "auv": np.array([0.6, 0.3, 0, 0, 0, 0.1])})
            trace.append(obs["auv"])
        readings.append(np.array(trace))
    np.testing.assert_allclose(readings[0], readings[1], atol=1e-5)


def test_infos_carry_ground_truth_for_analysis():
    env = dogwalk_env.parallel_env(scenario="case1")
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["asv"]["true_pose"], [0.6, 2.0, 0, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(info["auv"]["true_pose"], [0.6, 2.0, -1.5, 0, 0, 0], atol=1e-12)
    _, _, _, _, info = env.step({"asv": np.array([1.0, 0, 0]), "auv": np.array([1.0, 0, 0, 0, 0, 0])})
    assert info["asv"]["true_velocity"][0] > 0 and info["auv"]["true_velocity"][0] > 0
    state = env.state()
    assert env.state_space.contains(state) and state.shape == (29,)
    np.testing.assert_allclose(state[:6], info["asv"]["true_pose"], atol=1e-6)


def test_observations_are_fresh_arrays():
    env = dogwalk_env.parallel_env()
    obs, _ = env.reset(seed=0)
    obs["asv"][:] = 99.0
    obs2, *_ = env.step(_zero(env))
    assert not np.any(obs2["asv"] == 99.0)


# ------------------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "actions, match",
    [
        ({"asv": np.zeros(2), "auv": np.zeros(6)}, r"'asv' must have shape \(3,\)"),
        ({"asv": np.zeros(3), "auv": np.zeros((2, 3))}, r"'auv' must have shape \(6,\)"),
        ({"asv": np.zeros(3), "auv": np.array([0, 0, np.nan, 0, 0, 0])}, r"'auv' element 2 \(heave\) is nan"),
        ({"asv": np.array([np.inf, 0, 0]), "auv": np.zeros(6)}, r"'asv' element 0 \(surge\) is inf"),
        ({"asv": np.zeros(3), "auv": np.zeros(6), "dog": np.zeros(6)}, r"unknown agent key\(s\) \['dog'\]"),
        ({"asv": np.zeros(3)}, r"missing action for agent 'auv'"),
        ({"asv": ["a", "b", "c"], "auv": np.zeros(6)}, r"'asv' must be a numeric array"),
        ({"asv": ["0.5", "0", "0"], "auv": np.zeros(6)}, r"'asv' must be a numeric array .* got strings"),
        ({"asv": np.zeros(3), "auv": np.full(6, 0.2 + 0.1j)}, r"'auv' must be a numeric array .* complex numbers"),
        ([np.zeros(3), np.zeros(6)], r"actions must be a dict"),
    ],
)
def test_malformed_actions_raise_and_lose_nothing(actions, match):
    env = dogwalk_env.parallel_env()
    env.reset(seed=0)
    before = env.state().copy()
    with pytest.raises(ValueError, match=match):
        env.step(actions)
    np.testing.assert_array_equal(env.state(), before)
    env.step(_zero(env))  # the env still works


def test_numbers_in_python_objects_are_actions_too():
    """Object arrays of real numbers (a Fraction, a float beside a numpy float, 0-d arrays) are taken as
    numpy takes them, as the same values given as floats."""
    from fractions import Fraction

    envs = [dogwalk_env.parallel_env(scenario="case1") for _ in range(2)]
    for env in envs:
        env.reset(seed=0)
    a = envs[0].step({"asv": np.array([Fraction(1, 2), np.float32(0.25), 0], dtype=object),
                      "auv": [np.array(0.5), 0, 0, 0, 0, 0]})[0]
    b = envs[1].step({"asv": np.array([0.5, 0.25, 0.0]), "auv": np.array([0.5, 0, 0, 0, 0, 0])})[0]
    assert a["asv"].tobytes() == b["asv"].tobytes() and a["auv"].tobytes() == b["auv"].tobytes()
    with pytest.raises(ValueError, match="got str 'a', not a real number"):
        envs[0].step({"asv": np.array(["a", 0, 0], dtype=object), "auv": np.zeros(6)})


def test_out_of_range_actions_are_clipped():
    envs = [dogwalk_env.parallel_env(scenario="empty") for _ in range(2)]
    for env in envs:
        env.reset(seed=0)
    a, *_ = envs[0].step({"asv": np.array([5.0, 0, 0]), "auv": np.array([-7.0, 0, 0, 0, 0, 0])})
    b, *_ = envs[1].step({"asv": np.array([1.0, 0, 0]), "auv": np.array([-1.0, 0, 0, 0, 0, 0])})
    np.testing.assert_array_equal(a["asv"], b["asv"])
    np.testing.assert_array_equal(a["auv"], b["auv"])


def test_constructor_errors_name_the_problem():
    with pytest.raises(TypeError, match="'sensor_nois'"):
        dogwalk_env.parallel_env(sensor_nois=True)
    with pytest.raises(ValueError, match="control must be one of"):
        dogwalk_env.parallel_env(control="torque")
    with pytest.raises(ValueError, match="camera_hfov_deg"):
        dogwalk_env.parallel_env(camera_hfov_deg=-3)
    with pytest.raises(ValueError, match="render_mode"):
        dogwalk_env.parallel_env(render_mode="ascii")
    with pytest.raises(dogwalk_env.ScenarioError):
        dogwalk_env.parallel_env(scenario="case9")
    env = dogwalk_env.parallel_env()
    with pytest.raises(RuntimeError, match="before reset"):
        env.step({"asv": np.zeros(3), "auv": np.zeros(6)})
    for read in ("time", "outcome"):  # not an AttributeError naming a private field
        with pytest.raises(RuntimeError, match=f"{read} read before reset"):
            getattr(env, read)


def test_diverging_attitude_raises_physics_error_and_keeps_the_state():
    env = dogwalk_env.parallel_env(scenario="empty", control="wrench", terminate_on_formation_break=False)
    env.reset(seed=0)
    with pytest.raises(PhysicsError, match="Euler-angle"):
        for _ in range(MAX_STEPS):
            before, t = env.state().copy(), env.time
            env.step({"asv": np.zeros(3), "auv": np.array([0, 0, 0, 0, 1.0, 0])})
            if not env.agents:
                pytest.fail("episode ended before the pitch reached the singularity")
    np.testing.assert_array_equal(env.state(), before)
    assert env.time == t


def test_a_failed_step_uses_up_no_noise_row():
    """A step that raises PhysicsError keeps the noise position too (as the batched env): the next step
    reads the row the failed one would have read."""
    env = dogwalk_env.parallel_env(scenario="empty", control="wrench", sensor_noise=True,
                                   terminate_on_formation_break=False)
    env.reset(seed=0)
    pitch = {"asv": np.zeros(3), "auv": np.array([0, 0, 0, 0, 1.0, 0])}
    row = env._noise_row
    with pytest.raises(PhysicsError):
        for _ in range(MAX_STEPS):
            row = env._noise_row
            env.step(pitch)
            assert env._noise_row == row + 1
    assert env._noise_row == row


def test_random_scenario_family_draws_a_new_tank_each_reset():
    env = dogwalk_env.parallel_env(scenario="random")
    env.reset(seed=5)
    first = env.scenario
    env.reset()
    assert env.scenario != first
    env.reset(seed=5)
    assert env.scenario == first


def test_rgb_render():
    env = dogwalk_env.parallel_env(scenario="obscured_tank", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.step({"asv": np.array([1.0, 0, 0]), "auv": np.array([1.0, 0, 0, 0, 0, 0])})
    assert not np.array_equal(env.render(), frame)


def test_observation_layout_is_defined_once():
    """The env's fields, spaces and docstring table, and the controllers' field sizes, all read dogwalk_env.layout."""
    from dogwalk_env import layout

    env = dogwalk_env.parallel_env(scenario="case2")
    for agent in env.possible_agents:
        fields = env.observation_fields(agent)
        assert dict(fields) == dict(layout.OBSERVATIONS[agent].slices)
        assert env.observation_space(agent).shape == (layout.OBSERVATIONS[agent].size,)
        for name in fields:
            assert f"| {agent:<5} |" in env.__doc__ and f"| {name:<13} |" in env.__doc__
    obs, _ = env.reset(seed=0)
    wp = obs["asv"][env.observation_fields("asv")["waypoint"]]
    assert wp.tolist() == obs["asv"][layout.OA_WAYPOINT : layout.OA_WAYPOINT + 2].tolist()
    assert layout.ASV_OBSERVATION.require(pose=3) == ("pose",)
    with pytest.raises(ValueError, match="'pose' has 3 entries, the reader expects 2"):
        layout.ASV_OBSERVATION.require(pose=2)
    with pytest.raises(KeyError, match="no field 'sonar_range'"):
        layout.ASV_OBSERVATION.start("sonar_range")


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"sensor_noise": "yes"}, "sensor_noise must be True or False"),
    ({"terminate_on_formation_break": "no"}, "terminate_on_formation_break must be True or False"),
    ({"safe_area": 0.5}, "safe_area must be a pair"),
    ({"random_obstacles": 3}, "random_obstacles must be (min, max) integers"),
])
def test_a_wrong_type_is_refused_naming_the_argument(kwargs: dict, needle: str) -> None:
    """bool("no") is True and len(0.5) is a TypeError: neither may reach the user as the answer."""
    with pytest.raises(ValueError) as info:
        dogwalk_env.parallel_env(**kwargs)
    assert needle in str(info.value) and len(str(info.value).splitlines()) == 1


@pytest.mark.parametrize(("scenario", "needles"), [
    ("case4", ["unknown scenario 'case4'", "case1", ".yaml/.yml file", "'random'", "random_obstacles", "a Scenario"]),
    ("random:1", ["'random:1' is a dogwalk CLI family", "'random'", "random_obstacles=(MIN, MAX)",
                  "dogwalk.families.scenario_for"]),
    ("random+current", ["'random+current' is a dogwalk CLI family"]),
])
def test_an_unknown_scenario_names_every_form_the_env_takes(scenario: str, needles: list[str]) -> None:
    from dogwalk_env.batched import BatchedDogWalkEnv

    for make in (lambda: dogwalk_env.parallel_env(scenario=scenario), lambda: BatchedDogWalkEnv(2, scenario=scenario),
                 lambda: BatchedDogWalkEnv(2, scenario=["case1", scenario])):
        with pytest.raises(dogwalk_env.ScenarioError) as info:
            make()
        assert len(str(info.value).splitlines()) == 1
        for needle in needles:
            assert needle in str(info.value), (needle, str(info.value))
    with pytest.raises(ValueError, match="'random' is for the whole batch: scenario='random'"):
        BatchedDogWalkEnv(2, scenario=["case1", "random"])


def test_a_misspelt_config_field_is_named_with_the_allowed_ones() -> None:
    from dogwalk_policies.config import DogWalkingConfig

    with pytest.raises(TypeError, match=r"^unknown EnvConfig field\(s\) 'presett'; allowed: dt, .*preset"):
        dogwalk_env.EnvConfig(presett="ideal")
    with pytest.raises(TypeError, match=r"^unknown EnvConfig field\(s\) 'nope'"):
        dogwalk_env.EnvConfig().replace(nope=1)
    with pytest.raises(TypeError, match=r"^unknown DogWalkingConfig field\(s\) 'd_saf'; allowed: .*d_safe"):
        DogWalkingConfig(d_saf=1.0)
    assert dogwalk_env.EnvConfig(preset="ideal").replace(dvl=True).dvl  # the fields themselves still pass


def test_config_takes_numpy_scalars_and_keeps_python_values() -> None:
    """A value read from an array (np.float32, np.int64, np.bool_) is taken as the number it is (np.float32
    was refused as 'not a finite number'), and a list or array safe_area becomes a tuple (a list made the
    config unhashable, an array made == raise)."""
    c = dogwalk_env.EnvConfig(dt=np.float32(0.05), formation_grace=np.int64(3), dvl=np.bool_(True),
                              safe_area=np.array([0.3, 0.4], np.float32))
    assert type(c.dt) is float and type(c.formation_grace) is int and c.dvl is True
    assert type(c.safe_area) is tuple and all(type(v) is float for v in c.safe_area)
    hash(c)
    default = dogwalk_env.EnvConfig()
    assert dogwalk_env.EnvConfig(safe_area=list(default.safe_area)) == default
    assert dogwalk_env.EnvConfig(safe_area=np.array(default.safe_area)) == default
    with pytest.raises(ValueError, match="dt must be a finite number, got nan"):
        dogwalk_env.EnvConfig(dt=np.float32("nan"))
    # A float32 is the decimal it was written as (0.05, not 0.0500000007, which substeps=1 refused).
    assert dogwalk_env.EnvConfig(dt=np.float32(0.05), substeps=1) == dogwalk_env.EnvConfig(dt=0.05, substeps=1)
    assert dogwalk_env.parallel_env(dt=np.float32(0.05)).metadata["render_fps"] == 20


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_reset_names_a_bad_seed_and_keeps_the_episode(seed: object) -> None:
    env = dogwalk_env.parallel_env()
    obs, _ = env.reset(seed=2)
    with pytest.raises(ValueError, match="seed must be None or an integer >= 0"):
        env.reset(seed=seed)
    again, _ = env.step({a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents})[:2]
    twin = dogwalk_env.parallel_env()
    twin.reset(seed=2)
    expected, _ = twin.step({a: np.zeros(twin.action_space(a).shape, np.float32) for a in twin.agents})[:2]
    assert all(np.array_equal(again[a], expected[a]) for a in again)  # the refused reset changed nothing
    env.reset(seed=np.int64(4))
    env.reset(seed=np.random.SeedSequence(4))


def test_the_space_dicts_pettingzoo_declares_hold_the_same_spaces() -> None:
    """PettingZoo's ParallelEnv declares observation_spaces / action_spaces (RLlib's vector env reads them)."""
    env = dogwalk_env.parallel_env(scenario="case1")
    assert set(env.observation_spaces) == set(env.action_spaces) == set(env.possible_agents)
    for a in env.possible_agents:
        assert env.observation_spaces[a] is env.observation_space(a)
        assert env.action_spaces[a] is env.action_space(a)
