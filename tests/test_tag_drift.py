"""benchmarks/tag_drift.py (docs/controllers.md, after Round 20): the launch-hold current fit it measures."""

from __future__ import annotations

import numpy as np

from tests.helpers import benchmark_module


def test_the_fit_recovers_the_current_its_model_drifts_in() -> None:
    """Noise-free offsets made by the script's own drift model give back that current."""
    drift = benchmark_module("tag_drift")
    t = np.arange(0.0, 10.0, 0.2)
    for current in (np.array([0.03, -0.05]), np.array([-0.08, 0.0]), np.zeros(2)):
        offsets = np.array([0.1, -0.2]) - drift.model_drift(current, t)
        assert np.allclose(drift.fit_current(t, offsets), current, atol=1e-6)


def test_a_hull_released_at_rest_picks_up_the_current_slowly_across() -> None:
    """Sway has quadratic drag only: 0.1 s after release the hull barely moves over the ground, and 10 s
    after it moves at most of a 0.05 m/s current (not all of it)."""
    drift = benchmark_module("tag_drift")
    x = drift.model_drift(np.array([0.0, 0.05]), np.array([0.0, 0.1, 9.9, 10.0]))
    early, late = (x[1, 1] - x[0, 1]) / 0.1, (x[3, 1] - x[2, 1]) / 0.1
    assert 0.0 < early < 0.01 and 0.03 < late < 0.05
    assert abs(x[3, 0]) < 1e-12  # no current along: no drift along


def test_one_training_tank_gives_an_estimate_near_its_current() -> None:
    """Tank 1 holds 5 s to the end; its fit is within 6 mm/s of the true current (the mount offsets left
    out of the tag's height would put it at 8.6), and within 1.5 mm/s once the ASV's own motion is taken
    off (the diagnostic)."""
    drift = benchmark_module("tag_drift")
    row = drift.one_tank(1, 5.0)
    assert row is not None and row["end"] == "hold"
    assert np.hypot(*(row["estimate"] - row["truth"])) < 0.006
    assert np.hypot(*(row["still"] - row["truth"])) < 0.0015
    assert 0.0 <= row["moved"] < 0.2


def test_a_hold_that_hits_a_wall_is_reported_as_such() -> None:
    """An AUV without thrust drifts downstream: some 10 s holds end early, and the end names the outcome."""
    drift = benchmark_module("tag_drift")
    ends = {drift.one_tank(i, 10.0)["end"] for i in range(12)}
    assert "hold" in ends and any(e.startswith("collision") for e in ends)
