"""Issue 11, the robots' onboard loops under the "honest" preset: the ASV's velocity loop on its LiDAR
localisation estimate, the AUV's optional DVL, the T200's asymmetric thrust and its thrust-command curve
(docs/model.md M1.6, M9)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env import noise
from dogwalk_env.config import EnvConfig, pack_sensors
from dogwalk_env.engine import tank
from dogwalk_env.layout import (
    ASV,
    ASV_OBSERVATION,
    AUV,
    EST,
    N_DVL,
    N_SONAR_SECTORS,
    N_NORMALS,
    NOISE_DIM,
    NU,
    S_DVL_PING,
    S_VELOCITY_FILTER,
)
from dogwalk_env.physics import bluerov2_heavy
from dogwalk_env.physics.actuation import thruster_output
from dogwalk_env.physics.vehicles import (
    T200_FORWARD,
    T200_FORWARD_SIGN,
    T200_REVERSE,
    pack,
    t200_pwm,
    t200_thrust,
)
from dogwalk_env.scenarios import load
from tests.helpers import compare_batched_with_single

VEL = ASV_OBSERVATION["velocity"]


def _drive(seconds: float, asv: tuple = (0.0, 0.0, 0.0), auv: tuple = (0.0,) * 6, noisy: bool = False,
           current: tuple = (0.0, 0.0, 0.0), **config) -> tuple[np.ndarray, np.ndarray]:
    """Both robots under constant commands in case1's tank with a current (tank frame), through the
    tank step itself (no episode end, so the robots may pass each other): per step the state [2,
    STATE_DIM] and the ASV's observed velocity."""
    env = dogwalk_env.parallel_env(scenario=dataclasses.replace(load("case1"), current=current), **config)
    env.reset(seed=0)
    state = env._state.copy()
    command = np.zeros((2, 6))
    command[ASV, [0, 1, 5]] = asv
    command[AUV] = auv
    row = np.zeros(NOISE_DIM)
    states, seen = [], []
    for t in range(int(round(seconds / env.config.dt))):
        if noisy:
            noise.layout_row_into(np.uint64(99), t + 1, row)
        state, status, _, obs_asv, _, _ = tank.step(state, command, tuple(env._physics), env._sensor_params,
                                                    tuple(env._scene), 0, row, noisy)
        assert status == tank.STATUS_OK
        states.append(state.copy())
        seen.append(obs_asv[VEL].copy())
    return np.array(states), np.array(seen)


# --------------------------------------------------------------------------------------------------
# Configuration and noise plumbing
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("field", "value", "message"), [
    ("dvl", "yes", r"^dvl must be True or False, got 'yes'$"),
    ("dvl", 1, r"^dvl must be True or False, got 1$"),
    ("dvl_noise", -0.1, r"^dvl_noise must be >= 0.0, got -0.1$"),
    ("dvl_dropout", 1.5, r"^dvl_dropout must be <= 1.0, got 1.5$"),
    ("dvl_rate_hz", 0.0, r"^dvl_rate_hz must be > 0.0, got 0.0$"),
    ("dvl_rate_hz", math.nan, r"^dvl_rate_hz must be a finite number, got nan$"),
    ("velocity_filter_tau", -1.0, r"^velocity_filter_tau must be >= 0.0, got -1.0$"),
])
def test_bad_onboard_config_is_refused_in_one_line(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        EnvConfig(**{field: value})


def test_the_dvl_picks_the_auv_s_velocity_mode() -> None:
    from dogwalk_env.env import make_physics
    from dogwalk_env.physics import MODE_VELOCITY, MODE_WRENCH
    from dogwalk_env.physics.actuation import MODE_VELOCITY_HONEST, MODE_VELOCITY_HONEST_DVL

    vehicles = dogwalk_env.parallel_env().vehicles
    assert make_physics(vehicles, "velocity", EnvConfig(preset="honest", dvl=True)).mode == MODE_VELOCITY_HONEST_DVL
    assert make_physics(vehicles, "velocity", EnvConfig(preset="honest")).mode == MODE_VELOCITY_HONEST
    assert make_physics(vehicles, "velocity", EnvConfig(preset="ideal", dvl=True)).mode == MODE_VELOCITY  # no effect
    assert make_physics(vehicles, "wrench", EnvConfig(preset="honest", dvl=True)).mode == MODE_WRENCH


def test_onboard_parameters_are_packed() -> None:
    sp = pack_sensors(EnvConfig(velocity_filter_tau=0.2, dvl_rate_hz=5.0))
    assert sp[S_VELOCITY_FILTER] == pytest.approx(1.0 - math.exp(-0.1 / 0.2), rel=1e-15)
    assert sp[S_DVL_PING] == pytest.approx(0.5)
    assert pack_sensors(EnvConfig(velocity_filter_tau=0.0))[S_VELOCITY_FILTER] == 1.0


def test_appended_noise_draws_leave_every_earlier_draw_unchanged() -> None:
    full, old = np.empty(NOISE_DIM), np.empty(N_DVL)
    for row in (0, 1, 57):
        noise.layout_row_into(np.uint64(2024), row, full)
        noise.noise_row_into(np.uint64(2024), row, N_NORMALS, old)
        assert full[:N_DVL].tobytes() == old.tobytes()
        assert np.all((full[N_DVL + 2:N_SONAR_SECTORS] >= 0.0) & (full[N_DVL + 2:N_SONAR_SECTORS] < 1.0))
        assert np.any(full[N_SONAR_SECTORS:] < 0.0)  # the sonar sectors' normals, appended after the DVL's


def test_the_onboard_options_change_nothing_under_ideal() -> None:
    def run(**config):
        env = dogwalk_env.parallel_env(scenario="case2", sensor_noise=True, preset="ideal", **config)
        obs, _ = env.reset(seed=2)
        out = [obs["asv"].tobytes() + obs["auv"].tobytes()]
        for _ in range(30):
            obs, *_ = env.step({"asv": np.array([0.5, 0.2, 0.1], np.float32),
                                "auv": np.array([0.4, 0.1, 0.0, 0.0, 0.0, 0.2], np.float32)})
            out.append(obs["asv"].tobytes() + obs["auv"].tobytes())
        return out, env._state[:, EST:].copy()

    base, est = run()
    assert run(dvl=True, dvl_noise=0.5, velocity_filter_tau=1.0)[0] == base
    assert not est.any()  # "ideal" never writes the onboard estimate


# --------------------------------------------------------------------------------------------------
# The ASV's velocity loop on its localisation estimate
# --------------------------------------------------------------------------------------------------
def test_asv_observed_velocity_is_the_filtered_estimate_its_loop_reads() -> None:
    states, seen = _drive(3.0, asv=(0.8, 0.4, 0.5), preset="honest")
    alpha = 1.0 - math.exp(-0.1 / EnvConfig().velocity_filter_tau)
    prev = np.zeros(3)
    for st, obs in zip(states, seen, strict=True):
        true_flu = np.array([st[ASV, NU], -st[ASV, NU + 1], -st[ASV, NU + 5]])
        expect = prev + alpha * (true_flu - prev)
        np.testing.assert_allclose(obs, expect, rtol=1e-6, atol=1e-7)  # float32 observation
        np.testing.assert_array_equal(st[ASV, EST:EST + 3], [obs[0], -obs[1], -obs[2]])
        prev = obs.astype(np.float64)


@pytest.mark.parametrize("noisy", [False, True])
def test_asv_loop_on_the_estimate_tracks_its_command_and_stays_stable(noisy: bool) -> None:
    cmd = (0.8, 0.3, 0.5)  # surge 0.2 m/s, sway 0.075 m/s left, yaw 0.4 rad/s CCW
    states, _ = _drive(30.0, asv=cmd, noisy=noisy, preset="honest")
    tail = states[-100:, ASV]
    want = np.array([0.2, -0.075, -0.4])  # FRD
    got = tail[:, [NU, NU + 1, NU + 5]]
    assert np.abs(got.mean(axis=0) - want).max() < (0.003 if noisy else 1e-4)
    assert got.std(axis=0).max() < (0.006 if noisy else 1e-4)
    # The transient stays bounded (the filter's lag costs overshoot, not stability).
    peak = np.abs(states[:, ASV, NU]).max()
    assert peak < 1.5 * 0.2
    # And it is the estimate's loop, not one on the true velocity (that one overshoots 0.221 m/s and, under
    # noise, holds its speed to 1e-7 m/s): the lag's overshoot, and the noise of the estimate it reads.
    assert peak > 1.2 * 0.2
    if noisy:
        assert got.std(axis=0).min() > 1e-3


# --------------------------------------------------------------------------------------------------
# The AUV without and with a DVL
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dvl", [False, True])
def test_uncommanded_auv_drifts_with_the_current_unless_it_has_a_dvl(dvl: bool) -> None:
    states, _ = _drive(40.0, current=(0.08, 0.0, 0.0), preset="honest", dvl=dvl)
    u = states[-50:, AUV, NU].mean()  # AUV heading +x: body surge = ground speed along the current
    if dvl:
        assert abs(u) < 2e-3
    else:
        assert u == pytest.approx(0.08, abs=2e-3)


@pytest.mark.parametrize("dvl", [False, True])
def test_uncommanded_auv_drifts_with_the_current_on_both_tank_axes(dvl: bool) -> None:
    """The ground track in the tank frame (the pose, not the body velocity): a current with a y component
    catches a sign or axis slip between the tank frame and NED, which one along the heading cannot."""
    from dogwalk_env.physics.frames import tank_from_fossen

    states, _ = _drive(40.0, current=(0.05, 0.03, 0.0), preset="honest", dvl=dvl)
    xy = np.array([tank_from_fossen(st[AUV, 0:6])[:2] for st in states])
    ground = (xy[-1] - xy[-51]) / 5.0  # m/s over the last 5 s
    if dvl:  # it holds its commanded (zero) ground velocity
        np.testing.assert_allclose(ground, 0.0, atol=1e-4)
    else:  # across the hull the quadratic sway drag takes longest: within 10 % after 40 s
        np.testing.assert_allclose(ground, [0.05, 0.03], atol=3e-3)


@pytest.mark.parametrize("dvl", [False, True])
def test_feed_forward_surge_reaches_the_model_speed_in_still_water_and_another_in_a_current(dvl: bool) -> None:
    auv = (0.6, 0.0, 0.0, 0.0, 0.0, 0.0)  # 0.3 m/s
    still, _ = _drive(30.0, auv=auv, preset="honest", dvl=dvl)
    assert still[-50:, AUV, NU].mean() == pytest.approx(0.3, abs=1e-3)
    flow, _ = _drive(30.0, auv=auv, current=(0.1, 0.0, 0.0), preset="honest", dvl=dvl, sensor_noise=False)
    ground = flow[-50:, AUV, NU].mean()  # heading +x, the current along it
    if dvl:  # the DVL closes the loop: the ground speed is the commanded one
        assert ground == pytest.approx(0.3, abs=3e-3)
    else:  # feed-forward only: the water speed is the model's, the ground speed adds the current
        assert ground == pytest.approx(0.4, abs=3e-3)


def test_dvl_reading_is_noisy_held_between_pings_and_on_dropouts() -> None:
    auv = (0.6, 0.4, 0.0, 0.0, 0.0, 0.0)
    states, _ = _drive(6.0, auv=auv, noisy=True, preset="honest", dvl=True, dvl_rate_hz=5.0, dvl_noise=0.02)
    est, truth = states[:, AUV, EST:EST + 2], states[:, AUV, NU:NU + 2]
    # 5 Hz at a 10 Hz step: half a ping per step, so the first step's reading (the reset's phase 0.5 + 0.5)
    # and then every other one; the steps between hold it.
    assert np.array_equal(est[0::2], est[1::2])
    err = (est[::2] - truth[::2]).ravel()
    assert 0.01 < err.std() < 0.03
    dead, _ = _drive(3.0, auv=auv, noisy=True, preset="honest", dvl=True, dvl_dropout=1.0)
    assert not dead[:, AUV, EST:EST + 2].any()  # every ping lost: the reading never leaves 0


def _dvl_run(steps: int = 40, **config) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """case2 under fixed commands: per step the AUV observation's ``dvl_velocity``, the state row's held
    DVL reading (FRD surge and sway) and the true body velocity from infos (FLU u, v)."""
    env = dogwalk_env.parallel_env(scenario="case2", **config)
    dvl = env.observation_fields("auv")["dvl_velocity"]
    obs, info = env.reset(seed=4)
    seen, held, truth = [obs["auv"][dvl]], [env._state[AUV, EST:EST + 2].copy()], [info["auv"]["true_velocity"][:2]]
    for _ in range(steps):
        obs, _, _, _, info = env.step({"asv": np.array([0.5, 0.0, 0.0], np.float32),
                                       "auv": np.array([0.6, 0.4, 0.0, 0.0, 0.0, 0.3], np.float32)})
        seen.append(obs["auv"][dvl])
        held.append(env._state[AUV, EST:EST + 2].copy())
        truth.append(info["auv"]["true_velocity"][:2])
    return np.array(seen), np.array(held), np.array(truth)


def test_the_auv_observes_its_dvl_reading_in_flu() -> None:
    seen, held, truth = _dvl_run(preset="honest", dvl=True)
    assert np.abs(truth[-10:]).min() > 0.05  # it moves in surge and sway
    # No noise, a ping every step: the reading is the true body velocity of this step, as its loop reads it.
    np.testing.assert_array_equal(seen, truth.astype(np.float32))
    np.testing.assert_array_equal(seen, np.float32(held * [1.0, -1.0]))


def test_the_observed_dvl_reading_is_held_between_pings_and_noisy() -> None:
    seen, held, truth = _dvl_run(preset="honest", dvl=True, dvl_rate_hz=5.0, sensor_noise=True, dvl_noise=0.02,
                                 dvl_dropout=0.0)
    np.testing.assert_array_equal(seen, np.float32(held * [1.0, -1.0]))
    assert np.array_equal(seen[1::2], seen[2::2])  # 5 Hz at 10 Hz steps: the step after a ping holds it
    err = (seen[1::2] - truth[1::2]).ravel()
    assert 0.01 < err.std() < 0.03


@pytest.mark.parametrize("config", [{"preset": "honest"}, {"preset": "ideal", "dvl": True}])
def test_without_a_dvl_the_auv_observes_no_velocity(config: dict) -> None:
    seen, _, truth = _dvl_run(sensor_noise=True, **config)
    assert np.abs(truth[-10:]).min() > 0.05
    assert not seen.any()


# --------------------------------------------------------------------------------------------------
# Thrusters
# --------------------------------------------------------------------------------------------------
def test_t200_reverse_thrust_is_below_forward_for_the_honest_bluerov2() -> None:
    assert T200_REVERSE < T200_FORWARD
    model = bluerov2_heavy(t200=True)
    for i, sign in enumerate(T200_FORWARD_SIGN):
        forward, reverse = (model.thrust_max[i], -model.thrust_min[i]) if sign > 0 else (-model.thrust_min[i],
                                                                                         model.thrust_max[i])
        assert (forward, reverse) == (T200_FORWARD, T200_REVERSE)
    honest = dogwalk_env.parallel_env(preset="honest").vehicles["auv"]
    ideal = dogwalk_env.parallel_env(preset="ideal").vehicles["auv"]
    np.testing.assert_array_equal(honest.thrust_max, model.thrust_max)
    np.testing.assert_array_equal(ideal.thrust_max, np.full(8, 40.0))
    np.testing.assert_array_equal(ideal.thrust_min, np.full(8, -40.0))


#: Blue Robotics' published T200 curve at 14 V (docs/model.md M1.6): (ESC command us, thrust kgf).
T200_POINTS = ((1600, 0.5), (1650, 1.0), (1735, 2.0), (1801, 3.0), (1896, 4.52),
               (1387, -0.5), (1326, -1.0), (1229, -2.0), (1148, -3.0), (1102, -3.52))


def test_t200_curve_follows_the_published_points_with_its_deadband() -> None:
    for pwm, kgf in T200_POINTS:
        assert t200_thrust(pwm) == pytest.approx(9.81 * kgf, abs=0.7)  # largest: 0.68 N
    assert not t200_thrust(np.arange(1470, 1531)).any()  # +-30 us around neutral: no thrust
    assert t200_thrust(1900) == T200_FORWARD and t200_thrust(1100) == -T200_REVERSE
    assert np.all(np.diff(t200_thrust(np.arange(1100, 1901))) >= 0)  # monotone
    # A thruster mounted the other way round: its forward (stronger) thrust is f < 0.
    assert t200_thrust(1100, forward_sign=-1) == -T200_FORWARD


def test_inverting_the_curve_gives_the_demand_to_within_the_command_step() -> None:
    # The default thrust_curve "inverted": thrust = demand is the autopilot that sends t200_pwm.
    f = np.linspace(-T200_REVERSE, T200_FORWARD, 400_001)
    half_step = 0.5 * np.diff(t200_thrust(np.arange(1100, 1901))).max()  # N, where the curve is steepest
    assert 0.08 < half_step < 0.081
    assert np.abs(t200_thrust(t200_pwm(f)) - f).max() <= half_step + 1e-9
    assert t200_pwm(0.0) == 1500.0
    with pytest.raises(ValueError, match=r"^forward_sign must be 1 or -1, got 0$"):
        t200_thrust(1700, forward_sign=0)
    with pytest.raises(ValueError, match=r"^thrust_curve='linear' needs t200=True \(the curve is the T200's\)$"):
        bluerov2_heavy(thrust_curve="linear")


def test_linear_commands_follow_the_curve_in_the_physics() -> None:
    inverted = pack(bluerov2_heavy(t200=True))
    linear = pack(bluerov2_heavy(t200=True, thrust_curve="linear"))
    model = bluerov2_heavy(t200=True)
    for i, sign in enumerate(T200_FORWARD_SIGN):
        for f in np.linspace(model.thrust_min[i], model.thrust_max[i], 41):
            assert thruster_output(inverted, i, f) == f
            limit = model.thrust_max[i] if f > 0 else -model.thrust_min[i]
            pwm = 1500.0 + 400.0 * f / limit  # stock ArduSub's linear command
            assert thruster_output(linear, i, f) == pytest.approx(float(t200_thrust(pwm, forward_sign=sign)), abs=1e-9)
    with pytest.raises(ValueError, match=r"^thrust_curve must be one of 'inverted', 'linear', got 'cubic'$"):
        EnvConfig(thrust_curve="cubic")


def test_without_inverting_the_curve_the_feed_forward_auv_falls_short_and_a_dvl_recovers() -> None:
    auv = (0.6, 0.0, 0.0, 0.0, 0.0, 0.0)  # 0.3 m/s: about 15 % of each thruster's limit
    for dvl, low, high in ((False, 0.1, 0.2), (True, 0.297, 0.303)):
        states, _ = _drive(30.0, auv=auv, preset="honest", thrust_curve="linear", dvl=dvl)
        assert low < states[-50:, AUV, NU].mean() < high
    # Under "ideal" the field is not read: the +-40 N thrusters make the demand.
    ideal, _ = _drive(5.0, auv=auv, preset="ideal", thrust_curve="linear")
    same, _ = _drive(5.0, auv=auv, preset="ideal")
    np.testing.assert_array_equal(ideal, same)


# --------------------------------------------------------------------------------------------------
# Single env == batched env
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("config", [{"dvl": True}, {"dvl": True, "dvl_rate_hz": 4.0, "velocity_filter_tau": 0.0},
                                    {"thrust_curve": "linear"}])
def test_batched_env_matches_the_single_env_with_the_onboard_options(config: dict) -> None:
    compare_batched_with_single("case3", n=2, steps=40, scale=0.6, seed=8, action_seed=3, sensor_noise=True,
                                preset="honest", **config)

def test_batched_env_matches_the_single_env_with_a_dvl_over_auto_resets() -> None:
    # The observed DVL reading (and its hold between 5 Hz pings) across episode ends and new random tanks.
    resets = compare_batched_with_single("random", n=3, steps=300, scale=1.0, seed=8, action_seed=4,
                                         sensor_noise=True, preset="honest", dvl=True, dvl_rate_hz=5.0)
    assert resets > 0


def test_heave_feedback_is_checked_and_reaches_only_the_honest_auv() -> None:
    from dogwalk_env.physics.vehicles import OFFSETS

    with pytest.raises(ValueError, match=r"^heave_feedback must be one of 'w', 'pressure', got 'sonar'$"):
        EnvConfig(heave_feedback="sonar")
    with pytest.raises(ValueError, match=r"^heave_from_pressure must be True or False, got 'yes'$"):
        bluerov2_heavy(heave_from_pressure="yes")
    flag = OFFSETS["HEAVE_P"]
    assert EnvConfig().heave_feedback == "pressure"
    assert dogwalk_env.parallel_env(scenario="case2")._physics.auv[flag] == 1.0  # the default
    for preset, feedback, expected in (("honest", "pressure", 1.0), ("honest", "w", 0.0), ("ideal", "pressure", 0.0)):
        env = dogwalk_env.parallel_env(scenario="case2", preset=preset, heave_feedback=feedback)
        assert env._physics.auv[flag] == expected and env._physics.asv[flag] == 0.0


@pytest.mark.parametrize("noisy", [False, True])
def test_heave_on_the_pressure_rate_holds_the_commanded_heave(noisy: bool) -> None:
    """The AUV commanded to descend at 0.3 of its heave limit (0.15 m/s) settles at it on either heave
    reading (the PI loop overshoots to 0.164 m/s at 2 s first), and the two readings' tracks stay within
    a millimetre of each other over 6 s."""
    auv = (0.0, 0.0, -0.3, 0.0, 0.0, 0.0)  # FLU: heave down
    on_w, _ = _drive(6.0, auv=auv, noisy=noisy, heave_feedback="w")
    on_p, _ = _drive(6.0, auv=auv, noisy=noisy)  # the default
    rate = (on_p[-1, AUV, 2] - on_p[-11, AUV, 2]) / 1.0  # NED depth, m/s over the last second
    assert rate == pytest.approx(0.15, rel=0.03)
    assert np.max(np.abs(on_p[:, AUV, 2] - on_w[:, AUV, 2])) < 1e-3
    assert not np.array_equal(on_p, on_w)  # a different loop, not the same one

