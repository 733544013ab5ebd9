"""How far the AUV's obstacle memory is from what it could know (docs/controllers.md, Round 6): the same
controllers with D9's remembered points replaced, every step, by the true nearest points of the obstacles.
A diagnostic upper bound, not a robot: the points come from ground truth (obstacle shapes and the AUV's
true pose), which no controller of this project reads. Training family only (seed 0, tanks 0-499 or
``--first``), honest preset.

Variants, per family and noise setting:

- ``memory``: the controllers as shipped (their own sonar memory, D7-D12).
- ``oracle seen``: D9's points are the footprint points nearest to the AUV's bow (its sonar), centre and
  stern of each obstacle that has been in the sonar's +-65 deg fan within 1.2 m earlier in the episode,
  where they lie inside ``memory_box`` (up to ``memory_points`` per side); D7's point stays the robot's own.
- ``oracle all``: the same for every obstacle, seen or not.
- ``current`` (with ``--current``, Round 8): D16's current estimate replaced every step by the tank's true
  current (in the frame of the AUV's own gyro heading); the memory stays the robot's own.
- ``current+E`` (with ``--current-error E ...``, Round 20): the same, but the current it is given is off
  the true one by E m/s, in a direction drawn once per tank (a fixed stream: every E gets the same
  directions): how good D16's estimate has to be.

``python benchmarks/oracle_memory.py [--set FIELD=VALUE ...] [--first 500] [--noise off|on|both]
[--families random:1+current ...] [--current] [--current-error 0.0025 0.005]`` (about 15 s per cell).
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from dogwalk.families import parse_family, random_tank
from dogwalk_policies import kernels as K
from dogwalk_policies.config import MAX_MEMORY_POINTS, DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.kernels_nav import C_A11, C_A12, C_A22, C_B1, C_B2, C_MM, C_PSI, C_READINGS
from dogwalk_policies.runner import run_episodes
from dogwalk_env.engine.tank import SONAR_OFFSET
from dogwalk_env.hulls import AUV_HULL
from collision_geometry import DT, FAN, SEEN_RANGE  # "seen": in the fan within 1.2 m, as collision_geometry.py
from tune_controllers import _pairs  # FIELD=VALUE words, as tune_controllers.py reads them (benchmarks/ is on the path)

#: The stream of ``current+E``'s error directions (with the first tank's index).
ERROR_STREAM = 20

#: Where on the AUV's axis the oracle takes each obstacle's nearest point (m ahead of the centre).
PROBES = (float(SONAR_OFFSET[0]), 0.0, -0.5 * AUV_HULL[0])


class Obstacles:
    """The footprints of N tanks' obstacles (up to three each) as arrays, for nearest points in bulk."""

    def __init__(self, tanks: list) -> None:
        m = max(len(t.obstacles) for t in tanks)
        self.kind = np.zeros((len(tanks), m), int)  # 0 none, 1 cylinder, 2 box
        self.p = np.zeros((len(tanks), m, 5))  # x, y, then radius or (size_x, size_y, yaw)
        for i, t in enumerate(tanks):
            for k, o in enumerate(t.obstacles):
                if hasattr(o, "radius"):
                    self.kind[i, k], self.p[i, k, :3] = 1, (o.x, o.y, o.radius)
                else:
                    self.kind[i, k], self.p[i, k] = 2, (o.x, o.y, o.size_x, o.size_y, o.yaw)

    def nearest(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """[N, m, 2] footprint point of each obstacle nearest to (x[i], y[i]); NaN where none."""
        out = np.full(self.kind.shape + (2,), np.nan)
        for k in range(self.kind.shape[1]):
            p, dx, dy = self.p[:, k], x - self.p[:, k, 0], y - self.p[:, k, 1]
            cyl, box = self.kind[:, k] == 1, self.kind[:, k] == 2
            d = np.hypot(dx, dy) + 1e-12
            out[cyl, k] = np.stack([p[:, 0] + p[:, 2] * dx / d, p[:, 1] + p[:, 2] * dy / d], -1)[cyl]
            c, s = np.cos(p[:, 4]), np.sin(p[:, 4])
            lx = np.clip(c * dx + s * dy, -p[:, 2] / 2, p[:, 2] / 2)
            ly = np.clip(-s * dx + c * dy, -p[:, 3] / 2, p[:, 3] / 2)
            out[box, k] = np.stack([p[:, 0] + c * lx - s * ly, p[:, 1] + s * lx + c * ly], -1)[box]
        return out


def run(family: str, first: int, noise: bool, cfg: DogWalkingConfig, oracle: str, n: int = 500,
        error: float = 0.0) -> Counter:
    """Outcome counts of dog walking on n training tanks with the given memory (see the module doc); for
    ``oracle="current"``, a true current off by ``error`` m/s."""
    fam = parse_family(family)
    tanks = [random_tank(0, first + i, fam.counts, fam.current_max) for i in range(n)]
    if oracle == "current":
        cfg = cfg.replace(current_prior=cfg.current_prior or 1.0)
        current = np.array([(t.current or (0.0, 0.0, 0.0))[:2] for t in tanks])
        # one direction per tank from a fixed stream, so that every error size errs the same ways
        angle = np.random.default_rng([ERROR_STREAM, first]).uniform(-np.pi, np.pi, n)
        current += error * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    obstacles = Obstacles(tanks)
    seen = np.zeros(obstacles.kind.shape, bool)
    steps_kept = round(cfg.memory_hold / DT)

    def observer(env, pol, t, infos) -> None:
        pose = np.asarray(infos["true_pose"]["auv"])
        if oracle == "current":  # D16's fit made certain of the true current, in its own heading's frame
            state = pol.controllers["auv"].state
            start = pose[:, 5] - state[:, K.S_CUR + C_PSI]  # the tank-frame heading its gyro's frame started at
            c, s, big = np.cos(start), np.sin(start), 1e9
            state[:, [K.S_CUR + C_A11, K.S_CUR + C_A12, K.S_CUR + C_A22]] = (big, 0.0, big)
            state[:, K.S_CUR + C_B1] = big * (c * current[:, 0] + s * current[:, 1])
            state[:, K.S_CUR + C_B2] = big * (-s * current[:, 0] + c * current[:, 1])
            state[:, K.S_CUR + C_MM] = big * (current[:, 0] ** 2 + current[:, 1] ** 2)  # noise-free readings:
            state[:, K.S_CUR + C_READINGS] = 2.0 * big  # D20's gate sees no scatter
            return
        x, y, c, s = pose[:, 0], pose[:, 1], np.cos(pose[:, 5]), np.sin(pose[:, 5])
        sx, sy = x + SONAR_OFFSET[0] * c, y + SONAR_OFFSET[0] * s  # the sonar, where D9's points are kept
        q = obstacles.nearest(sx, sy)
        bx, by = q[..., 0] - sx[:, None], q[..., 1] - sy[:, None]
        bearing = np.arctan2(-s[:, None] * bx + c[:, None] * by, c[:, None] * bx + s[:, None] * by)
        seen[:] |= (np.hypot(bx, by) <= SEEN_RANGE) & (np.abs(bearing) <= FAN)
        pts = np.concatenate([obstacles.nearest(x + a * c, y + a * s) for a in PROBES], axis=1)
        if oracle == "seen":
            pts[~np.tile(seen, len(PROBES))] = np.nan
        dx, dy = pts[..., 0] - sx[:, None], pts[..., 1] - sy[:, None]
        px, py = c[:, None] * dx + s[:, None] * dy, -s[:, None] * dx + c[:, None] * dy
        state, (front, back, side) = pol.controllers["auv"].state, cfg.memory_box
        inside = np.isfinite(px) & (px <= front) & (px >= -back) & (np.abs(py) <= side)
        for side_i, sign in ((0, 1.0), (1, -1.0)):
            base = K.S_PM + 3 * MAX_MEMORY_POINTS * side_i
            state[:, base:base + 3 * MAX_MEMORY_POINTS] = 0.0
            for i in range(len(tanks)):
                for j, k in enumerate(np.flatnonzero(inside[i] & (py[i] * sign > 0))[:cfg.memory_points]):
                    state[i, base + 3 * j:base + 3 * j + 3] = (px[i, k], py[i, k], steps_kept)

    results = run_episodes(dog_walking_spec(cfg), tanks, [first + i for i in range(n)], sensor_noise=noise,
                           observer=None if oracle == "memory" else observer, env_kwargs={"preset": "honest"})
    return Counter(r.outcome for r in results)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", nargs="*", default=[], help="DogWalkingConfig overrides, field=value")
    ap.add_argument("--first", type=int, default=0, help="first training tank (500: the check split)")
    ap.add_argument("--noise", choices=["off", "on", "both"], default="off")
    ap.add_argument("--families", nargs="+", default=["random:1", "random"])
    ap.add_argument("--current", action="store_true", help="also the true-current variant (D16, Round 8)")
    ap.add_argument("--current-error", nargs="+", type=float, default=[], metavar="E",
                    help="also the true current off by E m/s per tank, for each E (Round 20)")
    args = ap.parse_args()
    if any(e < 0.0 for e in args.current_error):
        ap.error(f"--current-error must be >= 0 m/s, got {args.current_error}")
    cfg = DogWalkingConfig().replace(**_pairs(args.set))
    variants = [("memory", 0.0), ("seen", 0.0), ("all", 0.0), *((("current", 0.0),) if args.current else ()),
                *(("current", e) for e in args.current_error)]
    for family in args.families:
        for noise in {"off": [False], "on": [True], "both": [False, True]}[args.noise]:
            for oracle, error in variants:
                c = run(family, args.first, noise, cfg, oracle, error=error)
                n, name = sum(c.values()), f"current+{error:g}" if error else oracle
                print(f"{family:8s} noise={int(noise)} n={n}@{args.first} {name:6s} success {c['success'] / n:.3f} "
                      f"coll {c['collision'] / n:.3f} timeout {c['timeout'] / n:.3f} "
                      f"fb {c['formation_broken'] / n:.3f} {' '.join(args.set)}", flush=True)


if __name__ == "__main__":
    main()
