"""How well the AUV could read the current off the walker's tag at launch (docs/controllers.md, after Round 20).

A measurement of a mechanism that is not built. Suppose both robots held still at launch for ``--hold``
seconds, under a fixed protocol and with no communication: the ASV holds station on zero commands (its
LiDAR velocity loop), and the AUV sends no thrust. The AUV then drifts with the current, and its upward
camera sees the tag move by the opposite of its own drift over the ground. From its onboard readings
only, the AUV can take:
- the tag's horizontal offset in its body frame, from each fresh frame's pixel (the camera model and axes,
  ``dogwalk_env.sensors``) times the height of the tag above the camera (the pressure depth, averaged
  over the hold, and the two mounts' offsets);
- its own drift model: released at rest over the ground, its velocity through the water starts at
  minus the current and decays under its model's drag (diagonal M, linear and quadratic damping,
  ``physics.vehicles.bluerov2_heavy``).

A least-squares fit of the start offset and the current (body frame, FLU) to the frames gives the
estimate. The tank's true current is read only to score it, rotated into the AUV's body frame by its
true yaw at the end of the hold. The printout, per hold:
- the rms error along and across the body axes, to set beside D16's (``current_estimate.py``: 0.017 /
  0.025 m/s rms at 10 s with noise);
- the median error magnitude, and its correlation with the current's speed;
- how far the ASV moved over the hold (its station keeping, which the fit takes as zero).

Training family only (seed 0, tanks 0..``--episodes``-1 of ``random+current``), honest preset, sensor
noise on.

    python benchmarks/tag_drift.py [--hold 5 10 20] [--episodes 200]   (about 45 s per hold)
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.optimize import least_squares

import dogwalk_env
from dogwalk.families import parse_family, random_tank
from dogwalk_env.engine.tank import ASV_TAG_OFFSET, AUV_CAMERA_OFFSET
from dogwalk_env.layout import OU_DEPTH, OU_TAG_AGE, OU_TAG_DETECTED, OU_TAG_PIXEL
from dogwalk_env.physics.vehicles import bluerov2_heavy

DT = 0.1  # control step (s)
_SUB = 0.01  # the drift model's integration step (s)
_AUV = bluerov2_heavy()
_M = np.diag(_AUV.mass_matrix)[:2]
_DL = np.asarray(_AUV.damping_linear)[:2]
_DQ = np.asarray(_AUV.damping_quadratic)[:2]


def model_drift(current: np.ndarray, t: np.ndarray) -> np.ndarray:
    """[len(t), 2] displacement over the ground (body frame) of an unthrusted AUV released at rest in
    ``current``, by its own model: v_r(0) = -current, M dv_r/dt = -(D_lin + D_quad |v_r|) v_r."""
    n = int(math.ceil(t.max() / _SUB)) + 1
    vr = -np.asarray(current, float)
    x = np.zeros(2)
    xs = np.empty((n, 2))
    for k in range(n):
        xs[k] = x
        vr = vr - _SUB * (_DL + _DQ * np.abs(vr)) * vr / _M
        x = x + _SUB * (vr + current)
    return xs[np.clip(np.round(t / _SUB).astype(int), 0, n - 1)]


def fit_current(t: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The current (body frame, m/s) whose model drift best explains the tag's offsets [len(t), 2] (m):
    a still tag seen from the AUV moves by minus the AUV's own displacement."""
    def residual(p: np.ndarray) -> np.ndarray:
        return (offsets - (p[:2] - model_drift(p[2:], t))).ravel()

    return least_squares(residual, np.zeros(4)).x[2:]


def one_tank(episode: int, hold: float) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(estimate, true current in the body frame, ASV displacement in m) for one training tank, or None
    when fewer than 5 frames decoded during the hold."""
    fam = parse_family("random+current")
    scenario = random_tank(0, episode, fam.counts, fam.current_max)
    env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True, preset="honest")
    obs, infos = env.reset(seed=episode)
    cfg = env.config
    f, cx, cy = cfg.focal_px, 0.5 * cfg.camera_width, 0.5 * cfg.camera_height
    zero = {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
    asv0 = np.asarray(infos["asv"]["true_pose"][:2])
    times, pixels, depths = [], [], []
    for k in range(round(hold / DT)):
        o = obs["auv"]
        depths.append(o[OU_DEPTH])
        # A fresh frame is as old as the camera's latency; the detection is repeated until the next.
        if o[OU_TAG_DETECTED] > 0.5 and o[OU_TAG_AGE] <= cfg.camera_latency + 0.5 * DT:
            times.append(k * DT - o[OU_TAG_AGE])
            pixels.append((o[OU_TAG_PIXEL], o[OU_TAG_PIXEL + 1]))
        obs, _, term, trunc, infos = env.step(zero)
        if any(term.values()) or any(trunc.values()):
            break
    if len(times) < 5:
        return None
    # Camera x is the body's +y (port), camera y its -x (aft), README "Frames"; z_c the height above.
    height = float(np.mean(depths)) - AUV_CAMERA_OFFSET[2] + ASV_TAG_OFFSET[2]
    px = np.asarray(pixels)
    offsets = np.column_stack([-px[:, 1] * cy / f * height, px[:, 0] * cx / f * height])
    estimate = fit_current(np.asarray(times), offsets)
    c = np.asarray(scenario.current[:2])
    yaw = infos["auv"]["true_pose"][5]  # scoring only
    truth = np.array([math.cos(yaw) * c[0] + math.sin(yaw) * c[1], -math.sin(yaw) * c[0] + math.cos(yaw) * c[1]])
    moved = float(np.hypot(*(np.asarray(infos["asv"]["true_pose"][:2]) - asv0)))
    return estimate, truth, moved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hold", type=float, nargs="+", default=[5.0, 10.0, 20.0], help="hold lengths (s)")
    ap.add_argument("--episodes", type=int, default=200)
    args = ap.parse_args()
    for hold in args.hold:
        rows = [r for r in (one_tank(i, hold) for i in range(args.episodes)) if r is not None]
        err = np.array([e - t for e, t, _ in rows])
        speed = np.array([np.hypot(*t) for _, t, _ in rows])
        moved = np.array([m for _, _, m in rows])
        rms = np.sqrt((err ** 2).mean(axis=0))
        print(f"hold {hold:4.1f} s, {len(rows)} tanks: rms error along / across {rms[0]:.4f} / {rms[1]:.4f} m/s, "
              f"median |error| {np.median(np.hypot(*err.T)):.4f} m/s (mean current {speed.mean():.3f} m/s, "
              f"correlation of |error| with it {np.corrcoef(np.hypot(*err.T), speed)[0, 1]:.2f}); "
              f"ASV moved a median {np.median(moved):.3f} m")


if __name__ == "__main__":
    main()
