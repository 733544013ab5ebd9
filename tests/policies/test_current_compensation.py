"""D20, the AUV steering over the ground in the current its sonar shows (docs/controllers.md, Round 12):
D16's fit counts a current only beyond its readings' own scatter, and the commands have the estimate
taken off before the feed-forward thrust.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_nav as KN
from dogwalk_policies.batched import auv_params
from dogwalk_policies.config import DogWalkingConfig
from tests.helpers import CONTROL_DT, SAFE_AREA, auv_at_rest
from tests.policies.test_current_estimate import feed

DT = CONTROL_DT
N = 400  # steps: 40 s of one surface dead ahead


def _ranges(closing: float, noise: float, seed: int = 0) -> np.ndarray:
    """A wall dead ahead closing at ``closing`` m/s, read with the sonar's Gaussian range noise (m)."""
    rng = np.random.default_rng(seed)
    return 3.5 - closing * DT * np.arange(1, N + 1) + rng.normal(0.0, noise, N)


@pytest.mark.parametrize("slope", [False, True])
def test_range_noise_alone_is_no_current_a_real_one_is_kept(slope: bool) -> None:
    """Holding still in still water, the sonar's 0.03 m range noise makes the first windows' fit wander by
    about 0.02 m/s, which the 0.01 m/s floor alone does not always stop; within two standard errors of its own
    readings' scatter it counts as none. A 0.05 m/s following current read through the same noise stands
    out of its scatter and is kept (a significance test, not a shrinkage). With the window's ends
    (Rounds 8-18) not one step of 20 runs counts a current; with D26's slope, whose readings scatter less
    (so the test by their scatter is looser), a brief one below 0.02 m/s is left in 1 % of the steps at
    most."""
    loose = [np.abs(feed(_ranges(0.0, 0.03, k), np.zeros(N), prior=0.5, floor=0.01, slope=slope)[0]).max()
             for k in range(20)]
    assert sum(x > 0.0 for x in loose) >= 5  # without D20's test some noise-only runs pass the floor
    counted = 0
    for k in range(20):
        est, _ = feed(_ranges(0.0, 0.03, k), np.zeros(N), prior=0.5, floor=0.01, sig=2.0, slope=slope)
        tail = np.abs(est[KN.CURRENT_WINDOW:])
        counted += int(np.count_nonzero(tail.max(axis=1)))
        assert tail.max() < 0.02
    assert counted == 0 if not slope else counted <= 0.01 * 20 * (N - KN.CURRENT_WINDOW)
    est, _ = feed(_ranges(0.25, 0.03), np.zeros(N), u=0.2, prior=0.5, floor=0.01, sig=2.0, slope=slope)
    assert est[-1, 0] == pytest.approx(0.05, abs=0.01 if not slope else 0.005)
    assert est[-1, 1] == pytest.approx(0.0, abs=1e-9)


def test_the_fits_sums_of_squares_are_kept() -> None:
    """D20's two extra sums: one reading per full window, and the sum of the readings' squares (the same
    current every window: 0.05^2 each)."""
    _, st = feed(3.0 - 0.25 * DT * np.arange(1, 201), np.zeros(200), u=0.2)
    n_read = 200 - KN.CURRENT_WINDOW + 1
    assert st[KN.C_READINGS] == n_read
    assert st[KN.C_MM] == pytest.approx(n_read * 0.05**2, rel=1e-6)
    assert st[KN.C_A11] == pytest.approx(n_read)


def _with_current(cfg: DogWalkingConfig, cx: float, cy: float) -> tuple[object, np.ndarray]:
    """An AUV controller at rest (nothing in view) whose fit holds 100 noise-free readings of the
    current (cx, cy) m/s in the frame it started in (its heading), and its observation."""
    ctrl, _, obs = auv_at_rest(cfg, sonar_range=4.0)
    row = ctrl._core.state[0]
    n = 100.0
    row[K.S_CUR + KN.C_A11], row[K.S_CUR + KN.C_A22] = n, n
    row[K.S_CUR + KN.C_B1], row[K.S_CUR + KN.C_B2] = n * cx, n * cy
    row[K.S_CUR + KN.C_MM], row[K.S_CUR + KN.C_READINGS] = n * (cx * cx + cy * cy), 2 * n
    return ctrl, obs


def test_the_command_has_the_current_taken_off() -> None:
    """At rest under a centred tag (V u = 0), a fitted current of (0.05, -0.03) m/s: with D20 the AUV
    commands (-0.05 / 0.5, 0.03 / 0.45), the thrust that holds it over the ground; at gain 0 nothing; at
    0.5 half of it. Heave, attitude and yaw are the same."""
    cfg = DogWalkingConfig(memory_push=0.0, launch_clearance=0.0)
    su, sv = cfg.auv_speed
    acts = {}
    for g in (0.0, 0.5, 1.0):
        ctrl, obs = _with_current(cfg.replace(current_compensation=g), 0.05, -0.03)
        acts[g] = np.asarray(ctrl.act(obs), dtype=np.float64)
        assert ctrl._core.state[0, K.S_CUR + KN.C_CX] == pytest.approx(0.05, rel=0.01)
    assert acts[0.0][:2] == pytest.approx((0.0, 0.0), abs=1e-6)
    assert acts[1.0][:2] == pytest.approx((-0.05 / su, 0.03 / sv), rel=0.02)
    assert acts[0.5][:2] == pytest.approx(0.5 * acts[1.0][:2], rel=1e-5)
    assert acts[1.0][2:] == pytest.approx(acts[0.0][2:], abs=1e-7)


def test_no_current_shown_no_change() -> None:
    """With the fit below its floor (or nothing fitted) D20 changes no command: while D16 shows no
    current the controller is bit for bit the one without D20."""
    cfg = DogWalkingConfig(memory_push=0.0, launch_clearance=0.0)
    on, obs = _with_current(cfg, 0.005, 0.0)
    off, _ = _with_current(cfg.replace(current_compensation=0.0), 0.005, 0.0)
    f = on.fields
    obs[f["tag_pixel"]] = (0.3, -0.2)  # the ASV's tag off centre: V u commands surge and sway
    for _ in range(10):
        a, b = on.act(obs), off.act(obs)
        assert np.array_equal(a, b) and np.any(a[:2] != 0.0)


def test_the_controller_gates_a_scattered_fit() -> None:
    """Through the controller: 100 readings averaging (0.02, 0) m/s but scattered by 0.1 m/s rms (their
    sum of squares): with current_z 2 that fit counts as no current and nothing is taken off the command;
    with current_z 0 it is a current of 0.02 m/s and it is."""
    cfg = DogWalkingConfig(memory_push=0.0, launch_clearance=0.0, current_floor=0.0)
    got = {}
    for z in (0.0, 2.0):
        ctrl, obs = _with_current(cfg.replace(current_z=z), 0.02, 0.0)
        row = ctrl._core.state[0]
        row[K.S_CUR + KN.C_MM] += 100.0 * 0.1**2  # the readings' scatter about their mean
        got[z] = (np.asarray(ctrl.act(obs), dtype=np.float64), ctrl._core.state[0, K.S_CUR + KN.C_CX])
    assert got[0.0][1] == pytest.approx(0.02, rel=0.02) and got[0.0][0][0] < -0.03
    assert got[2.0][1] == 0.0 and got[2.0][0][0] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("field,value", [("current_compensation", 1.5), ("current_compensation", -0.1),
                                         ("current_z", -1.0), ("current_z", math.nan)])
def test_config_rejects_bad_d20_values_naming_the_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field) as err:
        DogWalkingConfig(**{field: value})
    assert "\n" not in str(err.value)


def test_defaults_and_params_row() -> None:
    """Round 12's defaults, and the kernels' parameter row carries them where AUV_PARAMS says."""
    cfg = DogWalkingConfig()
    assert (cfg.current_compensation, cfg.current_z, cfg.current_prior) == (1.0, 2.0, 0.5)
    row, _ = auv_params(cfg.replace(current_compensation=0.25, current_z=3.5), CONTROL_DT, SAFE_AREA, True)
    assert (row[K.U_CUR_COMP], row[K.U_CUR_Z]) == (0.25, 3.5)


@pytest.mark.parametrize("env_kwargs,over_ground", [({}, False), ({"preset": "ideal"}, True), ({"dvl": True}, True)])
def test_the_vehicle_decides_how_the_auv_dead_reckons(env_kwargs: dict, over_ground: bool) -> None:
    """D8, D16 and D20 are for the AUV without a DVL (the honest default). An AUV whose velocity loop
    closes over the ground (the ideal preset, or a DVL) dead-reckons by its commands, with no current
    estimate and nothing taken off its commands; the single and the batched policy agree."""
    import dogwalk_env
    from dogwalk_env.batched import BatchedDogWalkEnv
    from dogwalk_policies.dog_walking import make_batched_dog_walking, make_dog_walking, vehicle_config

    cfg = DogWalkingConfig()
    env = dogwalk_env.parallel_env(scenario="case1", **env_kwargs)
    got = vehicle_config(env, cfg)
    if over_ground:
        assert (got.dead_reckoning, got.current_prior, got.current_compensation) == ("command", 0.0, 0.0)
        assert got.replace(dead_reckoning="model", current_prior=0.5, current_compensation=1.0) == cfg
    else:
        assert got == cfg
    single = make_dog_walking(env, cfg).controllers["auv"]._core._params
    benv = BatchedDogWalkEnv(2, scenario="case1", **env_kwargs)
    batched = make_batched_dog_walking(benv, config=cfg).controllers["auv"]._params
    assert np.array_equal(single, batched)
    assert single[K.U_DR_MODEL] == (0.0 if over_ground else 1.0)
    assert single[K.U_CUR_COMP] == (0.0 if over_ground else 1.0)
