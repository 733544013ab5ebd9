"""How often D21 reads a wall beside the AUV, and off which surfaces (docs/controllers.md, Round 14): per
side, the share of steps in the first 30 s with a reading, and, at each reading, what the three edge
beams D21 reads hit when cast from the AUV's true sonar head (one wall, two walls at a corner, an
obstacle in some or all of them). Per kind (Round 17) the reading's size (m/s: in still water, all of
it is error) and how far D21's smoothed normal turned over the reading's window. Training family only
(seed 0, the first ``--episodes`` tanks, 200 by default, of ``random+current`` or ``--family``), honest
preset; the true pose and tank are read for this diagnosis only.
``python benchmarks/wall_readings.py [--noise on] [--episodes 200] [--family random]`` (about 40 s).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from dogwalk.families import parse_family, random_tank
from dogwalk_env.geometry import ray_obstacle_2d, ray_walls_2d
from dogwalk_env.layout import SONAR_SECTORS
from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_nav as KN
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.kernels_core import SONAR_X
from dogwalk_policies.runner import run_episodes
from tune_controllers import _pairs  # FIELD=VALUE words, as tune_controllers.py reads them (benchmarks/ is on the path)

EARLY = 300  # steps: the first 30 s, where the estimate is still being learned
KINDS = ("one wall", "two walls", "an obstacle in 1-2 beams", "an obstacle in all 3")


def _surface(tank, rows: np.ndarray, sx: float, sy: float, bearing: float) -> str:
    """What the beam from (sx, sy) at ``bearing`` (tank frame) hits first: "o" an obstacle, else the wall's name."""
    ux, uy = math.cos(bearing), math.sin(bearing)
    length, width = tank.tank.length, tank.tank.width
    t_wall = ray_walls_2d(sx, sy, ux, uy, length, width)
    if min([ray_obstacle_2d(sx, sy, ux, uy, r) for r in rows] + [np.inf]) < t_wall:
        return "o"
    hx, hy = sx + t_wall * ux, sy + t_wall * uy
    return min((("x0", hx), ("x1", length - hx), ("y0", hy), ("y1", width - hy)), key=lambda w: abs(w[1]))[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", nargs="*", default=[], help="DogWalkingConfig overrides, field=value")
    ap.add_argument("--noise", choices=["off", "on"], default="off")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--family", default="random+current")
    args = ap.parse_args()
    cfg = DogWalkingConfig().replace(**_pairs(args.set))
    fam, n = parse_family(args.family), args.episodes
    tanks = [random_tank(0, i, fam.counts, fam.current_max) for i in range(n)]
    rows = [tk.obstacle_array() for tk in tanks]
    beams = {side: [KN.edge_bearing(k, side == 0, cfg.sonar_beams, cfg.sonar_hfov, SONAR_SECTORS)
                    for k in ((SONAR_SECTORS - 1, SONAR_SECTORS - 2, SONAR_SECTORS - 3) if side == 0 else (0, 1, 2))]
             for side in range(2)}
    early, live_steps = np.zeros(2), 0
    sizes: dict[str, list[tuple[float, float]]] = {k: [] for k in KINDS}  # (|reading|, normal's turn) per kind
    last: dict = {}
    phis: list[np.ndarray] = []  # D21's smoothed normals (tank x side), one per step
    k_w, slot = KN.CURRENT_WINDOW, [K.S_WALL + side * KN.WALL_SIDE for side in range(2)]

    def observer(env, pol, t, infos) -> None:
        nonlocal live_steps
        s, live = pol.controllers["auv"].state, np.asarray(infos["outcome"]) < 0
        pose = np.asarray(infos["true_pose"]["auv"])
        phis.append(s[:, [b + KN.W_PHI for b in slot]].copy())
        del phis[:-k_w]
        if "pose" in last:  # the state after the call at t - 1 read the sonar at the pose of t - 1
            full = s[:, [b + KN.W_N for b in slot]] >= KN.CURRENT_WINDOW
            if t <= EARLY:
                early[:] += full[live].sum(axis=0)
                live_steps += int(live.sum())
            for i in np.flatnonzero(live):
                x, y, yaw = last["pose"][i, 0], last["pose"][i, 1], last["pose"][i, 5]
                sx, sy = x + SONAR_X * math.cos(yaw), y + SONAR_X * math.sin(yaw)
                for side in np.flatnonzero(full[i]):
                    hits = [_surface(tanks[i], rows[i], sx, sy, yaw + b) for b in beams[side]]
                    n_o = hits.count("o")
                    kind = KINDS[3] if n_o == 3 else KINDS[2] if n_o else KINDS[0] if len(set(hits)) == 1 else KINDS[1]
                    # the reading D21 added (kernels_nav.wall_update): the ring's points along the latest normal
                    base = slot[side]
                    head = int(s[i, base + KN.W_HEAD])
                    cs, ss = math.cos(s[i, base + KN.W_PHI]), math.sin(s[i, base + KN.W_PHI])
                    rx, ry, newest = base + KN.W_RING, base + KN.W_RING + k_w, (head - 1) % k_w
                    m = -(cs * (s[i, rx + newest] - s[i, rx + head]) + ss * (s[i, ry + newest] - s[i, ry + head]))
                    turn = abs(math.remainder(phis[-1][i, side] - phis[0][i, side], 2 * math.pi))
                    sizes[kind].append((abs(m) / ((k_w - 1) * env.config.dt), turn))
        last["pose"] = pose.copy()

    run_episodes(dog_walking_spec(cfg), tanks, list(range(n)), sensor_noise=args.noise == "on", observer=observer,
                 env_kwargs={"preset": "honest"})
    total = max(sum(len(v) for v in sizes.values()), 1)
    print(f"{args.family}, {n} tanks, noise {args.noise}; {' '.join(args.set)}")
    print(f"  steps with a wall reading in the first {EARLY * 0.1:.0f} s: left {early[0] / max(live_steps, 1):.3f}, "
          f"right {early[1] / max(live_steps, 1):.3f}")
    print(f"  readings {total}: " + ", ".join(f"{k} {len(v) / total:.3f}" for k, v in sizes.items()))
    for kind, rows_k in sizes.items():
        if rows_k:
            a = np.array(rows_k)
            print(f"  {kind}: |reading| median {np.median(a[:, 0]):.4f}, 90th {np.percentile(a[:, 0], 90):.4f} m/s; "
                  f"the normal's turn over the window median {np.median(a[:, 1]):.4f}, "
                  f"90th {np.percentile(a[:, 1], 90):.4f} rad")


if __name__ == "__main__":
    main()
