"""Tune the dog walking controllers on the TRAINING family of random tanks (issue 11).

Training family: random tanks of seed 0, episodes 0-499 (``random:1`` and ``random``), never the four
built-ins nor the held-out family (seed 10000). One line per (policy, family, noise):
success / collision / timeout / formation_broken rates with Wilson 95 % intervals, and the mean lambda
flips and Algorithm I turns per episode. Example::

    python benchmarks/tune_controllers.py --episodes 500 --set yaw_rate_window=1.5 --policy dog_walking
    python benchmarks/tune_controllers.py --policy dog_walking --without algorithm_i --hits --noise off
    python benchmarks/tune_controllers.py --policy dog_walking --noise off --set memory_box=0.4,0.8,0.6 reverse_range=0

About 3-6 s per 500 episodes once the kernels are compiled.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from dogwalk.families import parse_family, random_tank
from dogwalk.stats import wilson_interval
from dogwalk_baselines.ibvs import ibvs_spec
from dogwalk_policies import kernels as K
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.runner import run_episodes


def _value(text: str) -> Any:
    """A --set value: int, float, true/false, else the string."""
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def run(policy: str, family: str, episodes: int, seed: int, noise: bool, preset: str,
        cfg: DogWalkingConfig, off: tuple[str, ...] = (), env: dict[str, Any] | None = None, first: int = 0) -> dict[str, Any]:
    """One (policy, family, noise) cell: outcome counts and controller event means."""
    fam = parse_family(family)
    if fam is None:
        raise ValueError(f"family must be random, random:K or either +current (training tanks), got {family!r}")
    tanks = [random_tank(seed, i, fam.counts, fam.current_max) for i in range(first, first + episodes)]
    spec = dog_walking_spec(cfg, off) if policy == "dog_walking" else ibvs_spec(cfg)
    flips, turns, stalls = np.zeros(episodes), np.zeros(episodes), np.zeros(episodes)
    # Weighting pulses (rising edges of K_P = beta K_V), steps weighted, and reversals of the ASV's sway
    # command (|sway| > 0.05 with the sign of the last such command flipped): the "staircase".
    engaged, weighted_steps, reversals = np.zeros(episodes), np.zeros(episodes), np.zeros(episodes)
    offset = [0]
    last: dict[str, Any] = {}

    def observer(env: Any, pol: Any, t: int, infos: Any) -> None:
        # The controllers' own counters after every step, while the tank runs (an ended tank repeats its
        # last frame, which D17 would read as a stall).
        n = env.n_envs
        sl = slice(offset[0], offset[0] + n)
        live = last["running"] if t > 0 else np.ones(n, bool)
        asv, auv = pol.controllers["asv"].state, pol.controllers["auv"].state
        flips[sl] = np.where(live, auv[:, K.S_D_FLIPS], flips[sl])
        turns[sl] = np.where(live, asv[:, K.S_T_FIRED], turns[sl])  # Algorithm I's and D17's
        stalls[sl] = np.where(live, asv[:, K.S_ST_FIRED], stalls[sl])
        w = asv[:, K.S_W_WEIGHTED] > 0.5
        if t == 0:
            act = pol.act
            last.update(running=np.ones(n, bool), w=w.copy(), sign=np.zeros(n), act=None)

            def recording_act(obs: Any) -> Any:
                last["act"] = act(obs)
                return last["act"]
            pol.act = recording_act
            return
        run_ = last["running"]
        engaged[sl] += run_ & w & ~last["w"]
        weighted_steps[sl] += run_ & w
        sway = np.asarray(last["act"]["asv"])[:, 1]
        sgn = np.where(np.abs(sway) > 0.05, np.sign(sway), 0.0)
        reversals[sl] += run_ & (sgn != 0) & (last["sign"] != 0) & (sgn != last["sign"])
        last["sign"] = np.where(sgn != 0, sgn, last["sign"])
        last["w"] = w.copy()
        last["running"] = run_ & (np.asarray(infos["outcome"]) < 0)

    results = []
    size = 512
    for start in range(0, episodes, size):
        offset[0] = start
        seeds = [seed + first + i for i in range(start, min(episodes, start + size))]  # env seed S + i, as `evaluate`
        results += run_episodes(spec, tanks[start:start + size], seeds, sensor_noise=noise, observer=observer,
                                env_kwargs={"preset": preset, **(env or {})})
    outcomes = [r.outcome for r in results]
    out: dict[str, Any] = {"n": episodes}
    for name in ("success", "collision", "timeout", "formation_broken"):
        out[name] = sum(o == name for o in outcomes)
    out["flips"], out["turns"], out["stalls"] = float(flips.mean()), float(turns.mean()), float(stalls.mean())
    out["pulses"], out["reversals"] = float(engaged.mean()), float(reversals.mean())
    # Mean length of a weighting engagement (s); 0.1 s control step.
    out["pulse_s"] = float(weighted_steps.sum() / max(engaged.sum(), 1) * 0.1)
    hits: dict[str, int] = {}
    for r in results:
        if r.outcome == "collision":
            key = "+".join(f"{a}:{w}" for a, w in sorted(r.collision_with.items()) if w not in ("", "none"))
            hits[key] = hits.get(key, 0) + 1
    out["hits"] = hits
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", nargs="+", default=["dog_walking", "ibvs"], choices=("dog_walking", "ibvs"),
                    help="the paper's lambda rule (dog_walking_paper) is --policy dog_walking --set lambda_room=0")
    ap.add_argument("--families", nargs="+", default=["random:1", "random"])
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--first", type=int, default=0, help="first tank (500: the training family's check split)")
    ap.add_argument("--preset", default="honest")
    ap.add_argument("--noise", choices=["off", "on", "both"], default="both")
    ap.add_argument("--without", nargs="*", default=[], help="dog walking mechanisms switched off")
    ap.add_argument("--hits", action="store_true", help="also print what each collision hit")
    ap.add_argument("--set", nargs="*", default=[], help="DogWalkingConfig overrides, field=value")
    ap.add_argument("--env", nargs="*", default=[], help="EnvConfig overrides (diagnostics), field=value")
    args = ap.parse_args()
    changes, env = _pairs(args.set), _pairs(args.env)
    cfg = DogWalkingConfig().replace(**changes)
    noises = {"off": [False], "on": [True], "both": [False, True]}[args.noise]
    for policy in args.policy:
        for family in args.families:
            for noise in noises:
                t0 = time.perf_counter()
                r = run(policy, family, args.episodes, args.seed, noise, args.preset, cfg, tuple(args.without), env, args.first)
                n = r["n"]
                lo, hi = wilson_interval(r["success"], n)
                off = " ".join("-" + w for w in args.without)
                print(f"{policy:11s} {family:8s} noise={int(noise)} {args.preset} n={n}@{args.first} "
                      f"success {r['success'] / n:.3f} [{lo:.3f},{hi:.3f}] coll {r['collision'] / n:.3f} "
                      f"timeout {r['timeout'] / n:.3f} fb {r['formation_broken'] / n:.3f} "
                      f"flips {r['flips']:.2f} turns {r['turns']:.2f} (stall {r['stalls']:.2f}) pulses {r['pulses']:.1f} x {r['pulse_s']:.1f} s "
                      f"sway rev {r['reversals']:.1f} ({time.perf_counter() - t0:.0f} s) "
                      f"{item_str(changes)} {item_str(env)} {off}" + (f" hits {r['hits']}" if args.hits else ""),
                      flush=True)


def _pairs(items: list[str]) -> dict[str, Any]:
    """FIELD=VALUE words as a dict (a comma-separated value becomes a tuple)."""
    out: dict[str, Any] = {}
    for item in items:
        key, _, val = item.partition("=")
        out[key] = tuple(_value(v) for v in val.split(",")) if "," in val else _value(val)
    return out


def item_str(changes: dict[str, Any]) -> str:
    """The overrides as FIELD=VALUE words."""
    return " ".join(f"{k}={v}" for k, v in changes.items())


if __name__ == "__main__":
    main()
