name: paper_presets
description: >
  The paper's outcome table (baseline: case 1 success, cases 2 and 3 stuck; dog walking: all four succeed)
  under both presets: without noise (every episode of a built-in without noise is the same run, so read
  episode 0, seed 0) and with sensor noise over 5 seeds (episode i uses seed i).
episodes: 5
seed: 0
families: [case1, case2, case3, obscured_tank]
variants:
  - {name: dog walking (honest), policy: dog_walking, env: {preset: honest}}
  - {name: IBVS baseline (honest), policy: ibvs, env: {preset: honest}}
  - {name: "dog walking (honest, noise)", policy: dog_walking, env: {preset: honest, sensor_noise: true}}
  - {name: "IBVS baseline (honest, noise)", policy: ibvs, env: {preset: honest, sensor_noise: true}}
  - {name: dog walking (ideal), policy: dog_walking, env: {preset: ideal}}
  - {name: IBVS baseline (ideal), policy: ibvs, env: {preset: ideal}}
  - {name: "dog walking (ideal, noise)", policy: dog_walking, env: {preset: ideal, sensor_noise: true}}
  - {name: "IBVS baseline (ideal, noise)", policy: ibvs, env: {preset: ideal, sensor_noise: true}}
