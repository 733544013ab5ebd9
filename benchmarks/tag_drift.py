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
- how many tanks held to the end, and how the others' episodes ended (an AUV that sends no thrust drifts
  into whatever lies downstream, walls first: the launch is 0.6 m from the end wall);
- over the tanks that held to the end: the rms error along and across the body axes, to set beside D16's
  (``current_estimate.py``: 0.017 / 0.025 m/s rms at 10 s with noise); the median error magnitude, and
  its correlation with the current's speed; how far the ASV moved over the hold;
- a diagnostic: the same fit with the ASV's true displacement taken off the offsets (ground truth), what
  the ASV's station keeping costs the fit, which takes the ASV as still.

The drift model is the simulator's own (the same M and D), so no model error enters: a real hull's
would.

Training family only (seed 0, tanks 0..``--episodes``-1 of ``random+current``), honest preset, sensor
noise on.

    python benchmarks/tag_drift.py [--hold 5 10 20] [--episodes 200]   (about 45 s per hold)
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from typing import Any

import numpy as np
from scipy.optimize import least_squares

import dogwalk_env
from dogwalk.families import parse_family, random_tank
from dogwalk_env.engine.tank import ASV_TAG_OFFSET, AUV_CAMERA_OFFSET
from dogwalk_env.geometry import rot_world_from_body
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


def one_tank(episode: int, hold: float) -> dict[str, Any] | None:
    """One training tank's hold: ``end`` (``"hold"`` when the hold ran its full length, else the episode's
    outcome and what it hit), the ``estimate``, the true current in the body frame (``truth``), the ASV's
    displacement over the hold (``moved``, m) and ``still``, the fit with the ASV's true displacement taken
    off the offsets (ground truth, a diagnostic of what the ASV's station keeping costs). None when fewer
    than 5 frames decoded."""
    fam = parse_family("random+current")
    scenario = random_tank(0, episode, fam.counts, fam.current_max)
    env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True, preset="honest")
    obs, infos = env.reset(seed=episode)
    cfg = env.config
    f, cx, cy = cfg.focal_px, 0.5 * cfg.camera_width, 0.5 * cfg.camera_height
    zero = {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
    asv_path = [np.asarray(infos["asv"]["true_pose"][:2])]  # ground truth: the diagnostic and scoring only
    times, pixels, depths = [], [], []
    end = "hold"
    for k in range(round(hold / DT)):
        o = obs["auv"]
        depths.append(o[OU_DEPTH])
        # A fresh frame is as old as the camera's latency; the detection is repeated until the next.
        if o[OU_TAG_DETECTED] > 0.5 and o[OU_TAG_AGE] <= cfg.camera_latency + 0.5 * DT:
            times.append(k * DT - o[OU_TAG_AGE])
            pixels.append((o[OU_TAG_PIXEL], o[OU_TAG_PIXEL + 1]))
        obs, _, term, trunc, infos = env.step(zero)
        asv_path.append(np.asarray(infos["asv"]["true_pose"][:2]))
        if any(term.values()) or any(trunc.values()):
            end = f"{infos['auv']['outcome']} ({infos['auv']['collision_with']})"
            break
    if len(times) < 5:
        return None
    t = np.asarray(times)
    # Camera x is the body's +y (port), camera y its -x (aft), README "Frames"; z_c the height above.
    height = float(np.mean(depths)) - AUV_CAMERA_OFFSET[2] + ASV_TAG_OFFSET[2]
    px = np.asarray(pixels)
    offsets = np.column_stack([-px[:, 1] * cy / f * height, px[:, 0] * cx / f * height])
    # Scoring only: world -> body (FLU) by the true heading (uncommanded, the AUV keeps it).
    to_body = rot_world_from_body(0.0, 0.0, infos["auv"]["true_pose"][5])[:2, :2].T
    shift = np.array([asv_path[max(0, round(tc / DT))] - asv_path[0] for tc in t]) @ to_body.T
    return {"end": end, "estimate": fit_current(t, offsets), "truth": to_body @ np.asarray(scenario.current[:2]),
            "moved": float(np.hypot(*(asv_path[-1] - asv_path[0]))), "still": fit_current(t, offsets - shift)}


def _errors(rows: list[dict[str, Any]], key: str) -> tuple[np.ndarray, np.ndarray]:
    """(rms error along / across, error magnitude per row) of ``key`` against the truth."""
    err = np.array([r[key] - r["truth"] for r in rows])
    return np.sqrt((err ** 2).mean(axis=0)), np.hypot(*err.T)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hold", type=float, nargs="+", default=[5.0, 10.0, 20.0], help="hold lengths (s)")
    ap.add_argument("--episodes", type=int, default=200)
    args = ap.parse_args()
    for hold in args.hold:
        rows = [r for r in (one_tank(i, hold) for i in range(args.episodes)) if r is not None]
        ends = Counter(r["end"] for r in rows if r["end"] != "hold")
        full = [r for r in rows if r["end"] == "hold"]
        print(f"hold {hold:4.1f} s: {len(full)} of {args.episodes} tanks held to the end; ended early: "
              + (", ".join(f"{n} {e}" for e, n in sorted(ends.items())) or "none"))
        if len(full) < 2:
            continue
        (along, across), size = _errors(full, "estimate")
        (s_along, s_across), s_size = _errors(full, "still")
        speed = np.array([np.hypot(*r["truth"]) for r in full])
        corr = np.corrcoef(size, speed)[0, 1]
        print(f"  those tanks: rms error along / across {along:.4f} / {across:.4f} m/s, median |error| "
              f"{np.median(size):.4f} "
              f"m/s (mean current {speed.mean():.3f} m/s, correlation of |error| with it {corr:.2f}); the ASV moved "
              f"a median {np.median([r['moved'] for r in full]):.3f} m")
        print(f"  diagnostic, the ASV's true motion taken off: rms {s_along:.4f} / {s_across:.4f} m/s, median "
              f"{np.median(s_size):.4f} m/s")


if __name__ == "__main__":
    main()
