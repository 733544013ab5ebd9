"""Outcome against the tank's narrowest gap (docs/controllers.md, "How narrow the tanks are").

For each random tank, ``corridor_clearance`` gives the bottleneck of the AUV's widest corridor beyond its
hull's circumscribed disk (0.1 m at least, by the random family's feasibility rule). Runs dog walking
and the baseline on one family split (default: the held-out family, seed 10000, 500 tanks, honest, no
sensor noise, the episodes of ``dogwalk study honest``) and prints success / collision / timeout per
clearance bin, with Wilson 95 % intervals. Ground truth (the obstacles) is used for the bins only.
``python benchmarks/corridor_outcomes.py [--seed 0] [--families random:1 random]`` (about 10 s).
"""

from __future__ import annotations

import argparse

import numpy as np

from dogwalk.families import parse_family, random_tank
from dogwalk.stats import wilson_interval
from dogwalk_baselines.ibvs import ibvs_spec
from dogwalk_env.scenarios import corridor_clearance
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.runner import run_episodes

#: Clearance bin edges (m beyond the AUV's circumscribed radius, on each side): 0.1-0.2 m is a gap 20-40 cm
#: wider than the hull's disk; from 0.45 m the disk passes with more than its own radius to spare.
EDGES = (0.1, 0.2, 0.3, 0.45, np.inf)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=10000, help="family seed (0: the training family)")
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--families", nargs="+", default=["random:1", "random"])
    ap.add_argument("--preset", default="honest")
    ap.add_argument("--noise", action="store_true", help="sensor noise on")
    args = ap.parse_args()
    specs = {"dog_walking": dog_walking_spec(), "ibvs": ibvs_spec()}
    for family in args.families:
        fam = parse_family(family)
        if fam is None:
            raise SystemExit(f"--families: random, random:K or either +current, got {family!r}")
        tanks = [random_tank(args.seed, i, fam.counts, fam.current_max) for i in range(args.episodes)]
        clearance = np.array([corridor_clearance(t) for t in tanks])
        bins = np.digitize(clearance, EDGES[1:-1])  # 0 .. len(EDGES) - 2
        seeds = [args.seed + i for i in range(args.episodes)]  # env seed S + i, as `dogwalk evaluate`
        print(f"{family} seed {args.seed}, {args.episodes} tanks, {args.preset}, noise {int(args.noise)}; "
              f"clearance quartiles {np.percentile(clearance, [25, 50, 75]).round(2)} m")
        for name, spec in specs.items():
            res = run_episodes(spec, tanks, seeds, sensor_noise=args.noise, env_kwargs={"preset": args.preset})
            out = np.array([r.outcome for r in res])
            for b in range(len(EDGES) - 1):
                sel = bins == b
                n = int(sel.sum())
                if n == 0:
                    continue
                k = int((out[sel] == "success").sum())
                lo, hi = wilson_interval(k, n)
                print(f"  {name:11s} clearance [{EDGES[b]:.2f}, {EDGES[b + 1]:.2f}) m  n={n:3d}  "
                      f"success {k / n:.3f} [{lo:.3f}, {hi:.3f}]  collision {(out[sel] == 'collision').mean():.3f}  "
                      f"timeout {(out[sel] == 'timeout').mean():.3f}")
            print(f"  {name:11s} all  n={len(out)}  success {(out == 'success').mean():.3f}  "
                  f"collision {(out == 'collision').mean():.3f}", flush=True)


if __name__ == "__main__":
    main()
