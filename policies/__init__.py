"""dogwalk_policies: the robots' controllers (the floor above the simulator, :mod:`dogwalk_env`).

Controllers read their own robot's observation only. Installed from the repository's ``policies/``
folder under this name. Modules: :mod:`~dogwalk_policies.base` (the controller interface),
:mod:`~dogwalk_policies.spec` (a named policy in its single and batched forms),
:mod:`~dogwalk_policies.dog_walking` (the paper's controllers), :mod:`~dogwalk_policies.batched` (the same
over N tanks), :mod:`~dogwalk_policies.kernels` and :mod:`~dogwalk_policies.blocks` (their compiled
building blocks), :mod:`~dogwalk_policies.learned` (a trained SB3 model as a controller),
:mod:`~dogwalk_policies.runner` (the one episode runner).
"""
