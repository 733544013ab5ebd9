"""What a controller change does tank by tank (docs/controllers.md, Round 8): the outcome of every training
tank under the defaults and under ``--set``, how many go from each outcome to each other, and for the
successes lost, how far ahead of its launch point (along its launch heading) the AUV ever got. Training
family only (seed 0, ``random``, tanks 0-499 or ``--first``, honest, no noise); the poses are ground
truth, read for this diagnosis only.
``python benchmarks/launch_outcomes.py --set launch_clearance=0.6`` (about 30 s).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.runner import run_episodes
from common import training_tanks  # benchmarks/ is on the path

STEPS, AHEAD = 1300, 0.6  # the longest episode (120 s at 10 Hz, with margin); the distance reported (m)


def _run(cfg: DogWalkingConfig, tanks: list, seeds: list[int]) -> tuple[list[str], np.ndarray]:
    """(outcome per tank, the AUV's farthest distance ahead of its launch point along its launch heading)."""
    ahead = np.full(len(tanks), -np.inf)
    x0 = np.array([[t.auv.x, t.auv.y] for t in tanks])
    heading = np.array([[np.cos(t.auv.yaw), np.sin(t.auv.yaw)] for t in tanks])

    def observer(env, pol, t, infos) -> None:
        if t > 0:
            pose = np.asarray(infos["true_pose"]["auv"])[:, :2]
            live = np.asarray(infos["outcome"]) < 0
            along = np.sum((pose - x0) * heading, axis=1)
            ahead[live] = np.maximum(ahead[live], along[live])

    results = run_episodes(dog_walking_spec(cfg), tanks, seeds, observer=observer, env_kwargs={"preset": "honest"})
    return [r.outcome for r in results], ahead


def main() -> None:
    changes, seeds, tanks = training_tanks(__doc__.splitlines()[0])
    before, _ = _run(DogWalkingConfig(), tanks, seeds)
    after, ahead = _run(DogWalkingConfig().replace(**changes), tanks, seeds)
    for (a, b), k in sorted(Counter(zip(before, after)).items()):
        print(f"{a:>16s} -> {b:<16s} {k}")
    lost = [i for i, (a, b) in enumerate(zip(before, after)) if a == "success" and b == "timeout"]
    near = sum(ahead[i] < AHEAD for i in lost)
    print(f"successes that became timeouts: {len(lost)}, of them never {AHEAD} m ahead of the launch point: {near}")


if __name__ == "__main__":
    main()
