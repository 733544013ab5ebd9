name: paper_ablation
description: >
  Which part of the hierarchy does the work: each dog walking mechanism switched off in turn, beside the
  full controller and the VET/IBVS baseline (dog walking with weighting, Algorithm I and lambda inference
  off), on the paper's tanks and on held-out random tanks, all with sensor noise.
episodes: 100
seed: 10000          # held-out tanks (S, i), far from the 0-499 any tuning used
families: [case1, case2, case3, obscured_tank, "random:1", "random:1-3"]
variants:
  - {name: dog walking, policy: dog_walking, env: {sensor_noise: true}}
  - {name: no weighting, policy: dog_walking, without: [weighting], env: {sensor_noise: true}}
  - {name: no Algorithm I, policy: dog_walking, without: [algorithm_i], env: {sensor_noise: true}}
  - {name: no lambda inference, policy: dog_walking, without: [lambda_inference], env: {sensor_noise: true}}
  - {name: no avoidance memory, policy: dog_walking, without: [avoidance_memory], env: {sensor_noise: true}}
  - {name: no formation constraint, policy: dog_walking, without: [formation_constraint], env: {sensor_noise: true}}
  - {name: IBVS baseline, policy: ibvs, env: {sensor_noise: true}}
