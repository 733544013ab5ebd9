"""A study's output: one JSON, a CSV of the summary, and the figures (vector PDF and PNG).

* ``study.json``: ``{"meta", "episodes", "summary"}``; each episode record is the ``dogwalk evaluate``
  record plus ``variant``, ``family``, ``base_seed`` and ``replay`` (what reproduces it); each summary row
  is the evaluate summary row keyed by ``variant`` and ``family``.
* ``summary.csv``: the summary rows, one per (variant, family).
* ``sweep_<parameter>.pdf/.png``: success rate against each swept parameter with its Wilson 95% band,
  one line per policy, one panel per family (``sweep_t_o``: the field's name; ``sweep_config_sonar_beams``
  in full where two swept parameters share a field name).
* ``variants.pdf/.png``: success rate per variant and family with 95% intervals (grouped bars; past 20
  variants a dot plot, a row per variant).
* ``outcomes.pdf/.png``: the outcome breakdown (success / collision / formation broken / timeout) stacked,
  one panel per family (past 20 variants, stacked along a row per variant).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import math
import os
import re
import shutil
import signal
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Final

from dogwalk.study.run import StudyResult
from dogwalk_env import atomic
from dogwalk_env.atomic import write_text

OUTCOME_COLOURS: Final[dict[str, str]] = {"success_rate": "#2ca02c", "collision_rate": "#d62728",
                                          "formation_break_rate": "#9467bd", "timeout_rate": "#7f7f7f"}
OUTCOME_LABELS: Final[dict[str, str]] = {"success_rate": "success", "collision_rate": "collision",
                                         "formation_break_rate": "formation broken", "timeout_rate": "timeout"}
#: How a swept parameter is labelled on an axis (mathtext symbols, units).
AXIS_LABELS: Final[dict[str, str]] = {
    "config.t_o": r"interval time $t_o$ (s)", "config.beta": r"weighting coefficient $\beta$",
    "config.d_wall_safe": r"wall safe distance $d^S_S$ (m)", "config.d_safe": r"obstacle safe distance $d^U_S$ (m)",
    "env.safe_area": r"$\Omega_S$ half-size (normalised image x)",
    "env.noise_scale": r"sensor noise ($\times$ default levels)",
    "env.current": r"current along the tank $x$ (m/s)",
    "config.path_kp": r"ASV path gain path_kp (1/m)",
    "config.p_max": r"walker path command $P u^S_{\max}$ (normalised)",
    "env.camera_latency": "camera latency, capture to controller (s)",
    "env.camera_rate_hz": "camera frame rate (Hz)",
}


def write_json(result: StudyResult, path: Path) -> Path:
    doc = {"meta": result.meta, "episodes": result.episodes, "summary": result.summary}
    atomic.write_json(path, doc, indent=1, end="\n")
    return path


def write_csv(result: StudyResult, path: Path) -> Path:
    import io

    rows = result.summary
    buf = io.StringIO()
    keys = list(rows[0]) if rows else []
    writer = csv.DictWriter(buf, fieldnames=keys)
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{row[k][0]};{row[k][1]}" if isinstance(row[k], list) else row[k]) for k in keys})
    write_text(path, buf.getvalue())
    return path


def _figure(figsize: tuple[float, float]) -> Any:
    from dogwalk.plotting import _figure as figure

    return figure(figsize)


def _save(fig: Any, stem: Path) -> list[Path]:
    # Through plotting.save_figure: written whole, fonts embedded as TrueType, no creation date.
    from dogwalk.plotting import fit_titles, save_figure

    fit_titles(fig)  # once for both formats
    return [save_figure(fig, stem.with_suffix(suffix), dpi=150, fit=False) for suffix in (".pdf", ".png")]


def _rows(result: StudyResult) -> dict[tuple[str, str], Mapping[str, Any]]:
    return {(r["variant"], r["family"]): r for r in result.summary}


#: What a sweep figure's legend says of a line and of its band.
_RATE, _BAND = "(success rate)", "(Wilson 95% interval)"
#: Per line of a sweep figure (cycled): markers and dashes that tell overlapping lines apart.
_MARKERS, _DASHES = ("o", "s", "^", "D", "v"), ("-", "--", "-.", ":")


def _conditions(variants: Sequence[Any]) -> str:
    """The presets and the sensor noise of ``variants``, for a figure's title."""
    presets = sorted({v.preset for v in variants})
    noise = sorted({v.sensor_noise for v in variants})
    said = " and ".join(presets) + (" preset" if len(presets) == 1 else " presets")
    return f"{said}, sensor noise {'on' if noise == [True] else 'off' if noise == [False] else 'on and off'}"


def _grid(panels: int, most: int = 3) -> tuple[int, int]:
    """(rows, columns) of a grid of ``panels`` with at most ``most`` columns, its rows as even as they go
    (4 panels are 2 x 2, not 3 + 1 with two empty cells; 5 are 3 + 2, not a strip 18 in wide)."""
    rows = max(1, math.ceil(panels / most))
    cols = max(1, math.ceil(panels / rows))
    return rows, cols


def _legend_columns(labels: Sequence[str], width_in: float, most: int = 3) -> int:
    """As many legend columns (at most ``most``) as fit ``width_in`` at fontsize 7."""
    fits = [k for k in range(1, min(most, len(labels)) + 1) if _legend_width([labels] * k) <= width_in]
    return max(fits, default=1)


def sweep_figures(result: StudyResult, out_dir: Path) -> list[Path]:
    """One figure per swept parameter: success rate vs value, band = Wilson 95% interval."""
    study, rows = result.study, _rows(result)
    params = sorted({v.swept[0] for v in study.variants if v.swept is not None and _numeric(v.swept[1])})
    paths: list[Path] = []
    short = [p.split(".")[-1] for p in params]
    for param in params:
        # Named by the field (sweep_t_o), or in full where two sweeps share one (config. and env.sonar_beams).
        stem = param.split(".")[-1] if short.count(param.split(".")[-1]) == 1 else param.replace(".", "_")
        variants = [v for v in study.variants if v.swept is not None and v.swept[0] == param]
        # One line per (policy, preset, noise); the preset and the noise are named only where they vary.
        lines = list(dict.fromkeys((v.policy, v.preset, v.sensor_noise) for v in variants))
        presets, noises = {p for _, p, _ in lines}, {n for _, _, n in lines}
        names = [", ".join([pol] + ([preset] if len(presets) > 1 else [])
                           + (["noise" if noisy else "no noise"] if len(noises) > 1 else []))
                 for pol, preset, noisy in lines]
        fams = list(study.families)
        nrows, cols = _grid(len(fams))
        # At least as wide as the legend's two columns: "<name> (success rate)" | "<name> (Wilson 95% interval)".
        legend = _legend_width([[f"{n} {_RATE}" for n in names], [f"{n} {_BAND}" for n in names]])
        fig = _figure((max(5.5, 3.6 * cols, legend), 3.2 * nrows + 0.5 + 0.15 * (len(lines) + 1)))
        axes = [fig.add_subplot(nrows, cols, k + 1) for k in range(len(fams))]
        for ax, fam in zip(axes, fams):
            for k, ((pol, preset, noisy), name) in enumerate(zip(lines, names)):
                pts = sorted((_numeric(v.swept[1]), rows[(v.label, fam)]) for v in variants
                             if (v.policy, v.preset, v.sensor_noise) == (pol, preset, noisy))
                xs = [x for x, _ in pts]
                ys = [r["success_rate"] for _, r in pts]
                lo = [r["success_ci95"][0] for _, r in pts]
                hi = [r["success_ci95"][1] for _, r in pts]
                # Marker and dash differ per line, so a line lying on another still shows.
                (line,) = ax.plot(xs, ys, marker=_MARKERS[k % len(_MARKERS)], ls=_DASHES[k % len(_DASHES)],
                                  mfc="none" if k % 2 else None, label=f"{name} {_RATE}")
                ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.15, label=f"{name} {_BAND}")
            default = _default_value(param)
            if default is not None:
                ax.axvline(default, color="black", ls=":", lw=1, label="default value")
            ax.set_title(f"{fam}, n = {study.episodes} per point", fontsize=9)
            ax.set_xlabel(AXIS_LABELS.get(param, param))
            ax.set_ylim(-0.02, 1.02)
            ax.grid(alpha=0.3)
        for k, ax in enumerate(axes):
            if k % cols == 0:
                ax.set_ylabel("success rate")
        # One row per line: its success rate, then its interval (the legend fills column by column, so the
        # rates and the default marker go first, the intervals second).
        handles, names = axes[0].get_legend_handles_labels()
        rates = [k for k, n in enumerate(names) if not n.endswith(_BAND)]
        bands = [k for k, n in enumerate(names) if n.endswith(_BAND)]
        order = rates + bands
        fig.legend([handles[k] for k in order], [names[k] for k in order], loc="outside lower center",
                   ncols=2 if bands else 1, fontsize=7)
        fig.suptitle(f"{study.name}, seed {study.seed}; {_conditions(variants)}", fontsize=10)
        paths += _save(fig, out_dir / f"sweep_{stem}")
    return paths


#: A legend entry's width at fontsize 7 (in): the handle and padding, and per label character (DejaVu Sans).
LEGEND_ENTRY_IN, LEGEND_CHAR_IN = 0.5, 0.045


def _legend_width(columns: Sequence[Sequence[str]]) -> float:
    """The width (in) of a legend whose columns hold these labels: each column as wide as its longest
    entry, and the frame's padding (a figure narrower than its legend cuts it, or collapses its axes)."""
    return sum(LEGEND_ENTRY_IN + LEGEND_CHAR_IN * max(map(len, col), default=0) for col in columns) + 0.3


#: Past this many variants the variants figure is a dot plot with a row per variant (bars would repeat
#: tab20's colours, and a legend of that many entries cannot be matched to the bars by eye).
MAX_BAR_VARIANTS: Final[int] = 20


def variant_figure(result: StudyResult, out_dir: Path) -> list[Path]:
    """Success rate of every variant on every family, with Wilson 95% intervals: grouped bars, or for more
    than :data:`MAX_BAR_VARIANTS` variants a dot plot with each variant named on its own row."""
    study, rows = result.study, _rows(result)
    labels = [v.label for v in study.variants]
    fams = list(study.families)
    n = len(labels)
    if n > MAX_BAR_VARIANTS:
        return _variant_dots(result, out_dir)
    width = 0.8 / n
    # The legend in as few rows of at most 4 entries as hold it, filled evenly, and the figure at least as
    # wide as a row of its longest label (about LEGEND_CHAR_IN per character at 7 pt): with constrained
    # layout a legend wider than the figure collapses the axes.
    ncols = max(1, math.ceil(n / max(1, math.ceil(n / 4))))
    row = _legend_width([labels] * ncols)
    # Taller for every legend row past two, so a study of many variants keeps its axes readable.
    legend_rows = math.ceil(n / ncols)
    fig = _figure((max(6.0, 1.1 * len(fams) * max(1.0, n / 5), row), 3.8 + 0.16 * max(0, legend_rows - 2)))
    ax = fig.add_subplot(1, 1, 1)
    cmap = _colours(n)
    for k, lab in enumerate(labels):
        xs = [f + (k - (n - 1) / 2) * width for f in range(len(fams))]
        rates = [rows[(lab, fam)]["success_rate"] for fam in fams]
        lo = [r - rows[(lab, fam)]["success_ci95"][0] for fam, r in zip(fams, rates)]
        hi = [rows[(lab, fam)]["success_ci95"][1] - r for fam, r in zip(fams, rates)]
        ax.bar(xs, rates, width=width, color=cmap[k], label=lab)
        ax.errorbar(xs, rates, yerr=[lo, hi], fmt="none", ecolor="black", elinewidth=0.8, capsize=2)
    ax.set_xticks(range(len(fams)), fams)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (whiskers: Wilson 95% interval)")
    ax.set_title(f"{study.name}: success rate per variant, n = {study.episodes} episodes per bar (seed {study.seed}; "
                 f"{_conditions(study.variants)})", fontsize=9)
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7, ncols=ncols, loc="outside lower center")
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, out_dir / "variants")


def _variant_dots(result: StudyResult, out_dir: Path) -> list[Path]:
    """The variants figure for many variants: a row per variant (top to bottom in the study's order), a
    marker per family, the Wilson 95% interval as a horizontal bar."""
    study, rows = result.study, _rows(result)
    labels = [v.label for v in study.variants]
    fams = list(study.families)
    n, width = len(labels), max(map(len, labels), default=0)
    fig = _figure((max(6.0, 3.5 + LEGEND_CHAR_IN * width), 1.4 + 0.17 * n))
    ax = fig.add_subplot(1, 1, 1)
    colours = _colours(len(fams))
    for f, fam in enumerate(fams):
        # The families of one variant within a band of 0.36 about its row, the first on top.
        offset = (f - (len(fams) - 1) / 2) * 0.36 / (len(fams) - 1) if len(fams) > 1 else 0.0
        ys = [n - 1 - k - offset for k in range(n)]
        rates = [rows[(lab, fam)]["success_rate"] for lab in labels]
        lo = [r - rows[(lab, fam)]["success_ci95"][0] for lab, r in zip(labels, rates)]
        hi = [rows[(lab, fam)]["success_ci95"][1] - r for lab, r in zip(labels, rates)]
        ax.errorbar(rates, ys, xerr=[lo, hi], fmt=_MARKERS[f % len(_MARKERS)], color=colours[f], ms=4,
                    elinewidth=0.9, capsize=2, label=f"{fam} (bar: Wilson 95% interval)")
    ax.set_yticks(range(n), labels[::-1], fontsize=7)
    for y in range(n - 1):  # rows told apart where several families share one
        ax.axhline(y + 0.5, color="0.85", lw=0.5, zorder=0)
    ax.set_ylim(-0.5, n - 0.5)
    ax.set_xlim(0, 1.02)
    ax.set_xlabel("success rate")
    ax.grid(axis="x", alpha=0.3)
    fig.suptitle(f"{study.name}: success rate per variant\nn = {study.episodes} episodes per point (seed "
                 f"{study.seed}; {_conditions(study.variants)})", fontsize=9)
    handles, names = ax.get_legend_handles_labels()
    fig.legend(handles, names, fontsize=7, ncols=_legend_columns(names, fig.get_figwidth()), loc="outside lower center")
    return _save(fig, out_dir / "variants")


def outcome_figure(result: StudyResult, out_dir: Path) -> list[Path]:
    """How the episodes ended (success / collision / formation broken / timeout), per variant and family."""
    study, rows = result.study, _rows(result)
    labels = [v.label for v in study.variants]
    fams = list(study.families)
    nrows, cols = _grid(len(fams))
    # Many variants: a horizontal bar per variant, named on its row (as the variants figure's dot plot).
    across = len(labels) > MAX_BAR_VARIANTS
    # At least as wide as the legend's one row (a narrow study's cut it at both edges).
    legend = _legend_width([[name] for name in OUTCOME_LABELS.values()])
    if across:
        width = LEGEND_CHAR_IN * max(map(len, labels), default=0)
        fig = _figure((max(width + 2.6 * cols, legend), (1.0 + 0.17 * len(labels)) * nrows + 0.8))
    else:
        fig = _figure((max(max(3.2, 0.35 * len(labels) + 1.2) * cols, legend), 3.0 * nrows + 0.6))
    places = range(len(labels))[::-1] if across else range(len(labels))  # across: the first on top
    for k, fam in enumerate(fams):
        ax = fig.add_subplot(nrows, cols, k + 1)
        bottom = [0.0] * len(labels)
        for key, colour in OUTCOME_COLOURS.items():
            vals = [rows[(lab, fam)][key] for lab in labels]
            if across:
                ax.barh(places, vals, left=bottom, color=colour, label=OUTCOME_LABELS[key])
            else:
                ax.bar(places, vals, bottom=bottom, color=colour, label=OUTCOME_LABELS[key])
            bottom = [b + v for b, v in zip(bottom, vals)]
        ax.set_title(f"{fam}, n = {study.episodes}", fontsize=9)
        if across:
            ax.set_xlim(0, 1.02)
            ax.set_ylim(-0.6, len(labels) - 0.4)
            ax.set_yticks(places, labels if k % cols == 0 else [""] * len(labels), fontsize=7)
            ax.set_xlabel("fraction of episodes")
            continue
        ax.set_ylim(0, 1.02)
        ax.set_yticks([0, 0.25, 0.5, 0.75, 1])
        # Every panel has the same variants in the same order: named under the last row's panels only (a row
        # keeps one bottom margin for all its panels, so labels under one panel of a row cost the whole row).
        last_row = k >= (nrows - 1) * cols
        ax.set_xticks(places, labels if last_row else [""] * len(labels), rotation=60, ha="right", fontsize=7)
        if k % cols == 0:
            ax.set_ylabel("fraction of episodes")
    # one legend for every panel, below them (inside a panel it would cover the bars)
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7, ncols=len(OUTCOME_COLOURS), loc="outside lower center")
    fig.suptitle(f"{study.name}: outcome breakdown (seed {study.seed}; {_conditions(study.variants)})", fontsize=10)
    return _save(fig, out_dir / "outcomes")


def _colours(n: int) -> list[Any]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(k % cmap.N) for k in range(n)]


def _numeric(value: Any) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, (list, tuple)) and value and isinstance(value[0], (int, float)):
        return float(value[0])  # a vector parameter (current, safe_area): plotted against its first entry
    return None


def _default_value(param: str) -> float | None:
    import dataclasses

    from dogwalk_env.config import EnvConfig
    from dogwalk_policies.config import DogWalkingConfig

    head, _, name = param.partition(".")
    cls = {"config": DogWalkingConfig, "env": EnvConfig}.get(head)
    if cls is None:
        return None
    defaults = {f.name: f.default for f in dataclasses.fields(cls)}
    if name == "noise_scale":
        return 1.0
    if name == "current":
        return 0.0
    return _numeric(defaults.get(name))


#: The names a study writes (``study.json``, ``summary.csv``, the figures).
_OUTPUT = re.compile(r"(study\.json|summary\.csv|(outcomes|variants|sweep_.+)\.(pdf|png))")


def write_all(result: StudyResult, out_dir: str | Path, figures: bool = True) -> list[Path]:
    """Everything under ``out_dir`` (made if missing); returns the paths written. Where ``out_dir`` held an
    earlier study (its ``study.json``), that study's outputs that this one does not write are removed, so
    the folder is one study's; files a study never writes are left alone.

    All or nothing: the files are drawn in a hidden folder inside ``out_dir`` and moved in together once
    all are drawn (Ctrl-C ignored for those renames), so an interrupted or failed write leaves ``out_dir``
    as it was, not one study's figures beside another's JSON.
    """
    out_dir = Path(out_dir)
    made = _first_missing(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".study.", dir=out_dir))
    try:
        try:
            staged = [write_json(result, stage / "study.json"), write_csv(result, stage / "summary.csv")]
            if figures:
                staged += sweep_figures(result, stage)
                staged += variant_figure(result, stage)
                staged += outcome_figure(result, stage)
        except OSError as exc:  # a writer names its file in the hidden folder: name the one it was to be
            if exc.filename and Path(exc.filename).parent == stage:
                raise type(exc)(exc.errno, exc.strerror, str(out_dir / Path(exc.filename).name)) from None
            raise
        targets = [out_dir / path.name for path in staged]
        blocked = next((t for t in targets if t.is_dir()), None)
        if blocked is not None:  # checked before any file moves: the renames below cannot fail half-way
            raise IsADirectoryError(errno.EISDIR, "a folder stands where the study writes a file", str(blocked))
        with _holding_interrupts():
            earlier = (out_dir / "study.json").is_file()
            for path, target in zip(staged, targets):
                os.replace(path, target)
            if earlier:
                written = {t.name for t in targets}
                for stale in out_dir.iterdir():
                    if stale.is_file() and _OUTPUT.fullmatch(stale.name) and stale.name not in written:
                        stale.unlink()
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        _remove_made(out_dir, made)
        raise
    shutil.rmtree(stage, ignore_errors=True)
    return targets


def _first_missing(folder: Path) -> Path | None:
    """The outermost of ``folder`` and its parents that does not exist (what ``mkdir(parents=True)`` makes)."""
    missing = None
    while not folder.exists() and folder != folder.parent:
        missing, folder = folder, folder.parent
    return missing


def _remove_made(folder: Path, made: Path | None) -> None:
    """Remove the folders a failed write made, from ``folder`` up to ``made``, each only if it is empty."""
    if made is None:
        return
    for path in [folder, *folder.parents]:
        with contextlib.suppress(OSError):
            path.rmdir()
        if path == made:
            return


@contextlib.contextmanager
def _holding_interrupts() -> Iterator[None]:
    """Ctrl-C is ignored in the block (milliseconds of renames): the study is then written whole, and the
    program ends right after."""
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: Ctrl-C is not delivered here anyway
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
