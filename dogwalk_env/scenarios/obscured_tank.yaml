# Paper Section VI-C, navigation in an obscured tank: obstacles A (small), B (large, LEFT of the path),
# C (small) and D (large, RIGHT of the path), met in that order along a planned surface path.
# Tank 12 m x 6 m x 2.5 m. Z-shaped path (left/right are relative to each leg's direction of travel):
#   leg 1  (0.9, 4.4) -> (8.0, 4.4)  heading +x: left = +y, the wall y = 6 is 1.6 m away (as in Case 3)
#   leg 2  (8.0, 4.4) -> (8.0, 1.6)  heading -y: left = +x, both sides roomy
#   leg 3  (8.0, 1.6) -> (11.1, 1.6) heading +x: right = -y, the wall y = 0 is 1.6 m away
# Arc length along the path: A 1.9 m, B 5.0 m, C 8.5 m, D 11.6 m (>= 3.0 m apart), target 13.0 m.
#   A: like Case 1, 0.25 m right of leg 1: avoiding left (initial lambda = 1) is a short detour.
#   B: like Case 3, 0.35 m left of leg 1: passing left needs the AUV at y >= 5.667, 0.33 m from the wall,
#      so the ASV's Level 2 cue must flip lambda to -1 (right, roomy).
#   C: mirror of Case 1, 0.25 m left of leg 2: with lambda = -1 (set at B) the short detour is to the
#      right (-x, 0.32 m); the left detour (0.82 m) is also open.
#   D: like Case 2, 0.35 m right of leg 3: only the left pass (y >= 2.167) is open; passing right would need
#      y <= 0.333, through the wall, so if lambda is still -1 the ASV must flip it back with Level 2.
# All obstacles are submerged (the ASV passes over them). Start and waypoints are >= 0.9 m from walls.
name: obscured_tank
description: >-
  Obscured tank (paper Section VI-C): 12 m x 6 m x 2.5 m tank, Z-shaped surface path with obstacles
  A (small, right of leg 1), B (large, left of leg 1, near the left wall like Case 3), C (small, left of
  leg 2) and D (large, right of leg 3 near the right wall, like Case 2). Reaching the target needs
  Levels 0, 1 and 2.
tank: {length: 12.0, width: 6.0, depth: 2.5}
obstacles:
  - {shape: cylinder, x: 2.8, y: 4.15, radius: 0.2, z_min: -2.5, z_max: -0.9}   # A: small, right of leg 1
  - {shape: cylinder, x: 5.9, y: 4.75, radius: 0.55, z_min: -2.5, z_max: -0.6}  # B: large, left of leg 1
  - {shape: cylinder, x: 8.25, y: 3.0, radius: 0.2, z_min: -2.5, z_max: -0.9}   # C: small, left of leg 2
  - {shape: cylinder, x: 9.6, y: 1.25, radius: 0.55, z_min: -2.5, z_max: -0.6}  # D: large, right of leg 3
asv: {x: 0.9, y: 4.4, yaw: 0.0}
auv: {x: 0.9, y: 4.4, z: -1.5, yaw: 0.0}
path: [[8.0, 4.4], [8.0, 1.6], [11.1, 1.6]]
time_limit: 300.0
current: [0.0, 0.0, 0.0]
