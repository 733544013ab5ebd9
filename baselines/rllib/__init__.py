"""Both robots learn: IPPO and MAPPO on RLlib's new API stack, fed by the batched engine (``ray[rllib]``).

- :mod:`~dogwalk_baselines.rllib.env`: the task as RLlib multi-agent envs (one tank; N tanks per call).
- :mod:`~dogwalk_baselines.rllib.env_runner`: :class:`BatchedEnvRunner`, RLlib's multi-agent env runner
  sampling N tanks per compiled call.
- :mod:`~dogwalk_baselines.rllib.train`: ``dogwalk train --algo ippo|mappo``.

Nothing here is imported by the package itself: importing ``dogwalk_baselines.rllib`` needs no RLlib.
"""

#: Install hint for RLlib (its extra pins gymnasium 1.2.2; torch's CPU build first).
RLLIB_HINT = "pip install torch==2.13.0 && pip install \"ray[rllib]==2.60.0\""
