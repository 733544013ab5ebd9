name: sensitivity
description: >
  How sensitive the method is: one parameter at a time around the defaults (t_o, beta, d_wall_safe,
  the Omega_S size, sensor noise, a current along the tank, the camera's latency and frame rate), dog
  walking and the baseline, on held-out random single-obstacle tanks, in the env's default preset.
episodes: 100
seed: 10000
families: ["random:1"]
sweeps:
  - {parameter: config.t_o, values: [1.0, 2.0, 4.0, 8.0, 12.0], policies: [dog_walking, ibvs]}
  - {parameter: config.beta, values: [0.05, 0.1, 0.2, 0.4, 0.7], policies: [dog_walking, ibvs]}
  - {parameter: config.d_wall_safe, values: [0.8, 1.0, 1.2, 1.3, 1.5, 1.8], policies: [dog_walking, ibvs]}
  - {parameter: env.safe_area, values: [[0.25, 0.28], [0.3, 0.333], [0.375, 0.4166666666666667], [0.45, 0.5]],
     policies: [dog_walking, ibvs]}
  - {parameter: env.noise_scale, values: [0.0, 0.5, 1.0, 2.0, 4.0], policies: [dog_walking, ibvs],
     env: {sensor_noise: true}}
  - {parameter: env.current, values: [[-0.05, 0.0, 0.0], [0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.1, 0.0, 0.0]],
     policies: [dog_walking, ibvs]}
  - {parameter: env.camera_latency, values: [0.0, 0.1, 0.2, 0.4, 0.8], policies: [dog_walking, ibvs]}
  - {parameter: env.camera_rate_hz, values: [2.0, 2.5, 5.0, 10.0], policies: [dog_walking, ibvs]}
