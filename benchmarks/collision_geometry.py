"""Where dog walking's remaining obstacle collisions happen, and how well the AUV knows its own motion
(docs/controllers.md, Round 5). Training family only (seed 0, ``random``, tanks 0-499, honest, no noise
unless ``--noise on``).

For each obstacle hit: the obstacle's bearing from the AUV's bow at the hit (abeam-to-aft means behind
the beam), whether eq. (4) or its hold was engaged in the last second, whether lambda_O pointed at the
obstacle's side, whether the AUV commanded sway toward it in most of the last second, whether the
obstacle was ever in the sonar's +-65 deg fan within 1.2 m and how long before, and whether D7's memory
held a point beside the hull on that side, and whether D9's points held the obstacle (a point within
0.15 m of its footprint) and how far the nearest of them lay from the hull just before the hit (Round
10), and whether the surface point the hull touched was itself ever in the sonar's view within
memory_range (in the fan, nothing nearer on the line of sight; Round 11). Ground truth (poses, obstacles) is read for this diagnosis
only. For each wall hit: whether the wall lay behind the beam, whether the AUV was backing (surge
command < 0 in most of the last second) and whether it was the end wall it started by (Round 7). Then
the dead reckoning's velocity error (command vs D8's model) against the true body velocity.
``python benchmarks/collision_geometry.py [--set FIELD=VALUE ...] [--walls] [--noise on]`` (about 60 s;
``--walls`` prints each wall hit: when, how far the AUV had got ahead of its start, its yaw from the wall's normal, the
nearest obstacle at the start, and its commands over the last 2 s (Round 8); the defaults, or e.g.
Round 4's memory: ``--set dead_reckoning=command memory_points=0 memory_hold=30 memory_box=0.4,0.8,0.6``).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from dogwalk.families import parse_family, random_tank
from dogwalk_env.geometry import ray_obstacle_2d
from dogwalk_env.hulls import AUV_HULL
from dogwalk_policies import kernels as K
from dogwalk_policies.kernels_core import SONAR_X, hull_offset
from dogwalk_policies.kernels_nav import C_CX, C_CY
from dogwalk_policies.config import MAX_MEMORY_POINTS, DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.runner import run_episodes
from tune_controllers import _pairs  # FIELD=VALUE words, as tune_controllers.py reads them (benchmarks/ is on the path)

FAN, SEEN_RANGE, DT = math.radians(65.0), 1.2, 0.1


def _towards(obstacle, x: float, y: float) -> tuple[float, float]:
    """(tank-frame direction angle to the obstacle's nearest point, distance to its footprint)."""
    e, d = 1e-4, float(obstacle.footprint_distance(x, y))
    gx = (obstacle.footprint_distance(x + e, y) - obstacle.footprint_distance(x - e, y)) / (2 * e)
    gy = (obstacle.footprint_distance(x, y + e) - obstacle.footprint_distance(x, y - e)) / (2 * e)
    return math.atan2(-gy, -gx), d


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _contact(obstacle, pose: np.ndarray) -> tuple[float, float]:
    """The obstacle's footprint point nearest the hull's outline at ``pose`` (tank frame, m)."""
    (length, beam), c, s = AUV_HULL[:2], math.cos(pose[5]), math.sin(pose[5])
    edge = [(a, b) for a in np.linspace(-length / 2, length / 2, 21) for b in (-beam / 2, beam / 2)]
    edge += [(a, b) for b in np.linspace(-beam / 2, beam / 2, 15) for a in (-length / 2, length / 2)]
    hull = [(pose[0] + c * a - s * b, pose[1] + s * a + c * b) for a, b in edge]
    hx, hy = min(hull, key=lambda q: obstacle.footprint_distance(*q))
    ang, d = _towards(obstacle, hx, hy)
    return hx + d * math.cos(ang), hy + d * math.sin(ang)


def _in_view(obstacles: np.ndarray, pose: np.ndarray, px: float, py: float, reach: float) -> bool:
    """Whether the sonar at ``pose`` sees the surface point (px, py): within ``reach`` in its fan and no
    obstacle footprint (rows of ``Scenario.obstacle_array``) nearer on the line of sight than 3 cm short
    of it (the point's own obstacle meets the ray there; walls are not in the way)."""
    sx, sy = pose[0] + SONAR_X * math.cos(pose[5]), pose[1] + SONAR_X * math.sin(pose[5])
    dist = math.hypot(px - sx, py - sy)
    if dist > reach or abs(_wrap(math.atan2(py - sy, px - sx) - pose[5])) > FAN:
        return False
    ux, uy = (px - sx) / dist, (py - sy) / dist
    return all(ray_obstacle_2d(sx, sy, ux, uy, row) >= dist - 0.03 for row in obstacles)


def _held_clearance(points: np.ndarray, side: float, pose: np.ndarray, obstacle) -> float:
    """Clearance (m) from the hull's footprint to the nearest of D9's points on ``side`` that lie within
    0.15 m of the obstacle's footprint (by the true pose ``pose``), nan if none does (Round 10)."""
    base, c, s, best = (0 if side > 0 else 3 * MAX_MEMORY_POINTS), math.cos(pose[5]), math.sin(pose[5]), np.nan
    for k in range(MAX_MEMORY_POINTS):
        x, y, left = points[base + 3 * k:base + 3 * k + 3]
        bx = x + SONAR_X  # from the hull's centre
        if left > 0 and obstacle.footprint_distance(pose[0] + c * bx - s * y, pose[1] + s * bx + c * y) < 0.15:
            best = np.nanmin([best, hull_offset(x, y)[2]])
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", nargs="*", default=[], help="DogWalkingConfig overrides, field=value")
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--walls", action="store_true", help="print each wall hit (Round 8)")
    ap.add_argument("--family", default="random", help="training family, e.g. random+current (Round 12)")
    ap.add_argument("--noise", choices=["off", "on"], default="off", help="sensor noise (Round 17)")
    args = ap.parse_args()
    cfg = DogWalkingConfig().replace(**_pairs(args.set))
    args.dead_reckoning = cfg.dead_reckoning
    n, steps = args.episodes, 1300
    fam = parse_family(args.family)
    tanks = [random_tank(0, i, fam.counts, fam.current_max) for i in range(n)]
    pose, vel = np.full((steps, n, 6), np.nan), np.full((steps, n, 6), np.nan)
    sway, surge, out = np.full((steps, n), np.nan), np.full((steps, n), np.nan), np.full((steps, n), -1)
    rec, mem, pred = np.full((steps, n, 8), np.nan), np.full((steps, n, 6), np.nan), np.full((steps, n, 2), np.nan)
    cur = np.zeros((steps, n, 2))  # D16's current (body frame), from the same call as pred's velocity
    last: dict = {}
    points = np.zeros((n, 6 * MAX_MEMORY_POINTS))  # D9's points in the step before each tank's end (Round 10)

    def observer(env, pol, t, infos) -> None:
        auv = pol.controllers["auv"]
        rec[t], s = auv.rec, auv.state
        mem[t] = np.concatenate([s[:, K.S_L_X:K.S_L_X + 3], s[:, K.S_R_X:K.S_R_X + 3]], axis=1)
        if args.dead_reckoning == "model":
            pred[t] = s[:, [K.S_DR_U, K.S_DR_V]]
        else:
            pred[t] = s[:, [K.S_LAST_SURGE, K.S_LAST_SWAY]] * np.array(DogWalkingConfig().auv_speed)
        cur[t] = s[:, [K.S_CUR + C_CX, K.S_CUR + C_CY]]
        if t == 0:
            act = pol.act

            def recording(obs):
                last["a"] = act(obs)
                return last["a"]
            pol.act = recording
            return
        pose[t], vel[t] = infos["true_pose"]["auv"], infos["true_velocity"]["auv"]
        a = np.asarray(last["a"]["auv"])
        sway[t - 1], surge[t - 1] = a[:, 1], a[:, 0]
        out[t] = infos["outcome"]
        ended = (out[t] >= 0) & (out[t - 1] < 0)  # the state here is the controller's after its call at t - 1
        points[ended] = s[ended, K.S_PM:K.S_PM + 6 * MAX_MEMORY_POINTS]

    run_episodes(dog_walking_spec(cfg), tanks, list(range(n)), sensor_noise=args.noise == "on", observer=observer,
                 env_kwargs={"preset": "honest"})
    rows, walls = [], []
    for i in range(n):
        ends = np.flatnonzero(out[:, i] >= 0)
        if not len(ends) or out[ends[0], i] != 1:  # 1: collision
            continue
        te = ends[0]
        x, y, psi = pose[te, i, 0], pose[te, i, 1], pose[te, i, 5]
        hit = min(tanks[i].obstacles, key=lambda o: o.footprint_distance(x, y))
        ang, d = _towards(hit, x, y)
        if d > 0.45:  # the hull touched a wall, not this obstacle: where, and was it backing?
            tank = tanks[i].tank
            _, wall_b = min((x, math.pi), (tank.length - x, 0.0), (y, -math.pi / 2), (tank.width - y, math.pi / 2))
            if args.walls:
                x0, y0 = pose[1, i, 0], pose[1, i, 1]
                ahead = 1.0 if x0 < tank.length / 2 else -1.0  # the generator starts at one end, facing the other
                start_obstacle = min(o.footprint_distance(x0, y0) for o in tanks[i].obstacles)
                print(f"wall hit: tank {i} at {te * DT:.1f} s, at most {np.nanmax((pose[1:te + 1, i, 0] - x0) * ahead):.2f} m "
                      f"ahead of its start, yaw {_wrap(psi - wall_b - math.pi):+.2f} rad from the wall's normal, "
                      f"nearest obstacle {start_obstacle:.2f} m from its start, last 2 s surge "
                      f"{np.nanmean(surge[max(te - 20, 1):te, i]):+.2f} sway {np.nanmean(sway[max(te - 20, 1):te, i]):+.2f}")
            walls.append((abs(_wrap(wall_b - psi)) > math.pi / 2, (surge[te - 10:te, i] < -0.02).mean() >= 0.5,
                          wall_b in (0.0, math.pi) and abs(x - pose[1, i, 0]) < 0.5))
            continue
        b = _wrap(ang - psi)  # CCW + (left), FLU
        side = 1.0 if b > 0 else -1.0
        seen = [t for t in range(1, te) if (lambda a, dd: abs(_wrap(a - pose[t, i, 5])) <= FAN and dd <= SEEN_RANGE)(
            *_towards(hit, pose[t, i, 0], pose[t, i, 1]))]
        m = mem[te - 1, i, 0:3] if side > 0 else mem[te - 1, i, 3:6]
        beside = m[2] > 0 and -cfg.memory_box[1] <= m[0] <= cfg.memory_box[0] and abs(m[1]) <= cfg.memory_box[2]
        held = _held_clearance(points[i], side, pose[te - 1, i], hit)
        px, py = _contact(hit, pose[te, i])
        rows_i = tanks[i].obstacle_array()
        touched_seen = any(_in_view(rows_i, pose[t, i], px, py, cfg.memory_range) for t in range(1, te))
        rows.append((abs(b) > math.pi / 2, rec[te - 10:te, i, 3].mean() > 0.5, rec[te - 1, i, 7] * side > 0,
                     (sway[te - 10:te, i] * side > 0.02).mean() >= 0.5, bool(seen),
                     (te - seen[-1]) * DT if seen else np.nan, beside, held, touched_seen))
    r = np.array(rows, dtype=float)
    aft = r[:, 0] > 0
    print(f"{args.family}, {n} tanks, noise {args.noise}: obstacle collisions {len(r)} ({args.dead_reckoning} "
          f"dead reckoning); behind the beam {int(aft.sum())}")
    for name, sel in (("behind the beam", aft), ("ahead of the beam", ~aft)):
        q = r[sel]
        print(f"  {name}: {len(q)}; eq. (4)/hold engaged {int(q[:, 1].sum())}; lambda_O toward it {int(q[:, 2].sum())}; "
              f"sway commanded toward it {int(q[:, 3].sum())}; ever in the fan within {SEEN_RANGE} m {int(q[:, 4].sum())}, "
              f"last seen {np.nanpercentile(q[:, 5], [25, 50, 75]).round(1)} s before; D7 point beside the hull "
              f"{int(q[:, 6].sum())}; D9 holding it {int(np.isfinite(q[:, 7]).sum())}, its nearest point "
              f"{np.nanpercentile(q[:, 7], [25, 50, 75]).round(2) if np.isfinite(q[:, 7]).any() else '-'} m from the hull; "
              f"the touched point itself in view within {cfg.memory_range} m {int(q[:, 8].sum())}")
    w = np.array(walls, dtype=bool).reshape(-1, 3)
    print(f"wall collisions {len(w)}: behind the beam {int(w[:, 0].sum())}, backing in most of the last second "
          f"{int(w[:, 1].sum())}, at the end wall within 0.5 m of the start {int(w[:, 2].sum())}")
    # The observer at step t sees the controller state after its call at t - 1: there S_LAST_* is the
    # command for the step to t (compared with the true velocity at t), while D8's state is its
    # estimate at t - 1 (so its pred[t + 1] is the estimate for t).
    shift = -1 if args.dead_reckoning == "model" else 0
    live = (out < 0) & ~np.isnan(vel[..., 0])
    live[-1] = False
    truth = vel[..., :2][live]
    guess = np.roll(pred, shift, axis=0)[live]
    rms = np.sqrt(np.mean((guess - truth) ** 2, axis=0))
    # the memory's velocity over the ground is D8's through the water plus D16's current (Round 14 prints both)
    ground = np.sqrt(np.mean((np.roll(pred + cur, shift, axis=0)[live] - truth) ** 2, axis=0))
    print(f"dead reckoning velocity error (rms over {int(live.sum())} steps, m/s): surge {rms[0]:.4f}, sway {rms[1]:.4f} "
          f"through the water alone, {ground[0]:.4f}, {ground[1]:.4f} with D16's current "
          f"(true rms {np.sqrt(np.mean(truth[:, 0] ** 2)):.3f}, {np.sqrt(np.mean(truth[:, 1] ** 2)):.3f})")


if __name__ == "__main__":
    main()
