"""What the AUV's heave loop holds against what a pressure sensor measures (docs/model.md, M9).

With ``heave_feedback="w"`` the onboard heave loop closes on the body heave rate w, the simulator's own;
a pressure sensor gives the depth z, whose rate is w cos(theta) cos(phi) plus the terms in u and v of
the tilt. This script measures that gap, the one that made ``"pressure"`` the default (docs/model.md
M9): it runs dog walking on the built-in scenarios with the loop on w (seed 0, honest preset, sensor
noise off and on) and prints, per
episode, the largest |w|, the largest |w - zdot / (cos theta cos phi)| with zdot the control step's
finite difference of the true depth (so the figure includes that difference's own error), and the
largest roll and pitch. Ground truth is read from the env's infos, for this measurement only.

    python benchmarks/heave_rate.py [--scenarios case2 case3]
"""

from __future__ import annotations

import argparse

import numpy as np

import dogwalk_env
from dogwalk import registry


def measure(scenario: str, noise: bool, seed: int = 0) -> dict[str, float | str]:
    """One dog walking episode: its outcome and the largest |w|, |w - zdot / (cos theta cos phi)|, |roll|, |pitch|."""
    env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=noise, heave_feedback="w")
    policy = registry.get("dog_walking").make(env)
    obs, infos = env.reset(seed=seed)
    policy.reset(seed)
    dt = env.config.dt
    before = infos["auv"]["true_pose"].copy()
    w, gap, roll, pitch = [], [], [], []
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs))
        pose, vel = infos["auv"]["true_pose"], infos["auv"]["true_velocity"]
        zdot = (pose[2] - before[2]) / dt
        w.append(abs(vel[2]))
        gap.append(abs(vel[2] - zdot / (np.cos(pose[3]) * np.cos(pose[4]))))
        roll.append(abs(pose[3]))
        pitch.append(abs(pose[4]))
        before = pose.copy()
    return {"outcome": env.outcome, "max_w": max(w), "max_gap": max(gap), "max_roll": max(roll),
            "max_pitch": max(pitch)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["case2", "case3"])
    args = parser.parse_args(argv)
    for scenario in args.scenarios:
        for noise in (False, True):
            m = measure(scenario, noise)
            print(f"{scenario:<14} noise {'on ' if noise else 'off'} {m['outcome']:<9} max |w| {m['max_w'] * 1e3:6.2f} "
                  f"mm/s  max |w - zdot/(cos theta cos phi)| {m['max_gap'] * 1e3:5.2f} mm/s  max |roll| "
                  f"{m['max_roll']:.4f} rad  max |pitch| {m['max_pitch']:.4f} rad", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
