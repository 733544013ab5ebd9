"""dogwalk_baselines: what dog walking is compared against and trained beside (above :mod:`dogwalk_policies`).

:mod:`~dogwalk_baselines.ibvs` is the VET/IBVS baseline; :mod:`dogwalk_baselines.rl` holds the RL
training baselines (Gymnasium / SB3 views of the env with a scripted partner, and the SB3 trainer),
:mod:`~dogwalk_baselines.rllib` both robots on RLlib, and :mod:`~dogwalk_baselines.ray_cluster` the check
of a ``--ray`` address (no Ray needed).
Installed from the repository's ``baselines/`` folder under this name.
"""
