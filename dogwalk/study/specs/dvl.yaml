name: dvl
description: >
  What a DVL buys the honest AUV (docs/controllers.md, Round 20). Without one (the honest default, as a
  stock BlueROV2) the AUV pushes itself through the water by feed-forward and must estimate the current
  from its sonar (D16, D21) to dead-reckon its obstacle memory over the ground; with the optional DVL
  (EnvConfig dvl: closed-loop surge and sway on its noisy, dropping-out readings) it holds its commanded
  ground velocity and needs no estimate. Dog walking and the VET/IBVS baseline with and without a DVL on
  500 held-out random tanks per family, still water and a random current per tank, with sensor noise;
  dog walking also without noise. Wilson 95% intervals.
episodes: 500
seed: 10000          # held-out tanks (S, i), as the honest study's
families: ["random:1", "random:1+current", "random", "random+current"]
variants:
  - {name: "dog walking (honest, noise)", policy: dog_walking, env: {preset: honest, sensor_noise: true}}
  - {name: "dog walking (honest, DVL, noise)", policy: dog_walking,
     env: {preset: honest, dvl: true, sensor_noise: true}}
  - {name: "IBVS baseline (honest, noise)", policy: ibvs, env: {preset: honest, sensor_noise: true}}
  - {name: "IBVS baseline (honest, DVL, noise)", policy: ibvs, env: {preset: honest, dvl: true, sensor_noise: true}}
  - {name: dog walking (honest), policy: dog_walking, env: {preset: honest}}
  - {name: "dog walking (honest, DVL)", policy: dog_walking, env: {preset: honest, dvl: true}}
