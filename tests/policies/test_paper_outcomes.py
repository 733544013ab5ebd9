"""The paper's outcome table (docs/paper.md, "The outcome table") on the built-in scenarios.

Fixed seeds, built-in scenarios unchanged, under both env presets: ``ideal`` (the paper's Gazebo-style
robots) and ``honest`` (no DVL, side-wall d_W, the tag as a square; issue 11). The controllers were
tuned on random training tanks, never on these four (docs/controllers.md). Every episode is capped by
the scenario's time limit (the runner's one step cap). Known disagreements with the paper are strict
xfails with the reason, so they show up in every run and flip to failures the day they are fixed.
"""

from __future__ import annotations

import numpy as np
import pytest

from dogwalk import registry
from dogwalk_env.scenarios import load
from dogwalk_policies.runner import EpisodeResult, run_episode

SEED = 0
NOISE_SEEDS = (0, 1, 2, 3, 4)
PRESETS = ("ideal", "honest")
_CACHE: dict[tuple[str, str, int, bool, str], EpisodeResult] = {}
#: Measured (docs/controllers.md, "Measured outcomes"): the baseline gets round case 2's obstacle under
#: both presets, seed 0 (under honest since issue 11's Round 1, under ideal since Round 18's d_safe,
#: d_hold and memory_push, chosen on the training tanks). Reported, not fitted: the built-ins are not
#: tuned on.
_CASE2 = pytest.mark.xfail(strict=True, raises=AssertionError,
                           reason="measured: the baseline gets round case 2 (honest 39.2 s, ideal 43.2 s, "
                           "Round 18); the paper reports it stuck")


#: The paper's lambda rule (Sec. VI-A: the follower's initial choice is left "in all experiments", changed
#: only by Level 2): dog walking with D22 off (docs/controllers.md, Round 15), registered as this name.
PAPER_LAMBDA = "dog_walking_paper"


def _run(policy: str, scenario: str, seed: int = SEED, noise: bool = False, preset: str = "ideal") -> EpisodeResult:
    key = (policy, scenario, seed, noise, preset)
    if key not in _CACHE:
        _CACHE[key] = run_episode(registry.get(policy), load(scenario), seed, sensor_noise=noise,
                                  env_kwargs={"preset": preset})
    return _CACHE[key]


def _cases(scenarios: tuple[str, ...]) -> list:
    """(scenario, preset) pairs, the baseline's case 2 an xfail under both presets."""
    return [pytest.param(sc, pr, marks=_CASE2) if sc == "case2" else (sc, pr) for pr in PRESETS for sc in scenarios]


def _levels(r: EpisodeResult, agent: str) -> set[int]:
    return {rec.level for rec in r.records[agent]}


# ------------------------------------------------------------------------------------ baseline
@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
def test_baseline_reaches_the_target_in_case1(preset: str) -> None:
    r = _run("ibvs", "case1", preset=preset)
    assert r.outcome == "success"
    assert 1 in _levels(r, "auv")  # the AUV's own repulsion avoids the small obstacle


@pytest.mark.slow
@pytest.mark.parametrize("scenario,preset", _cases(("case2", "case3")))
def test_baseline_is_stuck_in_case2_and_case3(scenario: str, preset: str) -> None:
    """Paper: 'stuck, neither robot reaches the target' -- a timeout or a broken formation, never a
    success or a collision. The AUV stays in front of the obstacle at the Omega_S/Omega_I boundary."""
    r = _run("ibvs", scenario, preset=preset)
    assert r.outcome in ("timeout", "formation_broken"), f"{scenario}: {r.outcome} at t = {r.time_s:.1f} s"
    assert r.min_clearance_m > 0.0
    obstacle_x, radius = 2.5, 0.55  # case2.yaml / case3.yaml cylinder
    assert np.max(r.auv_poses[:, 0]) < obstacle_x  # never got past the obstacle's centre
    assert np.max(r.asv_poses[:, 0]) < obstacle_x + radius + 1.0  # nor did the ASV reach the target x = 4.4
    # Stuck at the avoidance: the AUV's repulsion is on for the last 30 s.
    tail = r.records["auv"][-300:]
    assert all(rec.avoiding for rec in tail)


# ---------------------------------------------------------------------------------- dog walking
@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("scenario", ["case1", "case2", "case3", "obscured_tank"])
def test_dog_walking_reaches_the_target(scenario: str, preset: str) -> None:
    r = _run("dog_walking", scenario, preset=preset)
    assert r.outcome == "success", f"{scenario}: {r.outcome} at t = {r.time_s:.1f} s"
    assert r.min_clearance_m > 0.0


@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("policy", ["dog_walking", "ibvs"])
def test_case1_auv_avoids_when_it_meets_the_obstacle(policy: str, preset: str) -> None:
    """The AUV's own repulsion (shared by both policies) starts when it meets the obstacle (t ~ 11 s)."""
    r = _run(policy, "case1", preset=preset)
    first = next(i for i, rec in enumerate(r.records["auv"]) if rec.level == 1)
    assert 5.0 < r.times[first] < 20.0


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="measured: under ideal, in case 1 the ASV's weighting never engages (its tag stays "
                   "out of Omega_I for less than t_o), so dog walking runs the baseline's episode exactly; the "
                   "paper reports a Level 1 pull from about t = 11 s to 17 s")
def test_dog_walking_case1_asv_lets_the_auv_lead() -> None:
    """Level 1 as only dog walking has it: the walker's weighting (K_P / K_V != 1) in about 11-17 s."""
    r = _run("dog_walking", "case1")
    pulled = [r.times[i] for i, rec in enumerate(r.records["asv"]) if rec.level == 1 and rec.k_ratio != 1.0]
    assert pulled and 5.0 < pulled[0] < 20.0


@pytest.mark.slow
def test_dog_walking_case1_honest_walker_yields_while_the_auv_avoids() -> None:
    """Under honest the walker's weighting does engage in case 1, later than the paper's 11-17 s (measured
    20.9-30.8 s, docs/controllers.md "Measured outcomes"), and only while the AUV avoids (Level 1)."""
    r = _run("dog_walking", "case1", preset="honest")
    pulled = [i for i, rec in enumerate(r.records["asv"]) if rec.level == 1 and rec.k_ratio != 1.0]
    avoiding = {i for i, rec in enumerate(r.records["auv"]) if rec.level == 1}
    assert r.success and pulled
    assert all(i in avoiding for i in pulled)


@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
def test_dog_walking_case3_level2_flips_lambda_before_the_auv_passes(preset: str) -> None:
    """Under the paper's lambda rule (lam0 left until Level 2 flips it), as the paper reports case 3."""
    r = _run(PAPER_LAMBDA, "case3", preset=preset)
    assert r.outcome == "success"
    assert 2 in _levels(r, "asv") and 2 in _levels(r, "auv")
    lams = np.array([rec.lam for rec in r.records["auv"]])
    assert lams[0] == 1.0
    flip = int(np.argmax(lams == -1.0))
    assert lams[flip] == -1.0
    obstacle_x = 2.5  # case3.yaml cylinder centre
    passed = int(np.argmax(r.auv_poses[:, 0] > obstacle_x))
    assert r.auv_poses[passed, 0] > obstacle_x
    assert flip < passed
    # It passed on the right (the roomy side), -y of the cylinder at y = 2.75 - 0.55.
    assert r.auv_poses[passed, 1] < 2.2


@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
def test_dog_walking_case3_goes_right_by_its_own_sonar_with_d22(preset: str) -> None:
    """The default (D22): at the first avoidance the AUV's fan shows more room on the right of the
    cylinder, whose centre lies 0.35 m left of the path, so lambda goes to -1 there and the walker
    never has to yank (no Level 2); it passes on the right."""
    r = _run("dog_walking", "case3", preset=preset)
    assert r.outcome == "success"
    assert 2 not in _levels(r, "asv")
    lams = np.array([rec.lam for rec in r.records["auv"]])
    avoiding = np.array([rec.level == 1 for rec in r.records["auv"]])
    assert lams[0] == 1.0
    first = int(np.argmax(avoiding))
    assert avoiding[first] and lams[first] == -1.0 and np.all(lams[:first] == 1.0)
    passed = int(np.argmax(r.auv_poses[:, 0] > 2.5))
    assert first < passed and r.auv_poses[passed, 1] < 2.2


@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
def test_dog_walking_obscured_tank_uses_levels_0_1_2(preset: str) -> None:
    r = _run("dog_walking", "obscured_tank", preset=preset)
    assert {0, 1, 2} <= set(r.levels_used)
    lams = [rec.lam for rec in r.records["auv"]]
    assert -1.0 in lams  # B flips lambda to the right


@pytest.mark.slow
@pytest.mark.parametrize("scenario,preset", _cases(("case2", "case3")))
def test_dog_walking_beats_baseline_where_the_paper_says(scenario: str, preset: str) -> None:
    assert _run("dog_walking", scenario, preset=preset).success and not _run("ibvs", scenario, preset=preset).success


# --------------------------------------------------------------------------------------- noise
@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("scenario", ["case1", "case2", "case3", "obscured_tank"])
def test_dog_walking_with_sensor_noise(scenario: str, preset: str) -> None:
    results = [_run("dog_walking", scenario, seed, noise=True, preset=preset) for seed in NOISE_SEEDS]
    outcomes = [r.outcome for r in results]
    rate = sum(o == "success" for o in outcomes) / len(outcomes)
    print(f"{scenario} ({preset}): noisy success rate {rate:.2f} over seeds {NOISE_SEEDS}: {outcomes}")
    assert "collision" not in outcomes and "formation_broken" not in outcomes
    # Measured 5/5 in every scenario but the honest obscured tank: 3/5 since Round 21 (two timeouts; 4/5
    # before), the noisy obscured tank's known regression of Round 15 (45 of 50 over seeds 10000-10049;
    # README, docs/controllers.md "Measured outcomes"), held at that count; the rest allow one failure.
    assert rate >= (0.6 if (scenario, preset) == ("obscured_tank", "honest") else 0.8)
    assert all(r.min_clearance_m > 0.0 for r in results)
