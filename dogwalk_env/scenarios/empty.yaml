# Empty tank (sanity check): no obstacles, so the AUV simply follows the ASV (Level 0 only).
# Tank 5 m x 4 m x 2.5 m as in the paper's single-obstacle cases (Section VI); straight path along y = 2.0.
name: empty
description: >-
  Empty 5 m x 4 m x 2.5 m tank with no obstacles: the ASV leads the AUV (held at z = -1.5 m) straight
  from (0.6, 2.0) to (4.4, 2.0). Checks formation keeping (Level 0) with nothing to avoid.
tank: {length: 5.0, width: 4.0, depth: 2.5}
obstacles: []
asv: {x: 0.6, y: 2.0, yaw: 0.0}
auv: {x: 0.6, y: 2.0, z: -1.5, yaw: 0.0}
path: [[4.4, 2.0]]
time_limit: 120.0
current: [0.0, 0.0, 0.0]
