"""The RL training baselines: the VecEnv over the batched engine (the training path) with its scripted
partner reset per tank, the single-agent wrapper's conformance, and CI-sized SB3 runs (train, save,
reload, resume, evaluate)."""

from __future__ import annotations

import csv
import json
import tempfile

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_checker import check_env as sb3_check_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv  # noqa: E402

import dogwalk_env  # noqa: E402
from dogwalk_baselines.ibvs import IBVS  # noqa: E402
from dogwalk_baselines.rl.sb3 import TrainConfig, evaluate_model, train  # noqa: E402
from dogwalk_baselines.rl.single_agent import SingleAgentEnv  # noqa: E402
from dogwalk_baselines.rl.vec_env import DogWalkVecEnv  # noqa: E402
from dogwalk_env.batched import tank_seed  # noqa: E402
from dogwalk_env.layout import AUV_OBSERVATION  # noqa: E402
from dogwalk_env.scenarios import load  # noqa: E402
from dogwalk_policies.dog_walking import DOG_WALKING  # noqa: E402
from dogwalk_policies.learned import algo_class, normalize_observation  # noqa: E402
from dogwalk_policies.spec import RANDOM  # noqa: E402
from tests.helpers import episode, write_short_scenario  # noqa: E402

PARTNERS = {"dog_walking": DOG_WALKING, "ibvs": IBVS, "random": RANDOM}


# ----------------------------------------------------------------------------- the batched VecEnv
@pytest.mark.parametrize("partner", [DOG_WALKING, IBVS])
def test_vec_env_equals_single_envs_across_auto_resets(partner):
    """Tanks end at different times and restart; the partner's per-tank state (timers, lambda) must
    start afresh in each new episode, so every step equals a single env with a fresh partner."""
    tanks = [load("case3").replace(time_limit=2.5), load("case1").replace(time_limit=4.0),
             load("case2").replace(time_limit=6.1)]
    venv = DogWalkVecEnv(3, learner="auv", partner=partner, scenario=tanks)
    venv.seed(7)
    obs = venv.reset()
    singles = [dogwalk_env.parallel_env(scenario=t) for t in tanks]
    partners = [partner.make(e) for e in singles]
    raw = []
    for i, (e, p) in enumerate(zip(singles, partners)):
        raw.append(e.reset(seed=tank_seed(7, i))[0])
        p.reset(0)
    space = singles[0].observation_space("auv")
    lo, span = space.low.astype(np.float64), (space.high - space.low).astype(np.float64)
    rng = np.random.default_rng(0)
    resets = [0, 0, 0]
    for _ in range(130):  # step cap: every tank restarts at least twice
        for i in range(3):
            np.testing.assert_array_equal(obs[i], normalize_observation(raw[i]["auv"], lo, span))
        learner = rng.uniform(-0.3, 0.3, (3, 6)).astype(np.float32)
        obs, _, dones, infos = venv.step(learner)
        for i, (e, p) in enumerate(zip(singles, partners)):
            act = {"auv": learner[i], "asv": p.act({"asv": raw[i]["asv"]})["asv"]}
            raw[i] = e.step(act)[0]
            assert bool(dones[i]) == (not e.agents)
            if dones[i]:
                np.testing.assert_array_equal(infos[i]["terminal_observation"],
                                              normalize_observation(raw[i]["auv"], lo, span))
                raw[i] = e.reset()[0]
                p.reset(0)
                resets[i] += 1
    assert min(resets) >= 2


def test_vec_env_normalises_each_tank_with_its_own_bounds():
    """Tanks of different sizes (the ASV's pose, waypoint and target bounds follow the tank): each row is
    normalised as SingleAgentEnv in that tank would, not with tank 0's bounds (which saturated the 12 m tank)."""
    tanks = [load("case1").replace(time_limit=3.0), load("obscured_tank").replace(time_limit=3.0)]
    venv = DogWalkVecEnv(2, learner="asv", partner=DOG_WALKING, scenario=tanks)
    venv.seed(3)
    obs = venv.reset()
    singles = [dogwalk_env.parallel_env(scenario=t) for t in tanks]
    partners = [DOG_WALKING.make(e) for e in singles]
    raw = [e.reset(seed=tank_seed(3, i))[0] for i, e in enumerate(singles)]
    for p in partners:
        p.reset(0)
    bounds = [(e.observation_space("asv").low.astype(np.float64),
               (e.observation_space("asv").high - e.observation_space("asv").low).astype(np.float64)) for e in singles]
    assert not np.array_equal(bounds[0][1], bounds[1][1])
    rng = np.random.default_rng(1)
    for _ in range(40):  # past both tanks' ends and restarts
        for i in range(2):
            np.testing.assert_array_equal(obs[i], normalize_observation(raw[i]["asv"], *bounds[i]))
        learner = rng.uniform(-0.5, 0.5, (2, 3)).astype(np.float32)
        obs, _, dones, infos = venv.step(learner)
        for i, (e, p) in enumerate(zip(singles, partners)):
            raw[i] = e.step({"asv": learner[i], "auv": p.act({"auv": raw[i]["auv"]})["auv"]})[0]
            if dones[i]:
                np.testing.assert_array_equal(infos[i]["terminal_observation"],
                                              normalize_observation(raw[i]["asv"], *bounds[i]))
                raw[i] = e.reset()[0]
                p.reset(0)


def test_vec_env_conventions_and_ppo_smoke(tmp_path, monkeypatch):
    """SB3 conventions: a time-limit end is a truncation with the terminal observation; PPO learns on it."""
    from stable_baselines3 import PPO

    sc = load("empty").replace(time_limit=1.0)
    venv = DogWalkVecEnv(4, learner="auv", scenario=sc, sensor_noise=True)
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (4, AUV_OBSERVATION.size) and obs.dtype == np.float32
    assert venv.observation_space.contains(obs[0])
    for step in range(1, 100):  # step cap
        venv.step_async(np.zeros((4, 6), np.float32))
        obs, rew, dones, infos = venv.step_wait()
        assert rew.shape == (4,) and dones.shape == (4,) and len(infos) == 4
        if dones.any():
            break
    assert step == 10 and dones.all()
    assert all(info["TimeLimit.truncated"] and info["outcome"] == "timeout" for info in infos)
    assert infos[0]["terminal_observation"].shape == (AUV_OBSERVATION.size,)
    venv = DogWalkVecEnv(4, learner="auv", partner=RANDOM, scenario="case1", seed=0)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path))  # SB3's default logger folder, kept out of the temp dir
    model.learn(256)
    assert model.num_timesteps == 256


def test_vec_env_rejects_actions_of_the_wrong_shape():
    venv = DogWalkVecEnv(4, learner="asv", scenario="case1")
    venv.reset()
    for shape in [(3, 4), (12,), (2, 6), (4, 3, 1)]:
        with pytest.raises(ValueError, match=r"\(4, 3\)"):
            venv.step_async(np.zeros(shape, np.float32))
    venv.step(np.zeros((4, 3), np.float32))  # the exact shape steps


@pytest.mark.parametrize("agent, partner", [("auv", "dog_walking"), ("asv", "dog_walking"), ("auv", "random")])
def test_wrapper_passes_gymnasium_and_sb3_checkers(agent, partner):
    check_env(SingleAgentEnv(agent=agent, partner=PARTNERS[partner], scenario="random"), skip_render_check=True)
    sb3_check_env(SingleAgentEnv(agent=agent, partner=PARTNERS[partner], scenario="case1"), warn=True)


def test_vec_env_passes_sb3s_vec_env_checks():
    from stable_baselines3.common.vec_env import VecCheckNan

    venv = VecCheckNan(DogWalkVecEnv(3, learner="auv", scenario="random", sensor_noise=True, seed=1), raise_exception=True)
    obs = venv.reset()
    assert obs.shape == (3, AUV_OBSERVATION.size) and np.all(np.abs(obs) <= 1.0)
    for _ in range(20):
        obs, rewards, dones, infos = venv.step(np.zeros((3, 6), np.float32))
    assert rewards.dtype == np.float32 and dones.dtype == bool and len(infos) == 3


def test_wrapper_observation_is_the_learners_own_normalised_reading():
    env = SingleAgentEnv(agent="auv", partner=DOG_WALKING, scenario="case1")
    obs, info = env.reset(seed=0)
    raw_space = env.par_env.observation_space("auv")
    assert obs.shape == raw_space.shape and np.all(np.abs(obs) <= 1.0)
    fields = env.par_env.observation_fields("auv")
    # Depth 1.5 m in [0, 2.5] maps to 2 * 1.5 / 2.5 - 1 = 0.2.
    assert obs[fields["depth"]][0] == pytest.approx(0.2, abs=1e-6)
    assert "true_pose" in info  # infos are for analysis; the observation stays sensor-only


def _stepper(vec_cls):
    fns = [lambda: SingleAgentEnv(agent="auv", partner=DOG_WALKING, scenario="case1") for _ in range(2)]
    venv = vec_cls(fns)
    venv.seed(0)
    obs = venv.reset()
    for _ in range(20):
        obs, rewards, dones, infos = venv.step(np.zeros((2, 6), np.float32))
    venv.close()
    return obs, rewards


def test_wrapper_in_dummy_and_subproc_vec_envs_agree():
    a = _stepper(DummyVecEnv)
    b = _stepper(SubprocVecEnv)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_allclose(a[1], b[1], rtol=1e-6)  # DummyVecEnv buffers rewards as float32


@pytest.mark.slow
def test_training_run_saves_reloads_resumes_and_evaluates(tmp_path, monkeypatch):
    short = write_short_scenario(tmp_path, 8.0, base="case1")
    out = tmp_path / "run"
    config = TrainConfig(agent="auv", algo="ppo", scenarios=(str(short),), timesteps=2048, n_envs=4, n_steps=128,
                         batch_size=64, eval_every=1024, eval_episodes=2, out=str(out), seed=3)
    temp = tmp_path / "temp"  # where SB3's default logger would make an empty SB3-<time> folder per learn()
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    train(config)
    assert list(temp.glob("SB3-*")) == []
    for name in ("config.json", "model.zip", "learning_curve.csv", "learning_curve.png"):
        assert (out / name).exists(), name
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [1024, 2048]
    assert json.loads((out / "config.json").read_text())["partner"] == "dog_walking"
    fields = json.loads((out / "observation_fields.json").read_text())  # what the model reads, by name
    assert fields["auv"] == list(AUV_OBSERVATION.names) and fields["auv"][-3:] == ["tag_age", "sonar_sectors", "dvl_velocity"]

    train(TrainConfig(timesteps=3072), resume=out)
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows][-1] == 3072
    assert float(rows[-1]["wall_s"]) >= float(rows[1]["wall_s"])
    assert (out / "checkpoints" / "step_3072.zip").exists()

    # model.zip is the model that the last curve row evaluated: reloaded, it scores exactly that row.
    model = algo_class("ppo").load(out / "model.zip", device="cpu")
    again = evaluate_model(model, config, 2, DOG_WALKING)
    assert again["eval_return"] == pytest.approx(float(rows[-1]["eval_return"]), abs=1e-9)
    assert again["eval_length"] == float(rows[-1]["eval_length"])
    assert again["eval_success_rate"] == float(rows[-1]["eval_success_rate"])
    # Training moved the policy: the first checkpoint and the last act differently on one observation.
    first = algo_class("ppo").load(out / "checkpoints" / "step_1024.zip", device="cpu")
    probe = np.linspace(-1, 1, AUV_OBSERVATION.size, dtype=np.float32)
    assert not np.array_equal(first.predict(probe, deterministic=True)[0], model.predict(probe, deterministic=True)[0])
    result = episode(str(out / "model.zip"), str(short), seed=0)
    assert result.policy.startswith("learned:") and len(result.times) > 1


def test_train_config_validation_names_the_field():
    with pytest.raises(ValueError, match="algo"):
        TrainConfig(algo="dqn")
    with pytest.raises(ValueError, match="timesteps"):
        TrainConfig(timesteps=0)
    with pytest.raises(ValueError, match="unknown TrainConfig field"):
        TrainConfig.from_json({"agnt": "auv"})
    with pytest.raises(ValueError, match="vec_env"):
        TrainConfig(vec_env="ray")
    with pytest.raises(ValueError, match="random tanks or named scenarios"):
        TrainConfig(scenarios=("random", "case1"))
    with pytest.raises(ValueError, match="partner spec 'ibvs' does not match"):
        train(TrainConfig(out="/nonexistent/never"), partner=IBVS)


def test_dogwalk_train_cli_end_to_end(tmp_path):
    import subprocess
    import sys

    short = write_short_scenario(tmp_path, 5.0)
    out = tmp_path / "cli_run"
    cmd = [sys.executable, "-m", "dogwalk", "train", "--agent", "auv", "--scenario", str(short), "--timesteps",
           "512", "--envs", "2", "--eval-every", "256", "--eval-episodes", "1", "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (out / "model.zip").exists() and (out / "learning_curve.csv").exists()
    # 512 steps are a quarter of PPO's 1024 x 2 rollout, which SB3 learns whole: said, not done silently.
    assert "--timesteps 512 trains 2048" in done.stderr
    assert "--eval-every 256 evaluates once per update" in done.stderr  # likewise its evaluations
    evaluate = subprocess.run([sys.executable, "-m", "dogwalk", "evaluate", "--policy", str(out / "model.zip"),
                               "--scenario", str(short)], capture_output=True, text=True, timeout=300)
    assert evaluate.returncode == 0, evaluate.stderr
    assert "model.zip" in evaluate.stdout
    bad = subprocess.run([sys.executable, "-m", "dogwalk", "train", "--partner", "nobody", "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and "unknown partner 'nobody'" in bad.stderr


def test_sac_trains_saves_and_reloads(tmp_path):
    short = write_short_scenario(tmp_path, 5.0)
    out = train(TrainConfig(agent="asv", algo="sac", scenarios=(short,), timesteps=400, n_envs=1, eval_every=200,
                            eval_episodes=1, batch_size=64, out=str(tmp_path / "sac")))
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [200, 400]
    result = episode(str(out / "model.zip"), short, seed=0)
    assert result.policy.startswith("learned:") and result.time_s > 0
