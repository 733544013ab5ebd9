"""Where the 1-3 obstacle timeouts stand (docs/controllers.md, Round 15): for each training tank that times
out, what the pair does in its last 30 s and whether lambda points to the side of the obstacle nearest
the AUV at the time limit (going round it the long way). Training family only (seed 0, ``random``,
tanks 0-499 or ``--first``, honest, no noise); poses and obstacles are ground truth, read for this
diagnosis only. ``python benchmarks/timeout_sides.py --set lambda_room=0`` (the paper's lambda rule,
about 20 s).
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.runner import run_episodes
from common import training_tanks  # benchmarks/ is on the path

STEPS, LAST = 1202, 300  # the 120 s limit at 10 Hz, with margin; the last 30 s


def main() -> None:
    changes, seeds, tanks = training_tanks(__doc__.splitlines()[0])
    cfg = DogWalkingConfig().replace(**changes)
    n = len(tanks)
    pose = np.full((STEPS, n, 3), np.nan)  # AUV x, y, yaw
    lam, avoiding = np.zeros((STEPS, n)), np.zeros((STEPS, n))

    def observer(env, pol, t, infos) -> None:
        if 0 < t < STEPS:
            pose[t] = np.asarray(infos["true_pose"]["auv"])[:, [0, 1, 5]]
            rec = pol.controllers["auv"].rec
            lam[t], avoiding[t] = rec[:, 1], rec[:, 3]

    results = run_episodes(dog_walking_spec(cfg), tanks, seeds, observer=observer, env_kwargs={"preset": "honest"})
    print(dict(Counter(r.outcome for r in results)), "of", n, "tanks", changes or "(defaults)")
    sides, near, moved, busy, home = Counter(), [], [], [], 0
    for i, r in enumerate(results):
        if r.outcome != "timeout":
            continue
        end = round(r.time_s / 0.1)  # the last control step's row
        x, y, yaw = pose[end, i]
        nearest = min(tanks[i].obstacles, key=lambda o: o.footprint_distance(x, y))
        side = math.sin(math.atan2(nearest.y - y, nearest.x - x) - yaw)  # > 0: the obstacle's centre on the left
        sides["toward" if side * lam[end, i] > 0.0 else "away"] += 1
        near.append(nearest.footprint_distance(x, y))
        moved.append(math.hypot(*(pose[end, i, :2] - pose[end - LAST, i, :2])))
        busy.append(avoiding[end - LAST:end, i].mean())
        home += math.hypot(x - tanks[i].auv.x, y - tanks[i].auv.y) < 1.0
    k = sum(sides.values())
    print(f"timeouts {k}: lambda toward the nearest obstacle's side {sides['toward']}, away {sides['away']}; "
          f"within 1 m of the launch point {home}")
    print(f"last 30 s: avoiding (median share of steps) {np.median(busy):.2f}; nearest obstacle (median) "
          f"{np.median(near):.2f} m; moved < 0.2 m {np.mean(np.array(moved) < 0.2):.2f}")


if __name__ == "__main__":
    main()
