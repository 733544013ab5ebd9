"""How the batched engine's threads wait: passive, so a busy machine does not slow them tenfold.

The batch kernels run a ``numba.prange`` loop on numba's default (OpenMP) threading layer. GNU OpenMP's
worker threads spin after each parallel region by default; when the machine is busy (another process,
or torch's own OpenMP runtime in the same process during training) the spinning threads take the cores
the working ones need. Measured on the 2-core development VM under load (load average 7-10):

* ``dogwalk evaluate --scenario random:1 --episodes 500`` beside a second one: 75 s spinning, 18 s
  passive, 21 s on numba's workqueue layer;
* SB3 PPO on ``DogWalkVecEnv`` (8 tanks): 670 timesteps/s spinning, 4,600-4,900 passive, 445 on the
  workqueue layer.

So the package asks OpenMP to wait passively (``OMP_WAIT_POLICY=PASSIVE``) unless the user has chosen a
policy, and no longer switches numba's threading layer for the whole process (the workqueue layer
aborted a process that stepped two batched envs from two threads). The setting must be in the
environment before an OpenMP runtime starts, so :mod:`dogwalk_env` applies it on import.
"""

from __future__ import annotations

import os

#: The OpenMP wait policy the package sets when the user has set none.
WAIT_POLICY = "PASSIVE"


def apply_wait_policy() -> str:
    """Set ``OMP_WAIT_POLICY`` to passive unless it is set; returns the policy in force."""
    return os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)
