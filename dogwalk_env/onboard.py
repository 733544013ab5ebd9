"""The onboard velocity estimates of the "honest" preset (compiled): what each robot's velocity loop reads.

The sense step (``engine.tank.sense_into``) writes them into the state row's EST entries
(``layout.EST``: surge, sway, yaw rate in FRD, then the DVL's ping phase) and the next control step's
autopilot reads them, held over its substeps (``physics.actuation.MODE_VELOCITY_ESTIMATE`` and
``MODE_VELOCITY_DVL``). docs/model.md M9 gives the models and their sources.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from dogwalk_env.layout import (
    ASV,
    AUV,
    EST,
    N_DVL,
    N_DVL_DROPOUT,
    N_VELOCITY,
    NU,
    RATE_LIMIT,
    S_DVL,
    S_DVL_DROPOUT,
    S_DVL_NOISE,
    S_DVL_PING,
    S_SD_VEL,
    S_VELOCITY_FILTER,
    VELOCITY_LIMIT,
)


@nb.njit(cache=True)
def asv_velocity_estimate(state: np.ndarray, sp: np.ndarray, noise: np.ndarray, n: float, asv_vel: np.ndarray,
                          out: np.ndarray) -> None:
    """The ASV's LiDAR-localisation velocity (FLU u, v, r) into ``out`` [3] and the state row's EST.

    One scan per control step: the localisation's velocity (the truth plus ``velocity_noise``, ``n`` 1
    when noisy) enters a first-order low-pass, est += alpha (meas - est), alpha = 1 - exp(-dt / tau)
    (packed as ``velocity_filter``). ``asv_vel`` is the true FLU body velocity [6] of aux."""
    a = sp[S_VELOCITY_FILTER]
    sd = sp[S_SD_VEL]
    row = state[ASV]
    # FRD in the state row; FLU (v and r change sign, exactly) in the observation.
    prev = (row[EST], -row[EST + 1], -row[EST + 2])
    meas = (asv_vel[0] + n * noise[N_VELOCITY] * sd, asv_vel[1] + n * noise[N_VELOCITY + 1] * sd,
            asv_vel[5] + n * noise[N_VELOCITY + 2] * sd)
    for i in range(3):
        e = prev[i] + a * (meas[i] - prev[i])
        lim = RATE_LIMIT if i == 2 else VELOCITY_LIMIT
        out[i] = min(max(e, -lim), lim)
    row[EST], row[EST + 1], row[EST + 2] = out[0], -out[1], -out[2]


@nb.njit(cache=True)
def dvl_ping(state: np.ndarray, sp: np.ndarray, noise: np.ndarray, noisy: bool, out: np.ndarray) -> None:
    """The AUV's DVL (``EnvConfig.dvl``): on a ping, EST holds the bottom-track body velocity (FRD surge
    and sway, the truth plus ``dvl_noise``); between pings, and on a dropout, the last reading stays.
    ``out`` [2] gets the reading held after this step in FLU (surge, sway left; the AUV observation's
    ``dvl_velocity``, clipped to +-VELOCITY_LIMIT); without a DVL it is left as it is (zero).

    Pings come at ``dvl_rate_hz``: the phase in EST + 3 grows by rate * dt per control step and a ping
    fires when it reaches 1 (so at most one per step)."""
    if sp[S_DVL] < 0.5:
        return
    row = state[AUV]
    phase = row[EST + 3] + sp[S_DVL_PING]
    if phase >= 1.0:
        phase -= 1.0
        if not (noisy and noise[N_DVL_DROPOUT] < sp[S_DVL_DROPOUT]):
            n = 1.0 if noisy else 0.0
            row[EST] = row[NU] + n * noise[N_DVL] * sp[S_DVL_NOISE]
            row[EST + 1] = row[NU + 1] + n * noise[N_DVL + 1] * sp[S_DVL_NOISE]
    row[EST + 3] = min(phase, 1.0)
    out[0] = min(max(row[EST], -VELOCITY_LIMIT), VELOCITY_LIMIT)
    out[1] = min(max(-row[EST + 1], -VELOCITY_LIMIT), VELOCITY_LIMIT)
