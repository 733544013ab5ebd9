"""Bad study files: every field of the wrong type, a repeated key, deep nesting or an alias bomb is one
StudyError line naming the file and the field, never a traceback or a value silently changed."""

from __future__ import annotations

from pathlib import Path

import pytest

from dogwalk import cli
from dogwalk.study import StudyError, load_study, parse_study
from dogwalk.study.spec import MAX_EPISODES
from dogwalk_env.scenarios.files import MAX_FILE_BYTES

HEAD = "families: [case1]\n"
SWEEP = "sweeps: [{parameter: config.t_o, values: [1]%s}]\n"
# Six levels of nine aliases: 9**6 leaves if anything walks it.
BOMB = ("&f [&e [&d [&c [&b [&a [1,2,3,4,5,6,7,8,9],*a,*a,*a,*a,*a,*a,*a,*a],*b,*b,*b,*b,*b,*b,*b,*b],"
        "*c,*c,*c,*c,*c,*c,*c,*c],*d,*d,*d,*d,*d,*d,*d,*d],*e,*e,*e,*e,*e,*e,*e,*e]")


def _load(tmp_path: Path, text: str) -> tuple[Path, str]:
    path = tmp_path / "spec.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(StudyError) as exc:
        load_study(str(path))
    return path, str(exc.value)


@pytest.mark.parametrize("text, needles", [
    # sweeps: wrong containers, a lone name read letter by letter, an empty policy list
    (HEAD + SWEEP % ", env: [1]", ["sweeps[0]: env must be a mapping", "got list [1]"]),
    (HEAD + SWEEP % ", policies: 5", ["sweeps[0]: policies must be a list", "got int 5"]),
    (HEAD + SWEEP % ", policies: dog_walking", ["sweeps[0]: policies must be a list", "(write [dog_walking])"]),
    (HEAD + SWEEP % ", policies: []", ["sweeps[0]: policies must be a non-empty list"]),
    (HEAD + SWEEP % ", policies: [dw]", ["sweeps[0]: policies: unknown policy(ies) ['dw']"]),
    (HEAD + SWEEP % ", without: weighting", ["sweeps[0]: without must be a list of switches", "(write [weighting])"]),
    (HEAD + SWEEP % ", env: {preset: real}", ["sweeps[0] (config.t_o=1): env: preset must be one of"]),
    # variants: wrong containers, non-string names and policies, a falsy non-list
    (HEAD + "variants: [{without: weighting}]\n", ["variants[0]: without must be a list of switches"]),
    (HEAD + "variants: [{without: false}]\n", ["variants[0]: without must be a list", "got bool False"]),
    (HEAD + "variants: [{config: []}]\n", ["variants[0]: config must be a mapping", "got list []"]),
    (HEAD + "variants: [{env: x}]\n", ["variants[0]: env must be a mapping", "got str 'x'"]),
    (HEAD + "variants: [{name: [x]}]\n", ["variants[0]: name must be a string", "got list ['x']"]),
    (HEAD + "variants: [{policy: [dog_walking]}]\n", ["variants[0]: policy must be a policy name"]),
    (HEAD + "variants: [{config: {1: 2, t0: 3}}]\n",
     ["variants[0]: config: unknown DogWalkingConfig field(s) ['1', 't0']"]),
    (HEAD + "variants: [{config: {t_o: " + "9" * 400 + "}}]\n", ["variants[0]: config: t_o is out of range"]),
    (HEAD + "variants: [{env: {camera_latency: " + "9" * 400 + "}}]\n", ["variants[0]: env: camera_latency"]),
    (HEAD + "variants: [{env: {current: [" + "9" * 400 + ", 0, 0]}}]\n", ["variants[0]: env: current"]),
    (HEAD + "variants: [1]\n", ["variants[0]: a variant is a mapping", "got int 1"]),
    # top level: name and description are strings, not stringified
    ("name: [x]\n" + HEAD + "variants: [{}]\n", ["name must be a string", "got list ['x']"]),
    ("description: [1, 2]\n" + HEAD + "variants: [{}]\n", ["description must be a string", "got list [1, 2]"]),
    (HEAD + "grid: {policy: dog_walking}\n", ["grid: policy must be a non-empty list", "got str 'dog_walking'"]),
    # the loader: a repeated key at any depth, nesting too deep to read
    (HEAD + "variants: [{}]\nvariants: [{name: b}]\n", ["duplicate key 'variants' (line 3)"]),
    (HEAD + "variants: [{name: a, name: b}]\n", ["duplicate key 'name' (line 2)"]),
    (HEAD + "variants: " + "[" * 5000 + "]" * 5000 + "\n", ["nested too deeply", "a study needs 5 levels"]),
    (HEAD + "variants: [{name: a}\n", ["not valid YAML", "line 3"]),  # the scenario files' reader, its lines
])
def test_bad_study_files_are_one_line_naming_the_field(tmp_path: Path, text: str, needles: list[str]) -> None:
    path, msg = _load(tmp_path, text)
    assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
    for needle in needles:
        assert needle in msg, (needle, msg)


@pytest.mark.parametrize("where", ["variants: [{env: {current: %s}}]\n", "variants: [{policy: %s}]\n",
                                   "variants: [{config: {t_o: %s}}]\n",
                                   "sweeps: [{parameter: config.t_o, values: %s}]\n"])
def test_an_alias_bomb_is_refused_in_a_short_line(tmp_path: Path, where: str) -> None:
    _, msg = _load(tmp_path, HEAD + where % BOMB)
    assert len(msg) < 600 and "\n" not in msg, msg[:1000]


def test_a_grid_too_large_is_refused_before_it_is_built(tmp_path: Path) -> None:
    keys = ["config.t_o", "config.beta", "config.p_max", "config.path_kp", "config.d_wall_safe", "env.noise_scale",
            "config.lambda_room"]
    aliases = ", ".join(f"{k}: *a" for k in keys[1:])
    text = HEAD + f"grid: {{{keys[0]}: &a [1, 2, 3, 4, 5, 6, 7, 8, 9, 10], {aliases}}}\n"
    _, msg = _load(tmp_path, text)
    assert f"grid: the grid has {10 ** len(keys)} combinations, more than {MAX_EPISODES}" in msg


def test_a_huge_study_file_is_refused_unread(tmp_path: Path) -> None:
    _, msg = _load(tmp_path, HEAD + "variants: [{}]\n" + "#" * MAX_FILE_BYTES + "\n")
    assert "larger than 1 MiB" in msg


@pytest.mark.parametrize("doc, needle", [
    ({"families": ["case1"], "name": 5, "variants": [{}]}, "name must be a string, got int 5"),
    ({"families": ["case1"], "description": {"a": 1}, "variants": [{}]}, "description must be a string"),
    ({"families": ["case1"], "variants": [{"name": 3}]}, "variants[0]: name must be a string"),
    ({"families": ["case1"], "sweeps": [{"parameter": "config.t_o", "values": [1], "env": (1,)}]},
     "sweeps[0]: env must be a mapping"),
])
def test_parse_study_refuses_non_strings_and_wrong_containers(doc: dict, needle: str) -> None:
    with pytest.raises(StudyError) as exc:
        parse_study(doc, "spec.yaml")
    assert needle in str(exc.value) and str(exc.value).startswith("spec.yaml: ")


def test_good_specs_are_read_as_before(tmp_path: Path) -> None:
    """Null means absent; a sweep's policies, switches and env reach every variant, labels unchanged."""
    path = tmp_path / "good.yaml"
    path.write_text(HEAD + "name:\ndescription: '  two\n  words  '\nvariants: [{name: a, without: , config: , env: }]\n"
                    "sweeps: [{parameter: config.t_o, values: [1, 2.5], policies: [dog_walking, ibvs], "
                    "without: [weighting], env: {preset: ideal, safe_area: [0.3, 0.4]}}]\n", encoding="utf-8")
    study = load_study(str(path))
    assert (study.name, study.description) == ("good", "two words")
    assert [v.label for v in study.variants] == ["a", "dog_walking t_o=1 (ideal)", "dog_walking t_o=2.5 (ideal)",
                                                 "ibvs t_o=1 (ideal)", "ibvs t_o=2.5 (ideal)"]
    assert all(v.off == ("weighting",) and dict(v.env) == {"preset": "ideal", "safe_area": (0.3, 0.4)}
               for v in study.variants[1:])


@pytest.mark.parametrize("text, needle", [
    (HEAD + SWEEP % ", env: [1]", "sweeps[0]: env must be a mapping"),
    (HEAD + SWEEP % ", policies: dog_walking", "sweeps[0]: policies must be a list"),
    (HEAD + "variants: [{}]\nvariants: [{name: b}]\n", "duplicate key 'variants'"),
    (HEAD + "variants: " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
])
def test_cli_study_bad_file_is_one_line_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture,
                                                          text: str, needle: str) -> None:
    path, out = tmp_path / "spec.yaml", tmp_path / "out"
    path.write_text(text, encoding="utf-8")
    assert cli.main(["study", str(path), "--episodes", "1", "--no-figures", "--out", str(out)]) == 1
    captured = capsys.readouterr()
    # The simulator may say it compiles its kernels (a cold cache); that notice is not the error.
    lines = [ln for ln in captured.err.strip().splitlines() if not ln.startswith("dogwalk_env:")]
    assert captured.out == "" and "Traceback" not in captured.err
    assert len(lines) == 1 and lines[0].startswith(f"dogwalk study: error: {path}: ") and needle in lines[0], lines
    assert not out.exists()


def test_a_sweep_env_that_needs_the_swept_value_is_taken() -> None:
    """A sweep's own env is checked with each swept value in it: a 4 Hz camera needs dt = 1 / (4 n), which
    the swept dt gives and the default dt (0.1 s) does not."""
    study = parse_study({"families": ["case1"], "episodes": 1, "sweeps": [
        {"parameter": "env.dt", "values": [0.25, 0.125], "env": {"camera_rate_hz": 4}}]})
    assert [v.label for v in study.variants] == ["dog_walking dt=0.25", "dog_walking dt=0.125"]
    with pytest.raises(StudyError, match="camera_rate_hz"):  # a swept value that does not fit is still refused
        parse_study({"families": ["case1"], "sweeps": [
            {"parameter": "env.dt", "values": [0.25, 0.1], "env": {"camera_rate_hz": 4}}]})
