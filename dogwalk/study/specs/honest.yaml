name: honest
description: >
  The issue-11 measurement: dog walking vs the VET/IBVS baseline on 500 held-out random tanks, single
  obstacle (random:1) and 1-3 obstacles (random), each in still water and with a random horizontal current
  per tank (+current: speed uniform in [0, 0.1] m/s, direction uniform, drawn from the tank's own stream so
  the obstacles and paths are those of the still-water family), under the honest preset and under ideal,
  each without sensor noise (the env default) and with it. Wilson 95% intervals.
episodes: 500
seed: 10000          # held-out tanks (S, i), far from the 0-499 any tuning used
families: ["random:1", "random:1+current", "random", "random+current"]
variants:
  - {name: dog walking (honest), policy: dog_walking, env: {preset: honest}}
  - {name: IBVS baseline (honest), policy: ibvs, env: {preset: honest}}
  - {name: dog walking (ideal), policy: dog_walking, env: {preset: ideal}}
  - {name: IBVS baseline (ideal), policy: ibvs, env: {preset: ideal}}
  - {name: "dog walking (honest, noise)", policy: dog_walking, env: {preset: honest, sensor_noise: true}}
  - {name: "IBVS baseline (honest, noise)", policy: ibvs, env: {preset: honest, sensor_noise: true}}
  - {name: "dog walking (ideal, noise)", policy: dog_walking, env: {preset: ideal, sensor_noise: true}}
  - {name: "IBVS baseline (ideal, noise)", policy: ibvs, env: {preset: ideal, sensor_noise: true}}
