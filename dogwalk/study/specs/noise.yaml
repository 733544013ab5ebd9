name: noise
description: >
  Robustness to sensor noise: every noise level (pixels, tag yaw and dropout, sonar, LiDAR, IMU, depth)
  scaled together from none to 8x the defaults, dog walking and the baseline, on the paper's tanks and
  held-out random single-obstacle tanks.
episodes: 50
seed: 10000
families: [case1, case2, case3, obscured_tank, "random:1"]
sweeps:
  - {parameter: env.noise_scale, values: [0.0, 0.5, 1.0, 2.0, 4.0, 8.0], policies: [dog_walking, ibvs],
     env: {sensor_noise: true}}
