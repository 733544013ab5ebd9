"""Threading (issue 14 item 8): no process-wide layer switch, two batched envs stepped from two threads
at once work and equal the sequential run, and OpenMP waits passively unless the user chose."""

from __future__ import annotations

import subprocess
import sys

import numba
import pytest

CODE = """
import threading, numpy as np
from dogwalk_env.batched import BatchedDogWalkEnv

def run(seed, out):
    env = BatchedDogWalkEnv(64, scenario="random", sensor_noise=True, seed=seed)
    obs, _ = env.reset()
    rng = np.random.default_rng(seed)
    total = 0.0
    for _ in range(150):  # step cap
        acts = {a: rng.uniform(-1, 1, (64, env.action_space(a).shape[0])).astype(np.float32) for a in env.possible_agents}
        obs, rew, *_ = env.step(acts)
        total += float(rew["asv"].sum())
    out[seed] = (total, obs["auv"].copy())

together, alone = {}, {}
threads = [threading.Thread(target=run, args=(s, together)) for s in (1, 2)]
[t.start() for t in threads]
[t.join() for t in threads]
for s in (1, 2):
    run(s, alone)
print(all(together[s][0] == alone[s][0] and np.array_equal(together[s][1], alone[s][1]) for s in (1, 2)))
"""


def test_two_threads_stepping_two_batched_envs() -> None:
    """Used to abort the process (rc 134, 'workqueue threading layer is terminating') once a VecEnv had
    switched the layer; runs in a subprocess so an abort fails the test instead of the run."""
    pytest.importorskip("stable_baselines3")
    code = "from dogwalk_baselines.rl.vec_env import DogWalkVecEnv; DogWalkVecEnv(2, scenario='case1')\n" + CODE
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "True"


def test_building_a_vec_env_leaves_the_threading_layer_alone() -> None:
    pytest.importorskip("stable_baselines3")
    from dogwalk_baselines.rl.vec_env import DogWalkVecEnv

    before = numba.config.THREADING_LAYER
    DogWalkVecEnv(2, scenario="case1").close()
    assert numba.config.THREADING_LAYER == before


def test_building_the_rllib_env_leaves_the_threading_layer_alone() -> None:
    """The RLlib env switched the process to workqueue, which ran its sampling at about 0.7 of OpenMP's
    pace beside a passive OpenMP (38,000 vs 53,000 env-steps/s, benchmarks/bench_rllib.py)."""
    pytest.importorskip("ray.rllib")
    from dogwalk_baselines.rllib.env import BatchedDogWalkVectorEnv

    before = numba.config.THREADING_LAYER
    BatchedDogWalkVectorEnv(2, scenario="case1")
    assert numba.config.THREADING_LAYER == before


def test_openmp_waits_passively_unless_chosen() -> None:
    code = "import os; os.environ['OMP_WAIT_POLICY'] = 'ACTIVE'; import dogwalk_env; print(os.environ['OMP_WAIT_POLICY'])"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300).stdout.strip() == "ACTIVE"  # a user's choice is kept
    code = "import os; os.environ.pop('OMP_WAIT_POLICY', None); import dogwalk_env; print(os.environ['OMP_WAIT_POLICY'])"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300).stdout.strip() == "PASSIVE"
