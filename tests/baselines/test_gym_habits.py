"""Gymnasium / PettingZoo habits (issue 14, items 3, 4, 13): a rejected action changes nothing (the
single-agent view and the AEC env), ``gymnasium.make`` of the single-agent view, the ``dogwalk_v0``
module PettingZoo users import, and the manual behind ``help(dogwalk_env.parallel_env)``."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test

import dogwalk_env
from dogwalk_baselines.rl.single_agent import ENV_ID, SingleAgentEnv
from dogwalk_env import dogwalk_v0
from dogwalk_policies.dog_walking import DOG_WALKING


# ------------------------------------------------------- item 3: the single-agent view, a rejected action
@pytest.mark.parametrize("agent", ["auv", "asv"])
def test_single_agent_rejected_action_changes_nothing(agent):
    """One env gets a NaN action (rejected with the env's ValueError), its twin never sees it; then both
    step the same actions: the scripted partner must not have acted on the rejected step (before the
    fix, the dog walking ASV partner's state made the auv twins differ 98 steps later)."""
    twins = [SingleAgentEnv(agent=agent, partner=DOG_WALKING, scenario="case1") for _ in range(2)]
    for e in twins:
        e.reset(seed=3)
    bad = np.zeros(twins[0].action_space.shape, np.float32)
    bad[1] = np.nan
    with pytest.raises(ValueError, match=rf"action for agent '{agent}' element 1 .* is nan"):
        twins[0].step(bad)
    with pytest.raises(ValueError, match=rf"action for agent '{agent}' must have shape"):
        twins[0].step(np.zeros(len(bad) + 1, np.float32))
    rng = np.random.default_rng(5)
    for k in range(100):
        action = (0.3 * rng.uniform(-1.0, 1.0, bad.shape)).astype(np.float32)
        (o0, r0, t0, u0, _), (o1, r1, t1, u1, _) = (e.step(action) for e in twins)
        assert o0.tobytes() == o1.tobytes(), f"step {k}: observations differ"
        assert (r0, t0, u0) == (r1, t1, u1)
        if t0 or u0:
            break


def test_single_agent_step_after_the_end_is_refused_before_the_partner_acts():
    env = SingleAgentEnv(agent="auv", partner=DOG_WALKING, scenario="case1", formation_grace=0.0)
    env.reset(seed=0)
    action = np.ones(env.action_space.shape, np.float32)
    for _ in range(3000):
        if any(env.step(action)[2:4]):
            break
    record = env.partner.record
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step(action)
    assert env.partner.record is record


# --------------------------------------------------------------- item 4: the AEC env, a rejected action
def _aec_trace(env, n_cycles, bad_at=None):
    """Observations of ``n_cycles`` AEC cycles with fixed actions; ``bad_at = (cycle, agent)`` first tries
    a NaN action for that agent in that cycle (which must raise and leave nothing buffered)."""
    env.reset(seed=1)
    rng = np.random.default_rng(2)
    trace = []
    for cycle in range(n_cycles):
        for agent in env.agent_iter(max_iter=len(env.possible_agents)):
            obs, _, term, trunc, _ = env.last()
            trace.append(np.asarray(obs).tobytes())
            if term or trunc:
                env.step(None)
                continue
            action = rng.uniform(-1.0, 1.0, env.action_space(agent).shape).astype(np.float32)
            if bad_at == (cycle, agent):
                nan = action.copy()
                nan[0] = np.nan
                with pytest.raises(ValueError, match=rf"action for agent '{agent}' element 0 .* is nan"):
                    env.step(nan)
                assert env.agent_selection == agent  # still this agent's turn
            env.step(action)
    return trace


@pytest.mark.parametrize("bad_agent", ["asv", "auv"])
def test_aec_rejected_action_changes_nothing(bad_agent):
    clean = _aec_trace(dogwalk_env.env(scenario="case1"), 30)
    rejected = _aec_trace(dogwalk_env.env(scenario="case1"), 30, bad_at=(3, bad_agent))
    assert rejected == clean


def test_aec_rejects_a_wrong_shape_when_given():
    env = dogwalk_env.env(scenario="case1")
    env.reset(seed=0)
    assert env.agent_selection == "asv"
    with pytest.raises(ValueError, match="action for agent 'asv' must have shape"):
        env.step(np.zeros(6, np.float32))
    env.step(np.zeros(3, np.float32))
    env.step(np.zeros(6, np.float32))  # the auv's step runs the env; it must not see the rejected action


def test_aec_dead_step_takes_only_none():
    """A finished agent's step takes None (PettingZoo's rule): anything else is refused in one line and
    the None step after it still works (PettingZoo's wrapper asserted after dropping the buffered action,
    so the refusal broke the env until reset)."""
    env = dogwalk_env.env(scenario="case1", formation_grace=0.0)
    env.reset(seed=0)
    refused = 0
    for agent in env.agent_iter(max_iter=6000):
        _, _, term, trunc, _ = env.last()
        if term or trunc:
            with pytest.raises(ValueError, match=rf"agent '{agent}' is done .* the only valid action is None"):
                env.step(np.zeros(env.action_space(agent).shape, np.float32))
            refused += 1
            assert env.agent_selection == agent
            env.step(None)
            continue
        env.step(np.ones(env.action_space(agent).shape, np.float32))
    assert refused == 2 and not env.agents


def test_aec_api_still_passes():
    api_test(dogwalk_env.env(scenario="case3"), num_cycles=100)


# ------------------------------------------------------------------ item 13: gymnasium.make, dogwalk_v0
def test_gymnasium_make_single_agent_view(capsys):
    env = gymnasium.make(ENV_ID, agent="auv", scenario="random")
    assert isinstance(env.unwrapped, SingleAgentEnv)
    assert env.unwrapped.agent == "auv" and env.unwrapped.par_env._random_scenarios
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    env.close()
    gymnasium.pprint_registry()
    assert ENV_ID in capsys.readouterr().out


def test_the_registered_spec_serialises_and_remakes():
    spec = gymnasium.spec(ENV_ID)
    assert isinstance(spec.entry_point, str)  # a class there made to_json raise
    again = gymnasium.envs.registration.EnvSpec.from_json(spec.to_json())
    env = gymnasium.make(again, scenario="case1")
    assert isinstance(env.unwrapped, SingleAgentEnv)
    env.close()


def test_a_random_partner_stays_reproducible_over_unseeded_resets():
    """Seeded once, then reset without a seed (as SB3's auto-resets do): the second episode repeats too."""
    from dogwalk_policies.spec import RANDOM

    def run() -> np.ndarray:
        env = SingleAgentEnv(agent="auv", partner=RANDOM, scenario="case1")
        env.reset(seed=0)
        rows = []
        for _ in range(2):
            for _ in range(15):
                rows.append(env.step(np.zeros(6, np.float32))[0])
            env.reset()
        return np.array(rows)

    first, second = run(), run()
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first[:15], first[15:])  # the episodes differ: the partner's draws moved on


def test_vec_env_attribute_calls_cover_every_tank():
    from dogwalk_baselines.rl.vec_env import DogWalkVecEnv

    venv = DogWalkVecEnv(3, learner="auv", scenario="case1")
    venv.set_attr("probe", 3)
    assert venv.get_attr("probe", indices=[1]) == [3]
    assert venv.env_method("observation_fields", "auv", indices=[0, 1, 2])[2] == venv.batched.observation_fields("auv")
    for call in (lambda: venv.set_attr("probe", 4, indices=[1]), lambda: venv.env_method("reset", indices=0)):
        with pytest.raises(ValueError, match="all 3 tanks share; pass indices=None"):
            call()
    assert venv.get_attr("probe") == [3, 3, 3]  # the refused call changed nothing
    # SB3's VecEnvs give each env's Space: here the learner's normalised one, not the batched env's method
    assert venv.get_attr("observation_space", indices=[2]) == [venv.observation_space]
    assert venv.get_attr("action_space") == [venv.action_space] * 3
    venv.close()


def test_gymnasium_make_with_the_module_prefix():
    """Gymnasium 1.x's own habit for third-party ids: ``"module:Id"`` imports the module that registers."""
    env = gymnasium.make(f"dogwalk_baselines.rl.single_agent:{ENV_ID}", agent="asv", scenario="case1")
    assert env.unwrapped.agent == "asv"
    env.close()


def test_dogwalk_v0_module_follows_pettingzoo_conventions():
    assert dogwalk_env.parallel_env().metadata["name"] == dogwalk_v0.__name__.rpartition(".")[2]
    parallel_api_test(dogwalk_v0.parallel_env(scenario="case2", sensor_noise=True), num_cycles=100)
    api_test(dogwalk_v0.env(scenario="case2"), num_cycles=100)
    raw = dogwalk_v0.raw_env(scenario="case2")
    assert isinstance(raw, dogwalk_v0.DogWalkAECEnv)  # raw_env: the AEC env without the default wrappers
    assert type(dogwalk_v0.env()).__name__ == "OrderEnforcingWrapper"
    assert isinstance(dogwalk_v0.env().unwrapped, dogwalk_env.DogWalkParallelEnv)


def test_parallel_env_docstring_is_the_manual():
    doc = dogwalk_env.parallel_env.__doc__
    for needle in ("scenario", "control", "sensor_noise", "terminate_on_formation_break", "render_mode",
                   "overrides", "velocity", "wrench", "random", "rgb_array", "human", "Example",
                   "normalize_observation", "observation_space"):
        assert needle in doc, needle
    for field in dogwalk_env.EnvConfig.field_names():
        assert field in doc, f"EnvConfig field {field!r} missing from the parallel_env manual"


# --------------------------------------------- the wrappers' own arguments (an API review, issue 11's stop)
@pytest.mark.parametrize(("make", "owner", "own"), [
    (lambda: dogwalk_env.parallel_env(learner="auv"), "parallel_env", "scenario, control"),
    (lambda: SingleAgentEnv(learner="auv"), "SingleAgentEnv", "agent, partner, normalize_observations"),
    (lambda: _vec(2, agent="auv"), "DogWalkVecEnv", "learner, partner, normalize_observations, n_envs"),
    (lambda: _batched(2, learner="auv"), "BatchedDogWalkEnv", "n_envs, scenario"),
])
def test_an_unknown_keyword_is_named_with_the_constructor_s_own_parameters(make, owner, own):
    """SingleAgentEnv says ``agent`` where DogWalkVecEnv says ``learner``: the message names the class that
    was called and its own parameters (it listed parallel_env's EnvConfig fields only)."""
    with pytest.raises(TypeError, match=rf"^unknown keyword argument\(s\) '\w+' for {owner}; allowed: {own}.*"
                                        r"EnvConfig fields dt, "):
        make()


def _vec(*args, **kwargs):
    from dogwalk_baselines.rl.vec_env import DogWalkVecEnv

    return DogWalkVecEnv(*args, **kwargs)


def _batched(*args, **kwargs):
    from dogwalk_env.batched import BatchedDogWalkEnv

    return BatchedDogWalkEnv(*args, **kwargs)


@pytest.mark.parametrize(("make", "match"), [
    (lambda: _batched(2, seed=-1), "seed must be None or an integer >= 0, got -1"),
    (lambda: _batched(2, seed="x"), "seed must be None or an integer >= 0, got 'x'"),
    (lambda: _vec(2, seed=1.5), "seed must be None or an integer >= 0, got 1.5"),
    (lambda: _vec(2, partner="ibvs"), "partner must be a PolicySpec .* or None, got 'ibvs'"),
    (lambda: _vec(2, normalize_observations="no"), "normalize_observations must be True or False, got 'no'"),
    (lambda: SingleAgentEnv(normalize_observations="no"), "normalize_observations must be True or False"),
    (lambda: _vec(2, render_mode="rgb_array"), "takes no render_mode: it draws one tank on request"),
])
def test_the_batched_wrappers_refuse_bad_arguments_when_made(make, match):
    with pytest.raises((TypeError, ValueError), match=match):
        make()


def test_vec_env_refuses_a_bad_seed_and_a_bad_action_before_anything_moves():
    """A seed() or step() the VecEnv refuses leaves the run as it was: the trajectory after it is the one
    without it (the random partner acted on a refused NaN step, so the twins parted at step 43)."""
    from dogwalk_policies.spec import RANDOM

    def run(refuse: bool) -> np.ndarray:
        venv = _vec(2, partner=RANDOM, seed=0, scenario="case2")
        rows = [venv.reset()]
        for k in range(60):
            if refuse and k == 3:
                with pytest.raises(ValueError, match="seed must be None or an integer >= 0"):
                    venv.seed(-1)
                bad = np.full((2, 6), 0.2)
                bad[1, 2] = np.nan
                with pytest.raises(ValueError, match=r"'auv': tank 1 element 2 \(heave\) is nan"):
                    venv.step(bad)
            rows.append(venv.step(np.full((2, 6), 0.2))[0])
        venv.close()
        return np.array(rows)

    np.testing.assert_array_equal(run(True), run(False))


def test_render_fps_is_the_control_rate():
    """Frames come once per control step; RecordVideo plays them at metadata['render_fps']."""
    assert dogwalk_env.parallel_env().metadata["render_fps"] == 10
    assert dogwalk_env.parallel_env(dt=0.05).metadata["render_fps"] == 20
    assert SingleAgentEnv(dt=0.2).metadata["render_fps"] == 5
    assert dogwalk_env.DogWalkParallelEnv.metadata["render_fps"] == 10  # the class's own is left as it was
