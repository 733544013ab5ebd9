"""dogwalk: the application floor (the ``dogwalk`` command, evaluation, statistics, figures, training).

The only package that imports every floor below it: :mod:`dogwalk_env` (the simulator),
:mod:`dogwalk_policies` (the controllers) and :mod:`dogwalk_baselines` (the baseline and RL training).
Modules: :mod:`~dogwalk.registry` (policy names), :mod:`~dogwalk.families` (scenario values and random
families), :mod:`~dogwalk.evaluation`, :mod:`~dogwalk.stats`, :mod:`~dogwalk.plotting`, :mod:`~dogwalk.cli`.
"""
