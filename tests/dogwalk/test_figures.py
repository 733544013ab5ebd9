"""Figures and animations a reader could put in a paper (issue 14 items 14, 15 and 16).

Vector output and ``--dpi``; mathtext symbols with units; legends that explain every kind of artist drawn
(levels, shaded level bands, start / end / target markers, obstacle kinds, Omega_S bounds, the collision
point); titles carrying the scenario label as given, the seed and the noise; ``evaluate --plots-episodes``;
annotated animation frames (clock, playback rate, scale bar, robot labels, colour legend) and an MP4
written without imageio's resize warning; the command summary in docs/cli.md.

Episodes run on short copies of built-in tanks with the ``random`` policy or the stand-in below.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import logging
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("matplotlib")
pytest.importorskip("imageio")

from dogwalk import animation, cli, figure_text, plotting  # noqa: E402
from dogwalk import registry  # noqa: E402
from dogwalk_env.hulls import ASV_DRAFT  # noqa: E402
from dogwalk_env.scenarios import load  # noqa: E402
from dogwalk_policies.base import Controller, ControllerRecord, MultiAgentPolicy  # noqa: E402
from dogwalk_policies.spec import PolicySpec  # noqa: E402
from tests.helpers import episode, write_short_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SYMBOLS = ("K_P", "K_V", "d_O", "d_W", "Omega", "lambda")  # must appear only inside $...$


class _Levels(Controller):
    """Zero command; the ASV reports Level 1 from step 10, the AUV Level 2 from step 30 (max: 0, 1, 2)."""

    def __init__(self, agent, fields, dt, size):  # noqa: ANN001 -- test stand-in
        super().__init__(agent, fields, dt)
        self.size, self.k = size, 0

    def reset(self, seed=None):  # noqa: ANN001
        self.k = 0

    def act(self, observation):  # noqa: ANN001
        if self.agent == "asv":
            self.record = ControllerRecord(level=1 if self.k >= 10 else 0, lam=float("nan"), k_ratio=1.5)
        else:
            self.record = ControllerRecord(level=2 if self.k >= 30 else 0, lam=1.0, k_ratio=float("nan"))
        self.k += 1
        return np.zeros(self.size, dtype=np.float32)


def _make_levels(env):  # noqa: ANN001
    return MultiAgentPolicy({a: _Levels(a, env.observation_fields(a), env.config.dt, env.action_space(a).shape[0])
                             for a in env.possible_agents}, name="figures_levels")


registry.register(PolicySpec("figures_levels", _make_levels))


@pytest.fixture(scope="module")
def short_yaml(tmp_path_factory: pytest.TempPathFactory) -> str:
    return write_short_scenario(tmp_path_factory.mktemp("figures"), 4.8)


@pytest.fixture(scope="module")
def obstacle_yaml(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A short empty tank with one obstacle of each kind, far from the robots: surface-piercing, in the
    AUV's depth band (submerged), and below the AUV (it passes over)."""
    data = load("empty").to_dict()
    depth = data["tank"]["depth"] if isinstance(data.get("tank"), dict) else 2.5
    data["name"], data["time_limit"] = "kinds", 5.0
    data["obstacles"] = [
        {"shape": "cylinder", "x": 3.5, "y": 0.6, "radius": 0.2, "z_min": -depth, "z_max": 0.0},
        {"shape": "cylinder", "x": 4.3, "y": 0.6, "radius": 0.2, "z_min": -depth, "z_max": -0.9},
        {"shape": "cylinder", "x": 3.9, "y": 3.4, "radius": 0.2, "z_min": -depth, "z_max": -2.0},
    ]
    path = tmp_path_factory.mktemp("kinds") / "kinds.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return str(path)


def _legend_labels(ax) -> list[str]:  # noqa: ANN001
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg is not None else []


def _all_texts(fig) -> list[str]:  # noqa: ANN001
    import matplotlib.text

    return [t.get_text() for t in fig.findobj(matplotlib.text.Text) if t.get_text()]


# ------------------------------------------------------------------------------ 1. vector and dpi
def test_show_writes_vector_pdf_and_svg(short_yaml: str, tmp_path: Path) -> None:
    for suffix in (".pdf", ".svg"):
        out = tmp_path / f"episode{suffix}"
        assert cli.main(["show", "--policy", "random", "--scenario", short_yaml, "--out", str(out)]) == 0
        data = out.read_bytes()
        if suffix == ".pdf":
            assert data.startswith(b"%PDF")
            assert b"/Subtype /Image" not in data  # no raster image inside: lines, patches and text only
            assert data.count(b"/Type /Font") >= 1  # text kept as text (embedded font)
            assert b"/Type3" not in data.replace(b" ", b"")  # TrueType (Type 42), as journals ask
        else:
            text = data.decode("utf-8")
            assert "<svg" in text and "<image" not in text
            assert text.count("<path") > 20
        # The same episode gives the same file, byte for byte (no date; SVG's clip and marker ids from a
        # fixed salt, not a random one).
        again = tmp_path / f"again{suffix}"
        assert cli.main(["show", "--policy", "random", "--scenario", short_yaml, "--out", str(again)]) == 0
        assert again.read_bytes() == data


def test_show_dpi_scales_png(short_yaml: str, tmp_path: Path) -> None:
    import matplotlib.image

    widths = {}
    for dpi in (50, 100):
        out = tmp_path / f"dpi{dpi}.png"
        assert cli.main(["show", "--policy", "random", "--scenario", short_yaml, "--dpi", str(dpi),
                         "--out", str(out)]) == 0
        widths[dpi] = matplotlib.image.imread(str(out)).shape[1]
    assert abs(widths[100] - 2 * widths[50]) <= 2
    assert cli.main(["show", "--policy", "random", "--scenario", short_yaml, "--dpi", "0",
                     "--out", str(tmp_path / "bad.png")]) == 2


# -------------------------------------------------------------------- 2. mathtext symbols, units
def test_labels_are_mathtext_with_units(short_yaml: str) -> None:
    res = episode("figures_levels", short_yaml)
    fig = plotting.episode_figure(res, load(short_yaml))
    top, *series = fig.axes
    assert "(m)" in top.get_xlabel() and "(m)" in top.get_ylabel()
    ylabels = [ax.get_ylabel() for ax in series]
    assert all("$" in y for y in ylabels), ylabels
    joined = " ".join(ylabels)
    for needle in (r"$d_O$ (m)", r"$d_W$ (m)", r"$\lambda$", r"$K_P/K_V$", "(px)"):
        assert needle in joined, (needle, ylabels)
    assert "(s)" in series[-1].get_xlabel() or any("(s)" in ax.get_xlabel() for ax in series)
    for text in _all_texts(fig):  # no symbol spelled as plain text anywhere (titles, legends, labels)
        outside = re.sub(r"\$[^$]*\$", "", text)
        for sym in SYMBOLS:
            assert sym not in outside, (sym, text)


# ------------------------------------------------------------------------- 3. legends explain all
def test_legends_explain_everything_drawn(obstacle_yaml: str) -> None:
    res = episode("figures_levels", obstacle_yaml)
    assert set(plotting.step_levels(res).tolist()) == {0, 1, 2}
    fig = plotting.episode_figure(res, load(obstacle_yaml))
    top, cam, sonar, wall, gains = fig.axes[:5]
    labels = _legend_labels(top)
    for needle in ("Level 0", "Level 1", "Level 2", "ASV", "AUV", "start", "end", "target", "planned path",
                   "tank wall", "surface-piercing", "in the AUV's depth band", "below the AUV"):
        assert any(needle in lab for lab in labels), (needle, labels)
    assert not any("collision" in lab for lab in labels)  # none happened
    cam_labels = _legend_labels(cam)
    for needle in (r"$u - c_x$", r"$v - c_y$", r"$\Omega_S$", "image edge", "Level 1 active", "Level 2 active"):
        assert any(needle in lab for lab in cam_labels), (needle, cam_labels)
    # No two of the camera panel's legend entries look alike (the two image edges were one grey dotted swatch).
    import matplotlib.colors as mcolors
    import matplotlib.lines as mlines

    swatches = [(mcolors.to_hex(h.get_color()), str(h.get_linestyle())) for h in cam.get_legend().legend_handles
                if isinstance(h, mlines.Line2D)]
    assert len(set(swatches)) == len(swatches), swatches
    assert any("max range" in lab for lab in _legend_labels(sonar))
    assert any(r"$d_W$" in lab for lab in _legend_labels(wall))
    gain_labels = _legend_labels(gains)
    assert any(r"$\lambda$" in lab for lab in gain_labels) and any(r"$K_P/K_V$" in lab for lab in gain_labels)
    # Every obstacle kind drawn has its own fill colour, and the legend's patch shows that colour.
    import matplotlib.patches as mpatches

    drawn = {mcolors.to_hex(p.get_facecolor()) for p in top.patches if isinstance(p, mpatches.Circle)}
    shown = {mcolors.to_hex(h.get_facecolor()) for h in top.get_legend().legend_handles
             if isinstance(h, mpatches.Patch) and h.get_fill()}
    assert len(drawn) == 3 and drawn <= shown


def test_legend_lists_only_obstacle_kinds_present(short_yaml: str) -> None:
    res = episode("random", short_yaml)
    labels = _legend_labels(plotting.episode_figure(res, load(short_yaml)).axes[0])
    kinds = [st["label"] for st in plotting.OBSTACLE_STYLES.values()]
    assert not set(kinds) & set(labels), labels  # the empty tank has none
    drawn = set(plotting.step_levels(res).tolist())
    assert [lab for lab in labels if lab.startswith("Level")] == \
        [f"Level {k}: {plotting.LEVEL_NAMES[k]}" for k in sorted(drawn)]  # only the levels the lines show


def test_obstacle_kind_follows_depth() -> None:
    sc = load("case1")
    ob = sc.obstacles[0]
    assert plotting.obstacle_kind(ob, sc) == "auv_band"
    assert plotting.obstacle_kind(dataclasses.replace(ob, z_max=0.0), sc) == "surface"
    assert plotting.obstacle_kind(dataclasses.replace(ob, z_max=-0.5 * ASV_DRAFT), sc) == "surface"
    assert plotting.obstacle_kind(dataclasses.replace(ob, z_max=-2.2), sc) == "below_auv"


# ------------------------------------------------------------------------ 3. (item 15) collisions
def _marker_lines(ax, label_part: str) -> list:  # noqa: ANN001
    return [ln for ln in ax.get_lines() if label_part in (ln.get_label() or "")]


def test_collision_marker_exactly_when_collided(short_yaml: str) -> None:
    res = episode("random", short_yaml)
    assert res.outcome != "collision"
    top = plotting.episode_figure(res, load(short_yaml)).axes[0]
    assert not _marker_lines(top, "collision") and not any("collision" in s for s in _legend_labels(top))

    hit = dataclasses.replace(res, outcome="collision", collision_with={"asv": "none", "auv": "wall"})
    top = plotting.episode_figure(hit, load(short_yaml)).axes[0]
    marks = _marker_lines(top, "collision")
    assert len(marks) == 1
    assert np.allclose(np.ravel(marks[0].get_xydata()), hit.auv_poses[-1, :2])  # at the AUV's last pose
    assert "collision: AUV with wall" in _legend_labels(top)
    assert "collision: AUV with wall" in top.get_title()

    both = dataclasses.replace(res, outcome="collision", collision_with={"asv": "robot", "auv": "robot"})
    fig = plotting.comparison_figure([res, both], load(short_yaml))
    assert not _marker_lines(fig.axes[0], "collision") and len(_marker_lines(fig.axes[1], "collision")) == 2
    labels = [lab for ax in fig.axes for lab in _legend_labels(ax)]
    assert "collision: ASV with AUV" in labels and "collision: AUV with ASV" in labels


# --------------------------------------------------------------------- 4. evaluate --plots-episodes
def test_evaluate_plots_every_failure(short_yaml: str, tmp_path: Path) -> None:
    out, js = tmp_path / "plots", tmp_path / "run.json"
    assert cli.main(["evaluate", "--policy", "random", "--policy", "figures_levels", "--scenario", short_yaml,
                     "--episodes", "3", "--seed", "4", "--plots", str(out), "--plots-episodes", "failures",
                     "--json", str(js)]) == 0
    records = json.loads(js.read_text())["episodes"]
    failed = sorted({r["episode"] for r in records if not r["success"]})
    assert failed  # neither policy reaches the target in 4.8 s
    assert sorted(p.name for p in out.iterdir()) == [f"short_ep{i}.png" for i in failed]

    first = tmp_path / "first"
    assert cli.main(["evaluate", "--policy", "random", "--scenario", short_yaml, "--episodes", "2",
                     "--plots", str(first)]) == 0
    assert sorted(p.name for p in first.iterdir()) == ["short.png"]  # the default stays cheap: episode 0
    vector = tmp_path / "vector"
    assert cli.main(["evaluate", "--policy", "random", "--scenario", short_yaml, "--episodes", "1",
                     "--plots", str(vector), "--plots-format", "pdf"]) == 0
    (pdf,) = vector.iterdir()
    assert pdf.name == "short.pdf" and pdf.read_bytes().startswith(b"%PDF")


def test_evaluate_plots_no_failures_makes_no_folder(short_yaml: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plots"
    monkeypatch.setattr(plotting, "episodes_to_plot", lambda episodes, which: {})  # as if every episode succeeded
    assert cli.main(["evaluate", "--policy", "random", "--scenario", short_yaml, "--episodes", "1", "--plots",
                     str(out), "--plots-episodes", "failures"]) == 0
    assert "no episodes to plot" in capsys.readouterr().err and not out.exists()


def test_plot_selection() -> None:
    recs = [{"policy": p, "scenario": "s", "episode": i, "success": ok}
            for p, i, ok in (("a", 0, True), ("b", 0, True), ("a", 1, False), ("b", 1, True), ("a", 2, True),
                             ("b", 2, False))]
    assert plotting.episodes_to_plot(recs, "first") == {"s": [0]}
    assert plotting.episodes_to_plot(recs, "failures") == {"s": [1, 2]}
    assert plotting.episodes_to_plot(recs, "all") == {"s": [0, 1, 2]}


# ------------------------------------------------------------------------------------ 5. titles
def test_titles_carry_label_seed_and_noise(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    figs = []
    real_save = plotting.save_figure

    def capture(fig, path, dpi=None):  # noqa: ANN001, ANN202
        figs.append(fig)
        return real_save(fig, path, dpi=dpi)

    monkeypatch.setattr(plotting, "save_figure", capture)
    assert cli.main(["show", "--policy", "random", "--scenario", "random:1-2", "--seed", "3", "--noise",
                     "--out", str(tmp_path / "r.png")]) == 0
    title = figs[0].axes[0].get_title()
    assert "random:1-2" in title and "seed 3" in title and "noise on" in title, title

    res = episode("random", write_short_scenario(tmp_path, 2.0))
    fig = plotting.comparison_figure([res], load("empty"), label="random:2", episode=5)
    sup = fig.get_suptitle()
    assert "random:2" in sup and "episode 5" in sup and f"seed {res.seed}" in sup and "noise off" in sup, sup


def test_a_long_title_is_broken_to_fit_the_figure(short_yaml: str, tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """A file tank is labelled by its path: a long one ran the episode title past the figure's left edge.
    As saved, the title is broken at spaces and after a path's "/" (never inside $...$), the text is
    otherwise the same, and a figure whose titles fit is saved byte for byte as without the fitting (its
    measuring draw once moved every figure's axes by a pixel)."""
    res = episode("random", short_yaml)
    long = "/home/someone/experiments/2026-12/tanks/a_rather_long_folder_name/obstacle_course_number_seventeen.yaml"
    fig = plotting.episode_figure(res, load(short_yaml), label=long)
    before = fig.axes[0].get_title()
    plotting.save_figure(fig, tmp_path / "long.pdf")
    after = fig.axes[0].get_title()
    assert after.count("\n") > before.count("\n")
    assert re.sub(r"\s+", "", after) == re.sub(r"\s+", "", before)  # only breaks added
    assert all(line.count("$") % 2 == 0 for line in after.split("\n"))
    fig.draw_without_rendering()
    box, title = fig.bbox, fig.axes[0].title.get_window_extent()
    assert box.x0 <= title.x0 and title.x1 <= box.x1, after
    short = plotting.episode_figure(res, load(short_yaml), label="case1")
    kept = short.axes[0].get_title()
    plotting.save_figure(short, tmp_path / "fitted.png")
    assert short.axes[0].get_title() == kept
    monkeypatch.setattr(plotting, "fit_titles", lambda fig: None)
    plotting.save_figure(plotting.episode_figure(res, load(short_yaml), label="case1"), tmp_path / "plain.png")
    assert (tmp_path / "fitted.png").read_bytes() == (tmp_path / "plain.png").read_bytes()


def test_title_breaks_keep_mathtext_whole_and_read_a_lone_dollar_as_text() -> None:
    """Breaks fall between words and after a path's "/", never inside a $...$ span; a line with an odd
    number of unescaped "$" is plain text to matplotlib, so its "$" holds nothing together."""
    pieces = figure_text._words(r"ASV LiDAR ($d_W < 0$: wall on the left) at runs/a/b.yaml")
    assert [p for _, p in pieces] == ["ASV", "LiDAR", "($d_W < 0$:", "wall", "on", "the", "left)", "at", "runs/",
                                      "a/", "b.yaml"]
    assert "".join(j + p for j, p in pieces) == r"ASV LiDAR ($d_W < 0$: wall on the left) at runs/a/b.yaml"
    lone = figure_text._words("each tank costs $5 to build")
    assert [p for _, p in lone] == ["each", "tank", "costs", "$5", "to", "build"]
    escaped = figure_text._words(r"costs \$5 per tank, $\lambda$ each")
    assert [p for _, p in escaped] == ["costs", r"\$5", "per", "tank,", r"$\lambda$", "each"]


def test_left_titles_and_pyplot_figures_are_fitted_too(tmp_path: Path) -> None:
    """A left-aligned axes title is fitted from its own left edge; fitting a pyplot figure leaves no second
    pyplot figure open (the measuring copy registers itself with pyplot)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3, 2), layout="constrained")
    ax.set_title("a left title that is far too long for a figure three inches wide", loc="left")
    before = plt.get_fignums()
    plotting.save_figure(fig, tmp_path / "left.png")
    assert plt.get_fignums() == before
    title = ax._left_title
    assert "\n" in title.get_text()
    fig.draw_without_rendering()
    assert title.get_window_extent().x1 <= fig.bbox.x1
    plt.close(fig)


# ------------------------------------------------------------------------------- 6. animations
def test_annotated_frames_show_clock_scale_labels_and_legend(short_yaml: str) -> None:
    sc = load(short_yaml)
    res = episode("random", short_yaml)
    raw = next(iter(animation.render_frames(registry.get("random"), sc, 0)))
    a = animation.annotate_frame(raw, sc, 1.0, speedup=5.0, asv_xy=res.asv_poses[0], auv_xyz=res.auv_poses[0])
    b = animation.annotate_frame(raw, sc, 12.5, speedup=5.0, asv_xy=res.asv_poses[0], auv_xyz=res.auv_poses[0])
    assert a.shape == b.shape and a.shape[1] == raw.shape[1] and a.shape[0] > raw.shape[0]
    rows, cols = np.nonzero(np.any(a != b, axis=2))
    assert rows.size > 0  # the clock changed ...
    box = animation.clock_box(raw.shape[1])
    assert rows.min() >= box[0] and rows.max() < box[1] and cols.min() >= box[2] and cols.max() < box[3]  # ... only
    texts = animation.frame_texts(12.5, 5.0)
    assert "t = 12.5 s" in texts and "playback 5x" in texts and "1 m" in texts
    assert animation.playback_speedup(animation.FRAME_EVERY_S, animation.ANIMATION_FPS) == 5.0
    legend = [label for label, _ in animation.frame_legend()]
    for needle in ("ASV", "AUV", "target", "planned path", "sees tag", "sonar"):
        assert any(needle.lower() in lab.lower() for lab in legend), (needle, legend)
    # The robot labels are drawn: frames with and without positions differ outside the clock.
    c = animation.annotate_frame(raw, sc, 12.5, speedup=5.0)
    assert np.any(b != c)


def test_show_gif_is_annotated(short_yaml: str, tmp_path: Path) -> None:
    import imageio.v3 as iio

    out = tmp_path / "anim.gif"
    assert cli.main(["show", "--policy", "random", "--scenario", short_yaml, "--out", str(out)]) == 0
    frames = iio.imread(out, index=None)
    raw = next(iter(animation.render_frames(registry.get("random"), load(short_yaml), 0)))
    assert frames.shape[1] > raw.shape[0] // animation.ANIMATION_SHRINK  # header and legend added
    box = animation.clock_box(raw.shape[1])
    s = animation.ANIMATION_SHRINK
    clock = (slice(box[0] // s, box[1] // s), slice(box[2] // s, box[3] // s))
    assert not np.array_equal(frames[1][clock], frames[2][clock])  # the clock ticks between frames


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None, reason="needs imageio-ffmpeg")
def test_mp4_writes_without_resize_warning(tmp_path: Path, caplog: pytest.LogCaptureFixture,
                                           capfd: pytest.CaptureFixture) -> None:
    import imageio.v3 as iio

    frames = [np.full((1071, 800, 3), v, dtype=np.uint8) for v in (10, 120, 240)]  # 1071 / 2 = 536: not x16
    out = tmp_path / "a.mp4"
    with caplog.at_level(logging.WARNING), warnings.catch_warnings():
        warnings.simplefilter("error")
        assert animation.write_animation(frames, out) == 3
    assert not [r for r in caplog.records if "macro_block_size" in r.getMessage()], caplog.text
    assert "macro_block_size" not in capfd.readouterr().err
    back = iio.imread(out, index=None)
    assert back.shape[0] == 3 and back.shape[1] % 16 == 0 and back.shape[2] == 400


# ---------------------------------------------------------------------------------- 7. the docs
def test_evaluate_help_names_random_families(capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["evaluate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "random:K" in text and "random:MIN-MAX" in text and "--plots-episodes" in text
    assert "+current" in text and "--preset {ideal,honest}" in text


def test_cli_doc_summary_is_complete() -> None:
    doc = (REPO / "docs" / "cli.md").read_text(encoding="utf-8")
    summary = doc.split("```")[1]
    for needle in ("dogwalk train", "--no-batch", "random:K", "random:MIN-MAX", "--plots-episodes", "--dpi",
                   "pdf", "svg", "--preset", "+current"):
        assert needle in summary, needle
    assert "dogwalk-env[viz]" not in doc and 'pip install -e ".[viz]"' in doc
