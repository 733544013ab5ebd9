"""dogwalk study: spec validation, the built-in studies, the run and its output, Ray = local bit for bit."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from dogwalk import cli
from dogwalk.families import random_tank
from dogwalk.study import StudyError, builtin_names, load_study, parse_study, run_study
from dogwalk.study import report
from dogwalk.study.run import StudyResult, run_unit
from dogwalk_policies.runner import run_episodes

SMALL = {
    "name": "small", "episodes": 3, "seed": 7, "families": ["random:1", "case1"],
    "variants": [{"name": "dw", "policy": "dog_walking", "env": {"sensor_noise": True}},
                 {"name": "no memory", "policy": "dog_walking", "without": ["avoidance_memory"]}],
}


def _with(**changes: object) -> dict:
    return {**SMALL, **changes}


# ----------------------------------------------------------------------------------------- validation
@pytest.mark.parametrize("doc, needle", [
    (_with(episods=3), "unknown field(s) ['episods']"),
    (_with(variants=[{"policy": "dog_walking", "without": ["levl2"]}]), "unknown switch(es) ['levl2']"),
    (_with(variants=[{"policy": "dog_walking", "config": {"t0": 4}}]), "unknown DogWalkingConfig field(s) ['t0']"),
    (_with(variants=[{"policy": "dog_walking", "env": {"camera_exposure": 0.1}}]), "unknown env setting(s)"),
    (_with(variants=[{"policy": "dog_walking", "config": {"beta": 2.0}}]), "beta"),
    (_with(variants=[{"policy": "nobody"}]), "policy 'nobody' unknown"),
    (_with(variants=[{"policy": "random", "config": {"t_o": 2.0}}]), "takes no config"),
    (_with(variants=[], grid=None), "has no variant"),
    (_with(variants=None, grid={}), "grid"),
    (_with(variants=None, grid={"config.t_o": []}), "config.t_o must be a non-empty list"),
    (_with(families=["random:x"]), "families[0]"),
    (_with(families=[]), "families must be a non-empty list"),
    (_with(episodes=0), "episodes must be an integer >= 1"),
    (_with(variants=[{"name": "a"}, {"name": "a"}]), "unique"),
    (_with(variants=None, sweeps=[{"parameter": "t_o", "values": [1]}]), "config.FIELD or env.FIELD"),
    (_with(variants=[{"policy": "dog_walking", "env": {"current": [3.0, 0, 0]}}]), "current"),
])
def test_bad_specs_name_the_field(doc: dict, needle: str) -> None:
    with pytest.raises(StudyError) as exc:
        parse_study(doc, "spec.yaml")
    msg = str(exc.value)
    assert needle in msg and "spec.yaml" in msg and "\n" not in msg


def test_dog_walking_paper_variants_keep_the_papers_lambda_rule() -> None:
    """A dog_walking_paper variant's config overrides apply on top of its lambda_room=0 (the registered
    policy's config), and without overrides it is the registered policy's config."""
    study = parse_study(_with(variants=[{"name": "paper", "policy": "dog_walking_paper"},
                                        {"name": "paper t_o", "policy": "dog_walking_paper", "config": {"t_o": 2.0}},
                                        {"name": "paper D22", "policy": "dog_walking_paper",
                                         "config": {"lambda_room": 1.0}}]), "spec.yaml")
    import dogwalk_env
    from dogwalk_policies.dog_walking import DOG_WALKING_PAPER

    env = dogwalk_env.parallel_env(scenario="case1")
    cfgs = [v.policy_spec().make(env).controllers["auv"].cfg for v in study.variants]
    assert cfgs[0] == DOG_WALKING_PAPER.make(env).controllers["auv"].cfg
    assert (cfgs[0].lambda_room, cfgs[1].lambda_room, cfgs[1].t_o, cfgs[2].lambda_room) == (0.0, 0.0, 2.0, 1.0)


def test_builtin_studies_load_and_expand() -> None:
    assert builtin_names() == ["dvl", "honest", "noise", "paper_ablation", "paper_presets", "sensitivity", "stiffness"]
    ablation = load_study("paper_ablation")
    assert {"dog walking", "IBVS baseline", "no weighting", "no Algorithm I", "no lambda inference",
            "no avoidance memory", "no formation constraint"} == {v.label for v in ablation.variants}
    assert "random:1" in ablation.families and ablation.seed >= 10000  # held-out tanks
    sens = load_study("sensitivity")
    swept = {v.swept[0] for v in sens.variants}
    assert {"config.t_o", "config.beta", "config.d_wall_safe", "env.safe_area", "env.noise_scale",
            "env.current", "env.camera_latency", "env.camera_rate_hz"} == swept
    noise = load_study("noise")
    assert {v.swept[1] for v in noise.variants} == {0.0, 0.5, 1.0, 2.0, 4.0, 8.0}
    with pytest.raises(StudyError, match="unknown study 'nope'"):
        load_study("nope")


def test_grid_expands_to_the_product() -> None:
    study = parse_study({"families": ["case1"], "episodes": 1,
                         "grid": {"policy": ["dog_walking", "ibvs"], "config.t_o": [2.0, 4.0, 8.0]}})
    assert len(study.variants) == 6
    assert {(v.policy, dict(v.config)["t_o"]) for v in study.variants} == {
        (p, t) for p in ("dog_walking", "ibvs") for t in (2.0, 4.0, 8.0)}


# ------------------------------------------------------------------------------------------------ run
@pytest.fixture(scope="module")
def small_result():
    return run_study(parse_study(SMALL), progress=False)


def test_records_are_evaluate_records_plus_the_variant(small_result) -> None:
    recs = small_result.episodes
    assert len(recs) == 2 * 2 * 3
    assert [(r["variant"], r["family"], r["episode"], r["seed"]) for r in recs[:3]] == [
        ("dw", "random:1", 0, 7), ("dw", "random:1", 1, 8), ("dw", "random:1", 2, 9)]
    for rec in recs:
        assert rec["replay"]["seed"] == rec["seed"] and rec["replay"]["base_seed"] == 7
        assert {"outcome", "success", "time_s", "levels_used", "collision_with"} <= set(rec)
    rows = {(r["variant"], r["family"]): r for r in small_result.summary}
    assert set(rows) == {(v, f) for v in ("dw", "no memory") for f in ("random:1", "case1")}
    for (v, f), row in rows.items():
        ends = [r["success"] for r in recs if r["variant"] == v and r["family"] == f]
        assert row["successes"] == sum(ends) and row["episodes"] == 3
        lo, hi = row["success_ci95"]
        assert lo <= row["success_rate"] <= hi


def test_a_unit_equals_the_runner_on_the_same_tanks() -> None:
    """Episode i of family F with seed S is evaluate's episode i: tank (S, i), seed S + i."""
    study = parse_study(SMALL)
    recs = run_unit(study.variants[0], "random:1", 3, 7)
    direct = run_episodes(study.variants[0].policy_spec(), [random_tank(7, i, (1, 1)) for i in range(3)], [7, 8, 9],
                          sensor_noise=True)
    assert [r["outcome"] for r in recs] == [d.outcome for d in direct]
    assert [r["reward"] for r in recs] == [d.summary()["reward"] for d in direct]


def test_output_files(small_result, tmp_path: Path) -> None:
    paths = report.write_all(small_result, tmp_path)
    doc = json.loads((tmp_path / "study.json").read_text())
    assert set(doc) == {"meta", "episodes", "summary"} and doc["meta"]["study"] == "small"
    rows = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert len(rows) == 4 and {"variant", "family", "success_rate", "success_ci95"} <= set(rows[0])
    assert (tmp_path / "variants.pdf").read_bytes()[:4] == b"%PDF" and (tmp_path / "outcomes.png").exists()
    assert all(p.exists() for p in paths)


@pytest.mark.parametrize("name", ["dvl", "sensitivity", "honest", "stiffness", "paper_presets"])
def test_figures_keep_their_axes_legends_and_titles_in_the_figure(name: str, tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Six long variant labels (the dvl study's) used to make the variants legend wider than the figure,
    which constrained layout answers by collapsing the axes; the outcome legend sat on the bars. The
    sensitivity study's 76 variants made a legend of 19 rows that left the axes a sliver. The honest and
    dvl variants figures' titles ran past the figure's edge (as saved, through plotting.fit_titles)."""
    from dogwalk.plotting import fit_titles

    study = load_study(name)
    summary = [{"variant": v.label, "family": fam, "success_rate": 0.6, "success_ci95": [0.55, 0.65],
                "collision_rate": 0.05, "formation_break_rate": 0.05, "timeout_rate": 0.3}
               for v in study.variants for fam in study.families]
    figures = []
    monkeypatch.setattr(report, "_save", lambda fig, stem: fit_titles(fig) or figures.append(fig) or [])
    result = StudyResult(study=study, episodes=[], summary=summary)
    report.variant_figure(result, tmp_path)
    report.outcome_figure(result, tmp_path)
    report.sweep_figures(result, tmp_path)
    for fig in figures:
        fig.draw_without_rendering()
        box = fig.bbox
        (legend,) = fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        lb = legend.get_window_extent()
        assert box.x0 <= lb.x0 and lb.x1 <= box.x1 and box.y0 <= lb.y0 and lb.y1 <= box.y1
        for title in [fig._suptitle] + [ax.title for ax in fig.axes]:
            if title is not None and title.get_text():
                tb = title.get_window_extent()
                assert box.x0 <= tb.x0 and tb.x1 <= box.x1 and tb.y1 <= box.y1, title.get_text()
        for ax in fig.axes:
            ab = ax.get_window_extent()
            assert ab.height > 0.15 * box.height and ab.width > 0.2 * box.width / 3
            assert not ab.overlaps(lb)


def _top_to_bottom(ax) -> list[str]:  # noqa: ANN001
    """An axes' y tick labels from the top row down."""
    ticks = sorted(zip(ax.get_yticks(), (t.get_text() for t in ax.get_yticklabels())), reverse=True)
    return [text for _, text in ticks]


def test_many_variants_get_a_row_each_and_no_shared_colours(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Past MAX_BAR_VARIANTS (the sensitivity study's 76) the variants figure names each variant on its own
    row, in the study's order, and tells the families apart by colour and marker (bars repeated tab20's
    colours, and a 76-entry legend could not be matched to them); the outcome figure stacks its bars along
    the rows (76 upright bars made a panel 27 in wide); a few variants keep the grouped bars."""
    import dataclasses

    import matplotlib.colors as mcolors

    figures = []
    monkeypatch.setattr(report, "_save", lambda fig, stem: figures.append(fig) or [])
    study = load_study("sensitivity")
    study = dataclasses.replace(study, families=("random:1", "random"))
    assert len(study.variants) > report.MAX_BAR_VARIANTS
    summary = [{"variant": v.label, "family": fam, "success_rate": 0.5 + 0.004 * k, "success_ci95": [0.4, 0.9]}
               for k, v in enumerate(study.variants) for fam in study.families]
    report.variant_figure(StudyResult(study=study, episodes=[], summary=summary), tmp_path)
    (ax,) = figures[0].axes
    figures[0].draw_without_rendering()
    assert _top_to_bottom(ax) == [v.label for v in study.variants]
    assert not ax.patches  # no bars
    series = [c for c in ax.containers]  # one errorbar per family
    assert len(series) == 2
    styles = {(mcolors.to_hex(c.lines[0].get_color()), c.lines[0].get_marker()) for c in series}
    assert len(styles) == 2 and len({m for _, m in styles}) == 2
    for c, fam in zip(series, study.families):
        assert list(c.lines[0].get_xdata()) == [r["success_rate"] for r in summary if r["family"] == fam]
    (legend,) = figures[0].legends
    assert [t.get_text() for t in legend.get_texts()] == [f"{f} (bar: Wilson 95% interval)" for f in study.families]
    # The outcome breakdown the same way: a horizontal stack per variant, named on the first panel's rows.
    for row in summary:
        row.update(collision_rate=0.1, formation_break_rate=0.0, timeout_rate=0.9 - row["success_rate"])
    report.outcome_figure(StudyResult(study=study, episodes=[], summary=summary), tmp_path)
    first, second = figures[1].axes
    assert _top_to_bottom(first) == [v.label for v in study.variants]
    top = max(first.patches, key=lambda p: (p.get_y(), -p.get_x()))  # the first variant's success bar
    assert top.get_width() == summary[0]["success_rate"] and top.get_height() < 1
    few = dataclasses.replace(study, variants=study.variants[:report.MAX_BAR_VARIANTS])
    report.variant_figure(StudyResult(study=few, episodes=[], summary=summary), tmp_path)
    assert len(figures[2].axes[0].patches) == 2 * report.MAX_BAR_VARIANTS


def test_study_figure_grids_legends_and_labels(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Panels in rows of at most 3, as even as they go (4 families 2 x 2, 5 as 3 + 2: a strip of 5 was 18 in
    wide); a sweep legend's rows pair each line's rate with its interval; the outcome figure names the
    variants under its last row's panels only (a row keeps one bottom margin), and is at least as wide as
    its legend (a one-family, two-variant study's was cut at both edges)."""
    import dataclasses

    assert [report._grid(n) for n in (1, 2, 3, 4, 5, 6, 7)] == [(1, 1), (1, 2), (1, 3), (2, 2), (2, 3), (2, 3),
                                                                 (3, 3)]
    figures = []
    monkeypatch.setattr(report, "_save", lambda fig, stem: figures.append(fig) or [])
    study = load_study("noise")  # five families, a sweep of two policies
    summary = [{"variant": v.label, "family": fam, "success_rate": 0.6, "success_ci95": [0.55, 0.65],
                "collision_rate": 0.05, "formation_break_rate": 0.05, "timeout_rate": 0.3}
               for v in study.variants for fam in study.families]
    report.sweep_figures(StudyResult(study=study, episodes=[], summary=summary), tmp_path)
    (sweep,) = figures
    assert [ax.get_subplotspec().get_geometry()[:2] for ax in sweep.axes] == [(2, 3)] * 5
    (legend,) = sweep.legends
    names = [t.get_text() for t in legend.get_texts()]
    assert legend._ncols == 2 and names == ["dog_walking (success rate)", "ibvs (success rate)", "default value",
                                            "dog_walking (Wilson 95% interval)", "ibvs (Wilson 95% interval)"]
    narrow = dataclasses.replace(study, families=study.families[:1], variants=study.variants[:2])
    for s in (dataclasses.replace(study, families=study.families[:4]), narrow):
        report.outcome_figure(StudyResult(study=s, episodes=[], summary=summary), tmp_path)
        fig = figures[-1]
        fig.draw_without_rendering()
        named = [any(t.get_text() for t in ax.get_xticklabels()) for ax in fig.axes]
        assert named == ([False, False, True, True] if len(fig.axes) == 4 else [True])
        box, lb = fig.bbox, fig.legends[0].get_window_extent()
        assert box.x0 <= lb.x0 and lb.x1 <= box.x1, (lb, box)
    report.outcome_figure(StudyResult(study=study, episodes=[], summary=summary), tmp_path)  # 3 + 2 panels
    assert [any(t.get_text() for t in ax.get_xticklabels()) for ax in figures[-1].axes] == [False] * 3 + [True] * 2
    # Many short variants (the across layout) on one family: the legend still fits.
    many = dataclasses.replace(study, families=study.families[:1], variants=tuple(
        dataclasses.replace(study.variants[0], label=f"v{k}") for k in range(report.MAX_BAR_VARIANTS + 1)))
    rows = [{**summary[0], "variant": v.label, "family": many.families[0]} for v in many.variants]
    report.outcome_figure(StudyResult(study=many, episodes=[], summary=rows), tmp_path)
    figures[-1].draw_without_rendering()
    box, lb = figures[-1].bbox, figures[-1].legends[0].get_window_extent()
    assert box.x0 <= lb.x0 and lb.x1 <= box.x1, (lb, box)


def test_cli_help_names_every_builtin_study(capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["study", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    doc = " ".join((Path(__file__).resolve().parents[2] / "docs" / "cli.md").read_text(encoding="utf-8").split())
    for name in builtin_names():
        assert name in text, name
        assert f"`{name}`" in doc or f" {name}," in doc or f" {name} " in doc, name


def test_sweep_figure_is_drawn(tmp_path: Path) -> None:
    study = parse_study({"families": ["case1"], "episodes": 1, "sweeps": [
        {"parameter": "config.t_o", "values": [2.0, 4.0], "policies": ["dog_walking", "ibvs"]}]})
    result = run_study(study, progress=False)
    paths = report.sweep_figures(result, tmp_path)
    assert [p.name for p in paths] == ["sweep_t_o.pdf", "sweep_t_o.png"]


def test_a_sweep_with_and_without_noise_keeps_two_lines_and_says_so(tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """The same sweep with and without sensor noise: distinct labels (they collided, so the spec was refused
    when the values agreed), one line each in the figure (they merged into one), and the title says the
    presets and the noise."""
    sweep = {"parameter": "config.path_kp", "values": [1.0, 2.0], "policies": ["ibvs"]}
    study = parse_study({"families": ["case1"], "episodes": 1, "sweeps": [
        {**sweep, "env": {"preset": "honest", "sensor_noise": True}}, {**sweep, "env": {"preset": "honest"}}]})
    assert [v.label for v in study.variants] == ["ibvs path_kp=1 (honest, noise)", "ibvs path_kp=2 (honest, noise)",
                                                 "ibvs path_kp=1 (honest)", "ibvs path_kp=2 (honest)"]
    summary = [{"variant": v.label, "family": "case1", "success_rate": 0.5, "success_ci95": [0.1, 0.9]}
               for v in study.variants]
    figures = []
    monkeypatch.setattr(report, "_save", lambda fig, stem: figures.append(fig) or [])
    report.sweep_figures(StudyResult(study=study, episodes=[], summary=summary), tmp_path)
    (fig,) = figures
    names = [line.get_label() for line in fig.axes[0].get_lines() if not line.get_label().startswith("_")]
    assert names == ["ibvs, noise (success rate)", "ibvs, no noise (success rate)", "default value"]
    assert [line.get_linestyle() for line in fig.axes[0].get_lines()[:2]] == ["-", "--"]  # one on the other shows
    assert fig.get_suptitle().endswith("honest preset, sensor noise on and off")


def test_cli_study_with_overrides(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    spec = tmp_path / "s.yaml"
    import yaml

    spec.write_text(yaml.safe_dump(SMALL))
    assert cli.main(["study", str(spec), "--episodes", "2", "--seed", "3", "--out", str(tmp_path / "out"),
                     "--no-figures"]) == 0
    doc = json.loads((tmp_path / "out" / "study.json").read_text())
    assert len(doc["episodes"]) == 2 * 2 * 2 and doc["meta"]["seed"] == 3
    assert doc["meta"]["dogwalk_env_version"] == __import__("dogwalk_env").__version__
    captured = capsys.readouterr()
    table = captured.out
    assert "dw" in table and table.split()[:2] == ["variant", "family"]  # the rows are variants and families
    # Only the noise-free variant on the fixed tank repeats one run: the note names it alone.
    assert "note: 1 row(s) repeat one run in every episode (no memory on case1)" in captured.err
    assert cli.main(["study", str(tmp_path / "missing.yaml")]) == 1
    assert "unknown study" in capsys.readouterr().err


def test_an_interrupted_study_stops_between_steps_and_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                     capsys: pytest.CaptureFixture) -> None:
    """Ctrl-C raised inside the parallel kernel crashed the process (exit 139); the study now polls a flag
    as evaluate does, ends with one line and status 130, and makes no output folder."""
    import yaml

    from dogwalk.study.run import StudyInterrupted

    polls = iter(range(10**6))
    with pytest.raises(StudyInterrupted):
        run_study(parse_study(SMALL), progress=False, cancel=lambda: next(polls) >= 5)

    class SoonInterrupted:  # the CLI's Ctrl-C flag, set a few steps in
        def __init__(self, notice: str | None = None) -> None:
            self.notice = notice

        def __enter__(self) -> SoonInterrupted:
            self.calls = 0
            return self

        def __exit__(self, *exc: object) -> None:
            pass

        def __call__(self) -> bool:
            self.calls += 1
            return self.calls > 5

    monkeypatch.setattr(cli, "Interrupt", SoonInterrupted)
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump(SMALL))
    out = tmp_path / "out"
    assert cli.main(["study", str(spec), "--out", str(out)]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"dogwalk study: interrupted; nothing was written to {out}" and not out.exists()


def test_a_second_study_into_a_folder_replaces_the_first_ones_outputs(small_result, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "sweep_t_o.png").write_bytes(b"an earlier study's figure")
    report.write_all(small_result, out, figures=False)  # no earlier study.json: nothing removed
    assert (out / "sweep_t_o.png").exists()
    report.write_all(small_result, out, figures=False)  # now the folder held a study: its stale figure goes
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "study.json", "summary.csv"]


@pytest.mark.parametrize("earlier", [True, False])
def test_a_write_stopped_while_drawing_leaves_the_folder_as_it_was(small_result, tmp_path: Path, earlier: bool,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """A Ctrl-C while the last figure is drawn: the JSON and the first figures were new and the rest the
    earlier study's, with the stale ones kept. Now nothing moves in, and a folder made for it goes again."""
    out = tmp_path / "out" if earlier else tmp_path / "made" / "out"
    if earlier:
        out.mkdir()
        (out / "study.json").write_text("the earlier study")
        (out / "outcomes.png").write_bytes(b"its figure")

    def stopped(*args: object) -> list[Path]:
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "outcome_figure", stopped)
    with pytest.raises(KeyboardInterrupt):
        report.write_all(small_result, out)
    if earlier:
        assert {p.name: p.read_bytes() for p in out.iterdir()} == {"study.json": b"the earlier study",
                                                                    "outcomes.png": b"its figure"}
    else:
        assert not (tmp_path / "made").exists()  # the folders it made for the study go again


def test_a_folder_where_a_figure_goes_is_named_before_any_file_moves(small_result, tmp_path: Path) -> None:
    """The renames stopped at the folder: the new JSON sat beside no outcome figure."""
    (tmp_path / "outcomes.png").mkdir()
    with pytest.raises(IsADirectoryError, match="a folder stands where the study writes a file") as err:
        report.write_all(small_result, tmp_path)
    assert err.value.filename == str(tmp_path / "outcomes.png")
    assert [p.name for p in tmp_path.iterdir()] == ["outcomes.png"]


def test_two_sweeps_of_one_field_name_get_a_figure_each(tmp_path: Path) -> None:
    """config.sonar_beams and env.sonar_beams both drew sweep_sonar_beams: the second replaced the first."""
    doc = {"name": "beams", "episodes": 1, "seed": 0, "families": ["case1"],
           "sweeps": [{"parameter": f"{where}.sonar_beams", "values": [8, 16], "policies": ["dog_walking"],
                       "env": {"preset": preset}} for where, preset in (("config", "honest"), ("env", "ideal"))]}
    report.write_all(run_study(parse_study(doc), progress=False), tmp_path)
    assert sorted(p.name for p in tmp_path.glob("sweep_*.pdf")) == ["sweep_config_sonar_beams.pdf",
                                                                  "sweep_env_sonar_beams.pdf"]


def test_an_empty_out_is_refused_not_read_as_the_default(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert cli.main(["study", "dvl", "--episodes", "1", "--out", ""]) == 1
    assert capsys.readouterr().err.strip() == "dogwalk study: error: --out needs a folder name, got an empty string"
    assert not (tmp_path / "runs").exists()


# ------------------------------------------------------------------------------------------------ Ray
@pytest.fixture(scope="module")
def ray_cluster():
    """Join the cluster .ci/run started (`ray start --head`), or start one here and stop it after."""
    pytest.importorskip("ray", reason="the ray extra is not installed (pip install -e '.[ray]')")
    ray_exe = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
    up = subprocess.run([ray_exe, "status"], capture_output=True, text=True, timeout=60).returncode == 0
    if not up:
        subprocess.run([ray_exe, "start", "--head", "--num-cpus", "2", "--disable-usage-stats"], check=True,
                       capture_output=True, timeout=180)
    yield "auto"
    if not up:
        subprocess.run([ray_exe, "stop", "--force"], capture_output=True, timeout=120)


def test_an_interrupted_ray_study_cancels_its_tasks(ray_cluster: str) -> None:
    from dogwalk.study.run import StudyInterrupted

    with pytest.raises(StudyInterrupted):
        run_study(parse_study(SMALL), progress=False, ray_address=ray_cluster, cancel=lambda: True)


def test_ray_run_equals_the_local_run(ray_cluster: str, small_result) -> None:
    remote = run_study(parse_study(SMALL), progress=False, ray_address=ray_cluster)
    assert remote.episodes == small_result.episodes
    assert remote.summary == small_result.summary
    assert remote.meta["ray"] == "auto"
