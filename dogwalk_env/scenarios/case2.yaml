# Paper Section VI, Case 2: large obstacle on the RIGHT of the path (right of travel = -y side).
# The straight path y = 2.0 passes over the cylinder (footprint y in [1.1, 2.2]). Passing LEFT needs
# the AUV centre at y >= 1.65 + 0.55 + 0.367 = 2.567 (0.57 m detour, 1.07 m of wall room left over);
# passing right needs y <= 0.733 (1.27 m). The ASV, heading for the target, holds the AUV against the
# obstacle unless it yields (Level 1).
# Expected (docs/paper.md outcome table): baseline stuck; dog walking reaches the target using Level 1.
name: case2
description: >-
  Case 2 (paper Section VI): large cylinder (r = 0.55 m) right of the straight path y = 2.0, submerged
  (top at z = -0.6 m) so the ASV passes over it. The AUV must detour 0.57 m left, which needs the ASV to
  yield (Level 1); the VET/IBVS baseline gets stuck.
tank: {length: 5.0, width: 4.0, depth: 2.5}
obstacles:
  - {shape: cylinder, x: 2.5, y: 1.65, radius: 0.55, z_min: -2.5, z_max: -0.6}
asv: {x: 0.6, y: 2.0, yaw: 0.0}
auv: {x: 0.6, y: 2.0, z: -1.5, yaw: 0.0}
path: [[4.4, 2.0]]
time_limit: 120.0
current: [0.0, 0.0, 0.0]
