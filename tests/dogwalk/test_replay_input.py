"""Malformed ``--from`` records: one EvaluationError line naming the file, the episode and the field, with
what was found and what is allowed; never a traceback, and never a seed silently rounded."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from dogwalk import cli, replay
from dogwalk.errors import EvaluationError
from dogwalk.registry import LEGACY_PRESET

VARIANT = {"policy": "random", "without": [], "config": {}, "env": {"preset": "honest"}}
RECORD = {"policy": "random", "scenario": "case1", "replay": replay.replay_info("case1", "case1", 0, 3, VARIANT)}


def _changed(path: tuple[str, ...], value: Any) -> dict:
    """RECORD with the field at ``path`` set to ``value`` (``...`` deletes it)."""
    rec = copy.deepcopy(RECORD)
    node = rec
    for key in path[:-1]:
        node = node[key]
    if value is ...:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return rec


def _write(tmp_path: Path, episodes: Any) -> Path:
    path = tmp_path / "run.json"
    path.write_text(json.dumps({"episodes": episodes}), encoding="utf-8")
    return path


@pytest.mark.parametrize("record, needles", [
    (1, ["a record is a mapping", "got int 1"]),
    ({"policy": "random"}, ["no 'replay' entry"]),
    (_changed(("replay",), [1]), ["replay must be a mapping", "got list [1]"]),
    (_changed(("replay", "variant"), ...), ["replay.variant is missing", "'variant'"]),
    (_changed(("replay", "variant"), []), ["replay.variant must be a mapping", "got list []"]),
    (_changed(("replay", "seed"), 1.5), ["replay.seed must be an integer >= 0", "got float 1.5"]),
    (_changed(("replay", "base_seed"), True), ["replay.base_seed must be an integer >= 0", "got bool True"]),
    (_changed(("replay", "episode"), -1), ["replay.episode must be an integer >= 0", "got int -1"]),
    (_changed(("replay", "source"), 3), ["replay.source must be a string", "got int 3"]),
    (_changed(("replay", "source"), "nope"), ["replay.source 'nope'", "unknown scenario"]),
    (_changed(("replay", "family"), ["case1"]), ["replay.family must be a string"]),
    (_changed(("replay", "variant", "policy"), ...), ["replay.variant.policy must be a policy name", "got nothing"]),
    (_changed(("replay", "variant", "policy"), 3), ["replay.variant.policy must be a policy name", "got int 3"]),
    (_changed(("replay", "variant", "policy"), "dw"), ["replay.variant: policy 'dw' unknown"]),
    (_changed(("replay", "variant", "env"), [1]), ["replay.variant.env must be a mapping", "got list [1]"]),
    (_changed(("replay", "variant", "without"), "weighting"), ["replay.variant: without must be a list"]),
    (_changed(("replay", "variant", "config"), []), ["replay.variant: config must be a mapping"]),
    (_changed(("variant",), ["a"]), ["variant (the variant's name) must be a string", "got list ['a']"]),
    # Fields that contradict each other: an edited record would replay, and be titled as, another episode.
    (_changed(("replay", "seed"), 7), ["replay.seed 7 is not replay.base_seed + replay.episode (3 + 0)", "edited"]),
    (_changed(("replay", "family"), "case3"), ["replay.family 'case3' is not replay.source 'case1'", "edited"]),
    (_changed(("scenario",), "case3"), ["the record's scenario 'case3' is not its replay's 'case1'", "edited"]),
    (_changed(("policy",), "ibvs"), ["the record's policy 'ibvs' is not its replay's 'random'", "edited"]),
    ({**RECORD, "seed": 9}, ["the record's seed 9 is not its replay's 3", "edited"]),
    # A replay entry that lost its env read as the legacy preset, and replayed an episode never recorded.
    ({**_changed(("replay", "variant", "env"), ...), "preset": "honest"},
     ["the record's preset 'honest' is not its replay's 'ideal' (replay.variant.env)", "edited"]),
    ({**RECORD, "noise": True}, ["the record's noise True is not its replay's False", "edited"]),
    # Parsed before the fields are compared: it was a bare "bad random scenario" line, no file or field.
    (_changed(("replay", "source"), "random:zz"), ["replay.source 'random:zz': bad random scenario"]),
])
def test_malformed_records_name_the_file_the_episode_and_the_field(tmp_path: Path, record: Any,
                                                                   needles: list[str]) -> None:
    path = _write(tmp_path, [RECORD, record])
    with pytest.raises(EvaluationError) as exc:
        replay.load_record(path, 1)
    msg = str(exc.value)
    assert msg.startswith(f"--from {str(path)!r}: episodes[1]: ") and "\n" not in msg, msg
    for needle in needles:
        assert needle in msg, (needle, msg)
    assert replay.load_record(path, 0) == RECORD  # the good record beside it still loads


def test_from_record_alone_names_the_record() -> None:
    with pytest.raises(EvaluationError, match=r"^the record: replay\.seed must be an integer >= 0, got float 1\.5$"):
        replay.from_record(_changed(("replay", "seed"), 1.5))
    with pytest.raises(EvaluationError, match=r"^the record: a record is a mapping .*got int 1$"):
        replay.from_record(1)  # type: ignore[arg-type]


def test_a_good_record_and_a_legacy_one_still_replay(tmp_path: Path) -> None:
    ep = replay.from_record(replay.load_record(_write(tmp_path, [RECORD]), 0))
    assert (ep.seed, ep.label, ep.env_kwargs["preset"]) == (3, "case1", "honest")
    legacy = _changed(("replay", "variant", "env"), ...)  # written before records carried a preset
    assert replay.from_record(legacy).env_kwargs["preset"] == LEGACY_PRESET


@pytest.mark.parametrize("text, needle", [
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ('{"episodes": [' + "9" * 5000 + "]}", "not a readable JSON file"),
])
def test_unreadable_json_names_the_file(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "run.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(EvaluationError) as exc:
        replay.load_record(path, 0)
    assert str(exc.value).startswith(f"--from {str(path)!r}: ") and needle in str(exc.value)


@pytest.mark.parametrize("record, needle", [
    (1, "episodes[0]: a record is a mapping"),
    (_changed(("replay", "variant", "policy"), ...), "episodes[0]: replay.variant.policy"),
    (_changed(("replay", "seed"), 1.5), "episodes[0]: replay.seed must be an integer"),
])
def test_cli_show_from_a_malformed_record_is_one_line_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture, record: Any, needle: str) -> None:
    path, png = _write(tmp_path, [record]), tmp_path / "r.png"
    assert cli.main(["show", "--from", str(path), "--episode", "0", "--out", str(png)]) == 1
    captured = capsys.readouterr()
    # The simulator may say it compiles its kernels (a cold cache); that notice is not the error.
    lines = [ln for ln in captured.err.strip().splitlines() if not ln.startswith("dogwalk_env:")]
    assert "Traceback" not in captured.err
    assert len(lines) == 1 and lines[0].startswith("dogwalk show: error: --from ") and needle in lines[0], lines
    assert not png.exists()
