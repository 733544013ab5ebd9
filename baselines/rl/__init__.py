"""The RL training baselines: one robot learns with stable-baselines3, the other is scripted.

:mod:`~dogwalk_baselines.rl.vec_env` (an SB3 ``VecEnv`` over the batched engine, the training path),
:mod:`~dogwalk_baselines.rl.single_agent` (a Gymnasium view of one robot), :mod:`~dogwalk_baselines.rl.sb3`
(the trainer behind ``dogwalk train``). torch and stable-baselines3 come with the ``rl`` extra; importing
this package needs neither.
"""
