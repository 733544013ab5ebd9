# Paper Section VI, Case 1: small obstacle on the RIGHT of the path (right of travel = -y side).
# The cylinder's edge (y = 1.95) is 0.05 m right of the path, inside the AUV's straight swept beam
# (|y - 2.0| <= 0.2875 m), so the AUV must avoid it. Passing LEFT (the initial lambda = 1) needs the AUV
# centre at y >= 1.75 + 0.2 + 0.367 = 2.317 (a 0.32 m detour); passing right needs y <= 1.183 (0.82 m).
# Expected (docs/paper.md outcome table): baseline and dog walking both reach the target; Level 1 pull at t ~ 11-17 s.
name: case1
description: >-
  Case 1 (paper Section VI): small cylinder (r = 0.2 m) right of the straight path y = 2.0, intersecting
  the AUV's straight-line swept hull; avoiding left (lambda = 1) is a short 0.32 m detour. Both the
  VET/IBVS baseline and dog walking should reach the target.
tank: {length: 5.0, width: 4.0, depth: 2.5}
obstacles:
  - {shape: cylinder, x: 2.5, y: 1.75, radius: 0.2, z_min: -2.5, z_max: -0.9}  # submerged: the ASV passes over
asv: {x: 0.6, y: 2.0, yaw: 0.0}
auv: {x: 0.6, y: 2.0, z: -1.5, yaw: 0.0}
path: [[4.4, 2.0]]
time_limit: 120.0
current: [0.0, 0.0, 0.0]
