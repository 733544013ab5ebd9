"""The shipped trained AUV: it loads, pairs with its recorded partner, and beats random on case1."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("stable_baselines3")

import dogwalk_env  # noqa: E402
from dogwalk_policies.learned import SHIPPED, load_config, load_model, trained_columns  # noqa: E402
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


def test_shipped_model_reads_the_fields_it_was_trained_on():
    model = load_model("learned_auv")
    fields = dogwalk_env.parallel_env().observation_fields("auv")
    saved = json.loads(SHIPPED["learned_auv"].with_name("observation_fields.json").read_text())
    assert model.fields == tuple(saved["auv"])  # the fields it was trained on, by name
    cols = trained_columns(fields, model.fields)
    assert cols.tolist() == [i for n in saved["auv"] for i in range(fields[n].start, fields[n].stop)]
    assert model.model.observation_space.shape == (len(cols),)
    # A model saved before observation_fields.json read the fields before tag_age.
    assert trained_columns(fields, None).tolist() == list(range(fields["tag_age"].start))
    assert trained_columns(fields, ["tag_yaw", "tag_pixel", "tag_age"]).tolist() == [3, 0, 1, fields["tag_age"].start]
    with pytest.raises(ValueError, match=r"^the model reads observation fields \['dvl'\] this env lacks"):
        trained_columns(fields, ["dvl"])


def test_team_modules_read_the_fields_they_were_trained_on():
    import numpy as np

    from dogwalk_policies.learned_team import LearnedTeam

    env = dogwalk_env.parallel_env()
    old = {"asv": 15, "auv": 12}  # the first shipped team's sizes, before tag_age
    team = LearnedTeam("t", "mappo", {}, {a: (np.zeros(n), np.ones(n)) for a, n in old.items()})
    for a, n in old.items():
        assert team.columns(a, env.observation_fields(a)).tolist() == list(range(n))
    named = LearnedTeam("t", "mappo", {}, {"asv": (np.zeros(3), np.ones(3))}, fields={"asv": ("tag_pixel", "tag_age")})
    assert named.columns("asv", env.observation_fields("asv")).tolist() == [0, 1, 15]
    with pytest.raises(ValueError, match="^the asv module was trained on 15 observation entries, its fields have 16"):
        LearnedTeam("t", "mappo", {}, {"asv": (np.zeros(15), np.ones(15))},
                    fields={"asv": tuple(env.observation_fields("asv"))}).columns("asv", env.observation_fields("asv"))


@pytest.mark.parametrize(("text", "needle"), [
    ("{not json", "is not a training config (JSON:"),
    ('{"agent": "auv", "partner": "dog_walking"}', "needs the string field(s) algo"),
    ("[1, 2]", "needs the string field(s) algo, agent, partner"),
])
def test_a_broken_training_config_is_named(tmp_path, text: str, needle: str) -> None:
    """A model whose config.json is not JSON or lacks a field: the error names that file and the field
    (not a bare KeyError 'algo' or a JSON decoder's position)."""
    import shutil

    shutil.copy(SHIPPED["learned_auv"], tmp_path / "model.zip")
    (tmp_path / "config.json").write_text(text)
    with pytest.raises(ValueError) as info:
        load_config(tmp_path / "model.zip")
    assert str(tmp_path / "config.json") in str(info.value) and needle in str(info.value)
