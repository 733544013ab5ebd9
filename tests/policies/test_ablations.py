"""Each mechanism switch removes the behaviour it names and nothing else (dogwalk study's ablations).

Open loop: the full controller and the ablated one read the same recorded observation streams (dog
walking's own episodes in case 3 and the obscured tank, where every mechanism acts), so any difference
in their actions comes from the switch alone.
"""

from __future__ import annotations

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env.config import EnvConfig
from dogwalk_baselines.ibvs import BASELINE_OFF, make_ibvs
from dogwalk_policies.dog_walking import MECHANISMS, make_dog_walking, mechanism_options
from tests.helpers import reference_episode

AGENTS = ("asv", "auv")


@pytest.fixture(scope="module")
def streams() -> list[dict[str, np.ndarray]]:
    return [reference_episode("dog_walking", sc, seed=0)["observations"] for sc in ("case3", "obscured_tank")]


def _replay(off: tuple[str, ...], streams: list[dict[str, np.ndarray]]) -> dict[str, list]:
    """Actions and records of a fresh policy with ``off`` switched off, over every stream."""
    env = dogwalk_env.parallel_env(scenario="case1")
    policy = make_dog_walking(env, off=off)
    out: dict[str, list] = {"actions_asv": [], "actions_auv": [], "rec_asv": [], "rec_auv": []}
    for stream in streams:
        policy.reset(0)
        for t in range(len(stream["asv"]) - 1):
            acts = policy.act({a: stream[a][t] for a in AGENTS})
            recs = policy.records()
            for a in AGENTS:
                out[f"actions_{a}"].append(acts[a].copy())
                out[f"rec_{a}"].append(recs[a])
    return out


@pytest.fixture(scope="module")
def full(streams: list[dict[str, np.ndarray]]) -> dict[str, list]:
    return _replay((), streams)


def _same(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return all(x.tobytes() == y.tobytes() for x, y in zip(a, b, strict=True))


def test_every_mechanism_acts_in_the_streams(full: dict[str, list]) -> None:
    """The streams exercise each mechanism, so an ablation has something to remove."""
    assert any(r.k_ratio != 1.0 for r in full["rec_asv"])  # weighting
    assert any(r.level == 2 for r in full["rec_asv"])  # Algorithm I turned the ASV
    assert any(r.lam == -1.0 for r in full["rec_auv"])  # lambda inference flipped lambda
    assert any(r.extra["hold"] > 0 for r in full["rec_auv"])  # avoidance memory held


def test_no_weighting(streams: list, full: dict[str, list]) -> None:
    abl = _replay(("weighting",), streams)
    assert all(r.k_ratio == 1.0 for r in abl["rec_asv"])
    assert not _same(abl["actions_asv"], full["actions_asv"])
    assert _same(abl["actions_auv"], full["actions_auv"])  # the dog is untouched


def test_no_algorithm_i(streams: list, full: dict[str, list]) -> None:
    abl = _replay(("algorithm_i",), streams)
    assert all(r.level != 2 for r in abl["rec_asv"]) and all(r.extra["turns"] == 0 for r in abl["rec_asv"])
    assert not _same(abl["actions_asv"], full["actions_asv"])
    assert _same(abl["actions_auv"], full["actions_auv"])


def test_no_lambda_inference(streams: list, full: dict[str, list]) -> None:
    abl = _replay(("lambda_inference",), streams)
    assert all(r.lam == 1.0 for r in abl["rec_auv"])  # lambda stays lam0
    assert not _same(abl["actions_auv"], full["actions_auv"])
    assert _same(abl["actions_asv"], full["actions_asv"])  # the walker is untouched


def test_no_avoidance_memory(streams: list, full: dict[str, list]) -> None:
    cfg = mechanism_options(("avoidance_memory",))[2]
    assert (cfg.avoid_hold, cfg.d_hold, cfg.memory_range) == (0.0, cfg.d_safe, 0.0)  # no hold, no remembered return
    abl = _replay(("avoidance_memory",), streams)
    assert all(r.extra["hold"] == 0 for r in abl["rec_auv"])
    assert not _same(abl["actions_auv"], full["actions_auv"])
    assert _same(abl["actions_asv"], full["actions_asv"])


def test_the_baseline_is_dog_walking_without_three_mechanisms(streams: list) -> None:
    env = dogwalk_env.parallel_env(scenario="case1")
    base, abl = make_ibvs(env), make_dog_walking(env, off=BASELINE_OFF)
    for stream in streams:
        base.reset(0)
        abl.reset(0)
        for t in range(len(stream["asv"]) - 1):
            obs = {a: stream[a][t] for a in AGENTS}
            x, y = base.act(obs), abl.act(obs)
            assert all(x[a].tobytes() == y[a].tobytes() for a in AGENTS)


def test_unknown_mechanism_is_refused() -> None:
    with pytest.raises(ValueError, match=r"unknown mechanism\(s\) \['levl2'\]"):
        mechanism_options(("levl2",))
    assert set(BASELINE_OFF) < set(MECHANISMS)


def test_no_formation_constraint_lets_an_episode_run_on_after_a_broken_leash() -> None:
    """The study's ``formation_constraint`` switch is the env's episode end of eq. (8): with it off, an
    episode that breaks the leash goes on (and nothing else changes before the break)."""
    from dogwalk.study import parse_study

    study = parse_study({"families": ["case1"], "episodes": 1, "variants": [
        {"name": "on", "policy": "random"}, {"name": "off", "policy": "random", "without": ["formation_constraint"]}]})
    on, off = study.variants
    preset = {"preset": EnvConfig().preset}
    assert on.env_kwargs() == preset and off.env_kwargs() == {"terminate_on_formation_break": False, **preset}
    from dogwalk.study.run import run_unit

    # Seed 3: its random actions lose the tag (17.7 s) before they hit anything (some seeds hit a wall first).
    rec_on, rec_off = run_unit(on, "case1", 1, 3)[0], run_unit(off, "case1", 1, 3)[0]
    assert rec_on["outcome"] == "formation_broken"
    assert rec_off["outcome"] != "formation_broken" and rec_off["time_s"] > rec_on["time_s"]
