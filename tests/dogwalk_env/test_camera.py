"""Issue 11, the camera that behaves like one (preset "honest"): frame rate, latency, dropout bursts and
the detection's age ``tag_age``; preset "ideal" keeps today's camera (plus ``tag_age``)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env.config import EnvConfig, loss_rates, pack_sensors
from dogwalk_env.engine.camera import camera_into, camera_start_into
from dogwalk_env.layout import (
    ASV_OBSERVATION,
    AUV_OBSERVATION,
    OBSERVATIONS,
    CAMERA_DIM,
    N_DROPOUT,
    NOISE_DIM,
    TAG_AGE_LIMIT,
)
from tests.helpers import compare_batched_with_single

PIX, DET, YAW, AGE = (ASV_OBSERVATION.start(n) for n in ("tag_pixel", "tag_detected", "tag_yaw", "tag_age"))
ACTION = {"asv": np.array([0.4, 0.1, 0.05], np.float32), "auv": np.array([0.3, 0.05, 0.0, 0.0, 0.0, 0.1], np.float32)}


def test_tag_age_follows_every_older_field_of_both_observations() -> None:
    # Appended after the older fields (only the AUV's sonar_sectors and dvl_velocity come after it), so no
    # older index moved.
    assert ASV_OBSERVATION.names[-1] == "tag_age" and ASV_OBSERVATION["tag_age"].stop == ASV_OBSERVATION.size
    assert AUV_OBSERVATION.names[-3:] == ("tag_age", "sonar_sectors", "dvl_velocity")
    env = dogwalk_env.parallel_env()
    for a in ("asv", "auv"):
        space = env.observation_space(a)
        i = env.observation_fields(a)["tag_age"].start
        assert space.shape == (OBSERVATIONS[a].size,)
        assert space.low[i] == 0.0 and space.high[i] == TAG_AGE_LIMIT


# --------------------------------------------------------------------------------------------------
# Config
# --------------------------------------------------------------------------------------------------
def test_camera_defaults_are_packed() -> None:
    c = EnvConfig()
    assert (c.camera_rate_hz, c.camera_latency, c.tag_dropout_burst) == (5.0, 0.2, 3.0)
    enter, leave = loss_rates(c)
    assert leave == 1.0 / 3.0 and enter / (enter + leave) == pytest.approx(c.tag_dropout, rel=1e-12)
    assert loss_rates(EnvConfig(tag_dropout=1.0)) == (1.0, 0.0)


@pytest.mark.parametrize(("overrides", "message"), [
    ({"camera_rate_hz": 3.0, "preset": "honest"},
     r"^camera_rate_hz must be 1 / \(n dt\) for a whole number n >= 1 .* got 3.0 \(preset 'honest'; 'ideal' has no "
     r"frame rate\)$"),
    ({"camera_rate_hz": 20.0, "preset": "honest"}, r"^camera_rate_hz must be 1 / \(n dt\)"),
    ({"camera_rate_hz": 0.0}, r"^camera_rate_hz must be > 0.0, got 0.0$"),
    ({"camera_rate_hz": float("nan")}, r"^camera_rate_hz must be a finite number"),
    ({"camera_rate_hz": 1e-300, "preset": "honest"}, r"^camera_rate_hz must be 1 / \(n dt\)"),
    ({"camera_latency": -0.1}, r"^camera_latency must be >= 0.0, got -0.1$"),
    ({"camera_latency": 1.6, "preset": "honest"}, r"^camera_latency must be <= 1.5 s \(8 frames in flight at camera_rate_hz 5.0\), got 1.6$"),
    ({"camera_latency": "0.2"}, r"^camera_latency must be a finite number"),
    ({"tag_dropout_burst": 0.5}, r"^tag_dropout_burst must be >= 1.0, got 0.5$"),
    ({"tag_dropout": 0.8, "tag_dropout_burst": 2.0}, r"^tag_dropout_burst must be >= tag_dropout / \(1 - tag_dropout\) = 4 "),
])
def test_bad_camera_values_are_refused_in_one_line(overrides: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message) as err:
        EnvConfig(**overrides)
    assert "\n" not in str(err.value)


def test_rates_that_are_whole_steps_are_accepted() -> None:
    for rate in (10.0, 5.0, 10.0 / 3.0, 2.5, 2.0, 1.0, 0.5):
        EnvConfig(preset="honest", camera_rate_hz=rate)
    EnvConfig(preset="honest", camera_rate_hz=5.0, camera_latency=1.5)
    EnvConfig(preset="honest", dt=0.05, camera_rate_hz=20.0)
    # The ideal camera does not read the frame timing: a dt it does not divide is no error there.
    EnvConfig(dt=0.25, preset="ideal")
    with pytest.raises(ValueError, match="^camera_rate_hz must be 1 / "):
        EnvConfig(dt=0.25)  # the default preset is honest


# --------------------------------------------------------------------------------------------------
# The kernel on synthetic readings
# --------------------------------------------------------------------------------------------------
def _drive(config: EnvConfig, readings: np.ndarray, noise_rows: np.ndarray | None = None) -> np.ndarray:
    """camera_into over per-step instantaneous ASV readings [T, 4] (pixel x, y, detected, yaw); returns
    the ASV observation's tag fields [T, 5] (pixel x, y, detected, yaw, age)."""
    sp = pack_sensors(config)
    camera = np.empty((2, CAMERA_DIM))
    camera_start_into(camera)
    out = np.empty((len(readings), 5))
    obs_auv = np.zeros(AUV_OBSERVATION.size, np.float32)
    for t, (x, y, det, yaw) in enumerate(readings):
        obs = np.zeros(ASV_OBSERVATION.size, np.float32)
        obs[PIX], obs[PIX + 1], obs[DET], obs[YAW] = x, y, det, yaw
        row = np.zeros(NOISE_DIM) if noise_rows is None else noise_rows[t]
        camera_into(camera, t, sp, config.dt, row, noise_rows is not None, obs, obs_auv)
        out[t] = obs[PIX], obs[PIX + 1], obs[DET], obs[YAW], obs[AGE]
    return out


def _ramp(n: int) -> np.ndarray:
    """Readings whose pixel is the step index / 1000 (always detected)."""
    r = np.zeros((n, 4))
    r[:, 0] = np.arange(n) / 1000.0
    r[:, 1] = -np.arange(n) / 1000.0
    r[:, 2] = 1.0
    r[:, 3] = np.arange(n) / 100.0
    return r


@pytest.mark.parametrize(("rate", "latency", "period", "late"), [(5.0, 0.2, 2, 2), (2.5, 0.3, 4, 3),
                                                                 (10.0, 0.0, 1, 0), (5.0, 0.25, 2, 3)])
def test_a_frame_reaches_the_controllers_latency_after_capture(rate: float, latency: float, period: int,
                                                               late: int) -> None:
    cfg = EnvConfig(preset="honest", camera_rate_hz=rate, camera_latency=latency)
    out = _drive(cfg, _ramp(60))
    for t in range(60):
        if t < late:  # nothing delivered yet
            assert out[t, 2] == 0.0 and out[t, 0] == 0.0 and out[t, 4] == TAG_AGE_LIMIT
            continue
        captured = (t - late) // period * period  # the latest frame delivered by step t
        assert out[t, 0] == np.float32(captured / 1000.0) and out[t, 1] == np.float32(-captured / 1000.0)
        assert out[t, 3] == np.float32(captured / 100.0) and out[t, 2] == 1.0
        assert out[t, 4] == pytest.approx((t - captured) * 0.1, abs=1e-6)
        # The observation changes only at delivery steps, a whole frame period apart.
        changed = t > 0 and out[t, 0] != out[t - 1, 0]
        assert changed == (t >= late and (t - late) % period == 0 and t > late)


def test_a_step_change_shows_exactly_the_latency_later() -> None:
    cfg = EnvConfig(preset="honest", camera_rate_hz=10.0, camera_latency=0.4)
    r = np.zeros((30, 4))
    r[:, 2] = 1.0
    r[12:, 0] = 0.5  # the target moves at step 12
    out = _drive(cfg, r)
    assert np.flatnonzero(out[:, 0] == 0.5)[0] == 16


def test_held_detection_survives_an_undecoded_frame() -> None:
    cfg = EnvConfig(preset="honest", camera_rate_hz=5.0, camera_latency=0.2)
    r = _ramp(20)
    r[6:10, 2] = 0.0  # frames 6 and 8 not decoded (tag out of view)
    r[6:10, 0] = 0.0
    out = _drive(cfg, r)
    # Frame 4 arrives at step 6; frames 6 and 8 (undecoded) at 8 and 10; frame 10 at 12.
    assert out[7, 2] == 1.0 and out[7, 0] == np.float32(0.004)
    for t in (8, 9, 10, 11):
        assert out[t, 2] == 0.0 and out[t, 0] == np.float32(0.004)  # held, not fresh
        assert out[t, 4] == pytest.approx((t - 4) * 0.1, abs=1e-6)  # ageing
    assert out[12, 2] == 1.0 and out[12, 0] == np.float32(0.010) and out[12, 4] == pytest.approx(0.2)


def test_dropout_bursts_match_the_configured_loss_and_burst_length() -> None:
    p, burst, frames = 0.2, 4.0, 40_000
    cfg = EnvConfig(preset="honest", camera_rate_hz=10.0, camera_latency=0.0, tag_dropout=p, tag_dropout_burst=burst)
    rows = np.full((frames, NOISE_DIM), 0.5)
    rows[:, N_DROPOUT : N_DROPOUT + 2] = np.random.default_rng(7).uniform(size=(frames, 2))
    det = _drive(cfg, np.tile([0.1, 0.1, 1.0, 0.0], (frames, 1)), rows)[:, 2]
    lost = det == 0.0
    assert lost.mean() == pytest.approx(p, abs=0.015)
    runs = np.split(lost, np.flatnonzero(np.diff(lost.astype(np.int8))) + 1)[1:-1]  # whole runs only
    bursts = np.array([len(r) for r in runs if r[0]])
    assert len(bursts) > 1000 and bursts.mean() == pytest.approx(burst, rel=0.08)
    # Independent losses (burst 1 at a small rate) are close to today's i.i.d. dropout.
    cfg1 = cfg.replace(tag_dropout=0.05, tag_dropout_burst=1.0)
    lost1 = _drive(cfg1, np.tile([0.1, 0.1, 1.0, 0.0], (frames, 1)), rows)[:, 2] == 0.0
    assert lost1.mean() == pytest.approx(0.05, abs=0.006)


def test_ideal_tag_age_is_time_since_the_last_detection() -> None:
    r = _ramp(12)
    r[0, 2] = 0.0
    r[3:7, 2] = 0.0
    out = _drive(EnvConfig(preset="ideal"), r)
    assert out[0, 4] == TAG_AGE_LIMIT  # none yet
    assert out[1, 4] == out[2, 4] == 0.0
    assert out[3:8, 4].tolist() == np.float32([0.1, 0.2, 0.1 * 3, 0.4, 0.0]).tolist()
    assert np.array_equal(out[:, :4], r.astype(np.float32))  # the other fields pass unchanged
    r[1:, 2] = 0.0
    assert _drive(EnvConfig(preset="ideal"), r)[-1, 4] == TAG_AGE_LIMIT  # an old one reads as capped (10 s)


# --------------------------------------------------------------------------------------------------
# The envs
# --------------------------------------------------------------------------------------------------
def _rollout(steps: int, noise: bool = True, **overrides) -> list[dict[str, np.ndarray]]:
    env = dogwalk_env.parallel_env(scenario="case1", sensor_noise=noise, **overrides)
    obs, _ = env.reset(seed=3)
    out = [{a: o.copy() for a, o in obs.items()}]
    for _ in range(steps):
        obs, *_ = env.step(ACTION)
        out.append({a: o.copy() for a, o in obs.items()})
    return out


def test_honest_env_delivers_the_instantaneous_reading_late_and_at_frames() -> None:
    # Same physics and noise rows: a 10 Hz camera without latency reads each step's frame; the 5 Hz
    # camera with 0.2 s latency shows the reading of the last decoded frame captured 2+ steps ago.
    common = dict(preset="honest", tag_dropout=0.0)
    now = _rollout(80, camera_rate_hz=10.0, camera_latency=0.0, **common)
    late = _rollout(80, camera_rate_hz=5.0, camera_latency=0.2, **common)
    for a, (pix, det, yaw, age) in (("asv", (PIX, DET, YAW, AGE)), ("auv", (0, 2, 3, AUV_OBSERVATION.start("tag_age")))):
        seen = [bool(o[a][det]) for o in now]
        assert sum(seen) > 40  # the tag is in view for most of the run
        for t in range(2, len(late)):
            frame = (t - 2) // 2 * 2
            decoded = [f for f in range(0, frame + 1, 2) if seen[f]]
            assert late[t][a][det] == float(seen[frame])
            if decoded:
                f = decoded[-1]
                assert late[t][a][pix : pix + 2].tobytes() == now[f][a][pix : pix + 2].tobytes()
                assert late[t][a][yaw] == now[f][a][yaw]
                assert late[t][a][age] == np.float32(min((t - f) * 0.1, TAG_AGE_LIMIT))
            # The rest of the observation is the sensors' of step t.
            rest = np.r_[yaw + 1 : age]
            assert late[t][a][rest].tobytes() == now[t][a][rest].tobytes()


def test_ideal_observations_are_main_bit_for_bit_but_tag_age() -> None:
    # Digests of main's ideal observations before tag_age existed (open-loop random actions; noise with
    # tag_dropout 0.2, so dropouts take part), recorded from /work/main at 36bfad5.
    expected = {("case1", False, 1): "74e0b711f77769cb", ("case1", True, 2): "6c94cf6f02be82ff",
                ("case2", True, 3): "c9a2bd807b59ebc5", ("random", True, 4): "317fc868ca72cf11"}
    for (scenario, noise, seed), digest in expected.items():
        env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=noise, tag_dropout=0.2 if noise else 0.02,
                                       preset="ideal")
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        h = hashlib.sha256()
        ages = []
        for t in range(151):
            if t:
                acts = {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents}
                obs = env.reset()[0] if not acts else env.step(acts)[0]
            for a in ("asv", "auv"):
                age = env.observation_fields(a)["tag_age"].start  # the fields before it are main's
                h.update(np.asarray(obs[a], np.float32)[:age].tobytes())
                ages.append((obs[a][age], obs[a][env.observation_fields(a)["tag_detected"]][0]))
        assert h.hexdigest()[:16] == digest, (scenario, noise, seed)
        assert all(age == 0.0 for age, det in ages if det == 1.0)
        assert all(age > 0.0 for age, det in ages if det == 0.0)


def test_batched_equals_single_with_the_honest_camera_across_resets() -> None:
    from dogwalk_env.scenarios import load

    scenario = load("case2").replace(time_limit=3.0)  # auto-resets inside the run
    resets = compare_batched_with_single(scenario, n=3, steps=75, scale=0.5, seed=11, action_seed=2,
                                         sensor_noise=True, preset="honest", tag_dropout=0.3, tag_dropout_burst=2.0,
                                         camera_rate_hz=2.5, camera_latency=0.3)
    assert resets > 0


def test_scoring_reads_the_geometric_visibility_not_the_delayed_detection() -> None:
    env = dogwalk_env.parallel_env(scenario="case1", preset="honest", camera_latency=0.5)
    obs, infos = env.reset(seed=0)
    assert infos["asv"]["tag_visible"] and obs["asv"][DET] == 0.0  # seen, not yet delivered
