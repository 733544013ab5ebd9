"""Single-agent wrapper conformance and a CI-sized SB3 training run (train, save, reload, resume, evaluate)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_checker import check_env as sb3_check_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv  # noqa: E402

from baselines.rl import TrainConfig, train  # noqa: E402
from conftest import write_short_scenario  # noqa: E402
from dogwalk_env.single_agent import SingleAgentEnv  # noqa: E402
from policies.rollout import rollout  # noqa: E402


@pytest.mark.parametrize("agent, partner", [("auv", "dog_walking"), ("asv", "dog_walking"), ("auv", "random")])
def test_wrapper_passes_gymnasium_and_sb3_checkers(agent, partner):
    check_env(SingleAgentEnv(agent=agent, partner=partner, scenario="random"), skip_render_check=True)
    sb3_check_env(SingleAgentEnv(agent=agent, partner=partner, scenario="case1"), warn=True)


def test_wrapper_observation_is_the_learners_own_normalised_reading():
    env = SingleAgentEnv(agent="auv", partner="dog_walking", scenario="case1")
    obs, info = env.reset(seed=0)
    raw_space = env.par_env.observation_space("auv")
    assert obs.shape == raw_space.shape and np.all(np.abs(obs) <= 1.0)
    fields = env.par_env.observation_fields("auv")
    # Depth 1.5 m in [0, 2.5] maps to 2 * 1.5 / 2.5 - 1 = 0.2.
    assert obs[fields["depth"]][0] == pytest.approx(0.2, abs=1e-6)
    assert "true_pose" in info  # infos are for analysis; the observation stays sensor-only


def _stepper(vec_cls):
    fns = [lambda: SingleAgentEnv(agent="auv", partner="dog_walking", scenario="case1") for _ in range(2)]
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
def test_training_run_saves_reloads_resumes_and_evaluates(tmp_path):
    short = write_short_scenario(tmp_path, 8.0, base="case1")
    out = tmp_path / "run"
    config = TrainConfig(agent="auv", algo="ppo", scenarios=(str(short),), timesteps=2048, n_envs=2, n_steps=256,
                         batch_size=64, eval_every=1024, eval_episodes=1, out=str(out), seed=3)
    train(config)
    for name in ("config.json", "model.zip", "learning_curve.csv", "learning_curve.png"):
        assert (out / name).exists(), name
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [1024, 2048]
    assert json.loads((out / "config.json").read_text())["partner"] == "dog_walking"

    train(TrainConfig(timesteps=3072), resume=out)
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows][-1] == 3072
    assert float(rows[-1]["wall_s"]) >= float(rows[1]["wall_s"])
    assert (out / "checkpoints" / "step_3072.zip").exists()

    result = rollout(str(out / "model.zip"), str(short), seed=0)
    assert result.outcome in ("success", "collision", "formation_broken", "timeout")
    assert result.policy.startswith("learned:")


def test_train_config_validation_names_the_field():
    with pytest.raises(ValueError, match="algo"):
        TrainConfig(algo="dqn")
    with pytest.raises(ValueError, match="timesteps"):
        TrainConfig(timesteps=0)
    with pytest.raises(ValueError, match="unknown TrainConfig field"):
        TrainConfig.from_json({"agnt": "auv"})


def test_dogwalk_train_cli_end_to_end(tmp_path):
    import subprocess
    import sys

    short = write_short_scenario(tmp_path, 5.0)
    out = tmp_path / "cli_run"
    cmd = [sys.executable, "-m", "dogwalk_env", "train", "--agent", "auv", "--scenario", str(short), "--timesteps",
           "512", "--envs", "1", "--eval-every", "256", "--eval-episodes", "1", "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (out / "model.zip").exists() and (out / "learning_curve.csv").exists()
    evaluate = subprocess.run([sys.executable, "-m", "dogwalk_env", "evaluate", "--policy", str(out / "model.zip"),
                               "--scenario", str(short)], capture_output=True, text=True, timeout=300)
    assert evaluate.returncode == 0, evaluate.stderr
    assert "model.zip" in evaluate.stdout
    bad = subprocess.run([sys.executable, "-m", "dogwalk_env", "train", "--partner", "nobody", "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and "unknown partner 'nobody'" in bad.stderr


def test_sac_trains_saves_and_reloads(tmp_path):
    short = write_short_scenario(tmp_path, 5.0)
    out = train(TrainConfig(agent="asv", algo="sac", scenarios=(short,), timesteps=400, n_envs=1, eval_every=200,
                            eval_episodes=1, batch_size=64, out=str(tmp_path / "sac")))
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [200, 400]
    result = rollout(str(out / "model.zip"), short, seed=0)
    assert result.policy.startswith("learned:") and result.time_s > 0
