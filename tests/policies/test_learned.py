"""The shipped trained AUV: it loads, pairs with its recorded partner, and beats random on case1."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("stable_baselines3")

from dogwalk_policies.learned import SHIPPED, load_config  # noqa: E402
from tests.helpers import episode  # noqa: E402


def test_shipped_model_is_small_and_documented():
    path = SHIPPED["learned_auv"]
    assert path.exists()
    assert path.stat().st_size < 400_000  # a small MLP checkpoint
    config = load_config(path)
    assert config["agent"] == "auv" and config["partner"] == "dog_walking"
    assert json.dumps(config)  # plain JSON


def test_learned_auv_beats_random_on_case1():
    learned = episode("learned_auv", "case1", seed=0)
    random = episode("random", "case1", seed=0)
    assert learned.policy == "learned_auv"
    assert learned.success and not random.success
    assert learned.reward > random.reward
    assert learned.min_clearance_m > 0.0
