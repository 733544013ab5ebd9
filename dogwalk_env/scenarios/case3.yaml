# Paper Section VI, Case 3: large obstacle on the LEFT of the path (left of travel = +y side), so the
# initial avoidance direction (lambda = 1, left) leads towards the left wall y = 4.0.
# Path y = 2.4; cylinder footprint y in [2.2, 3.3]. Passing LEFT needs the AUV centre at
# y >= 3.3 + 0.367 = 3.667, within 0.333 m of the wall (less than either hull's footprint radius), and
# drags the ASV towards that wall, which triggers the Level 2 yaw cue. Passing RIGHT needs
# y <= 2.2 - 0.367 = 1.833 (0.57 m detour), with 1.83 m of room to the right wall.
# Expected (docs/paper.md outcome table): baseline stuck; dog walking reaches the target (Level 1, then Level 2 flips
# lambda to -1: under the paper's lambda rule, lambda_room=0; with D22 the AUV goes right at its first avoidance).
name: case3
description: >-
  Case 3 (paper Section VI): large cylinder (r = 0.55 m) left of the straight path y = 2.4. Avoiding left
  (the initial lambda = 1) would put the AUV within ~0.33 m of the left wall; the ASV must flip the AUV's
  choice with the Level 2 yaw cue so it passes on the roomy right. The VET/IBVS baseline gets stuck.
tank: {length: 5.0, width: 4.0, depth: 2.5}
obstacles:
  - {shape: cylinder, x: 2.5, y: 2.75, radius: 0.55, z_min: -2.5, z_max: -0.6}
asv: {x: 0.6, y: 2.4, yaw: 0.0}
auv: {x: 0.6, y: 2.4, z: -1.5, yaw: 0.0}
path: [[4.4, 2.4]]
time_limit: 120.0
current: [0.0, 0.0, 0.0]
