"""Dog walking's obstacle collisions on the training family (seed 0, ``random``, honest, no noise), read
from the AUV's own observations (docs/controllers.md, Round 3): was the hit obstacle in the sonar's fan
at the end, and did a ``sonar_sectors`` sector show a return within 1 m that ``sonar_range`` (the
nearest) did not, in the last 3 s? ``python benchmarks/collision_sectors.py`` (about 10 s)."""
import numpy as np
from dogwalk.families import random_tank
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.runner import run_episodes
tanks = [random_tank(0, i, (1, 3)) for i in range(500)]
res = run_episodes(dog_walking_spec(), tanks, list(range(500)), keep_trace=[True] * 500, env_kwargs={"preset": "honest"})
n = in_fan = hidden = 0
last_near = []
for r in res:
    if r.outcome != "collision" or r.collision_with.get("auv") != "obstacle":
        continue
    n += 1
    f, o = r.fields["auv"], r.observations["auv"]
    sec = o[-30:, f["sonar_sectors"]]
    d_o = o[-30:, f["sonar_range"]].ravel()
    last_near.append(float(d_o[-1]))
    in_fan += d_o[-1] < 0.35
    # a second return: a sector within 1 m whose reading is > d_o + 0.3 (not the nearest return's own spread)
    hidden += bool(np.any((sec < 1.0) & (sec > d_o[:, None] + 0.3)))
print(f"obstacle collisions {n}; nearest return < 0.35 m at the hit (in the fan) {in_fan}; "
      f"a second return within 1 m in the last 3 s {hidden}")
print("d_O at the hit, quartiles", np.percentile(last_near, [25, 50, 75]).round(2))
