"""How well D16 knows the current (docs/controllers.md, Round 8): the rms error of the AUV's own current
estimate against the tank's true current, split along and across its heading, at a few times into the
episode (episodes still running only). Training family only (seed 0, tanks 0-199 of ``random+current`` or
``--family``, honest); the true current and heading are read for this diagnosis only.
``python benchmarks/current_estimate.py [--set current_prior=0.5] [--noise off|on]`` (about 20 s).
"""

from __future__ import annotations

import argparse

import numpy as np

from dogwalk.families import parse_family, random_tank
from dogwalk_policies import kernels as K
from dogwalk_policies.kernels_nav import C_CX, C_CY
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.runner import run_episodes
from tune_controllers import _pairs  # FIELD=VALUE words, as tune_controllers.py reads them (benchmarks/ is on the path)

TIMES = (5.0, 10.0, 20.0, 40.0, 80.0)  # s
DT = 0.1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", nargs="*", default=[], help="DogWalkingConfig overrides, field=value (default: the defaults)")
    ap.add_argument("--noise", choices=["off", "on"], default="off")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--family", default="random+current", help="e.g. random: still water, the error is the estimate")
    args = ap.parse_args()
    cfg = DogWalkingConfig().replace(**_pairs(args.set))
    if cfg.current_prior <= 0.0:
        raise SystemExit("current_estimate.py: D16 is off; give --set current_prior=<weight > 0>")
    fam, n = parse_family(args.family), args.episodes
    tanks = [random_tank(0, i, fam.counts, fam.current_max) for i in range(n)]
    steps = [round(t / DT) for t in TIMES]
    err = {t: np.full((n, 2), np.nan) for t in steps}  # (along, across) the AUV's heading, m/s

    def observer(env, pol, t, infos) -> None:
        if t not in err:
            return
        s, live = pol.controllers["auv"].state, np.asarray(infos["outcome"]) < 0
        est = s[:, [K.S_CUR + C_CX, K.S_CUR + C_CY]]  # its estimate in its body frame, FLU
        yaw = np.asarray(infos["true_pose"]["auv"])[:, 5]
        cur = np.array([(tk.current or (0.0, 0.0, 0.0))[:2] for tk in tanks])
        c, sn = np.cos(yaw), np.sin(yaw)
        truth = np.stack([c * cur[:, 0] + sn * cur[:, 1], -sn * cur[:, 0] + c * cur[:, 1]], axis=1)
        err[t][live] = (est - truth)[live]

    run_episodes(dog_walking_spec(cfg), tanks, list(range(n)), sensor_noise=args.noise == "on", observer=observer,
                 env_kwargs={"preset": "honest"})
    speed = np.sqrt(np.mean(np.sum(np.array([(tk.current or (0.0, 0.0, 0.0))[:2] for tk in tanks]) ** 2, axis=1)))
    print(f"{args.family}, {n} tanks, noise {args.noise}, true current rms {speed:.3f} m/s; {' '.join(args.set)}")
    for t, e in err.items():
        ok = ~np.isnan(e[:, 0])
        along, across = np.sqrt(np.mean(e[ok] ** 2, axis=0))
        print(f"  t = {t * DT:4.0f} s ({ok.sum()} running): error rms along the heading {along:.3f}, across {across:.3f} m/s")


if __name__ == "__main__":
    main()
