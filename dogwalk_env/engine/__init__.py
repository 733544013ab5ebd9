"""The compiled engine: numba kernels over plain arrays laid out by :mod:`dogwalk_env.layout`.

- :mod:`~dogwalk_env.engine.tank`: one tank's control step (physics, sensing, observations, collisions).
- :mod:`~dogwalk_env.engine.scoring`: one tank's episode (rewards, formation timers, planner, episode end).
- :mod:`~dogwalk_env.engine.envstep`: one env step (and reset) of one tank: noise row, tank step, scoring.
- :mod:`~dogwalk_env.engine.batch`: N tanks per call (auto-reset, frozen tanks), thread-parallel.
- :mod:`~dogwalk_env.engine.structs`: the NamedTuples they pass.

The single env (:mod:`dogwalk_env.env`) and the batched env (:mod:`dogwalk_env.batched`) are the
Python fronts of these kernels; both step a tank with the same code (``envstep``).
"""
