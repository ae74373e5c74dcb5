"""PNG figures of the letters experiment, after the paper's Figs. 3, 9, 10, 11 and 14.

- ``fig14a.png``: bars per letter for the trajectory demonstrations (mean,
  with one standard deviation), GMM+GMR and KLfD (Fig. 14(a)).
- ``fig14b.png``: bars per letter for KLfD from TD, KD and HD (Fig. 14(b));
  ``fig14b_paper.png`` the same for the paper's chain (``klfd:paper`` rows).
  Fig. 14(a) and Fig. 9 show ``klfd:paper`` beside the experiment's KLfD.
- ``fig09_trajectory.png``: KLfD (top row) and GMM+GMR (bottom row)
  reproductions from TD input for every letter (Fig. 9).
- ``fig10_keyframe.png``: KLfD from KD input (Fig. 10).
- ``fig11_hybrid.png``: the HD demonstrations and KLfD's reproduction (Fig. 11).
- ``fig03_stages_<letter>.png``: one letter's TD learning stages -
  demonstrations, keyframes, clusters with the SPD, reproduction (Fig. 3).

Every letter panel shows the template in light grey with the skeleton path
as a thin red line underneath (none for LASA shapes, which have no
template: their demonstrations are drawn in grey instead). Rendering uses
matplotlib's Agg canvas without pyplot; files are written to a temporary
name and renamed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from klfd.atomic_files import replacing
from klfd.letters import INPUT_TYPES

METHOD_COLOURS = {"demos": "#9e9e9e", "gmm_gmr": "#e08a2c", "klfd": "#2c6fbb", "paper": "#8e44ad"}
INPUT_COLOURS = {"TD": "#2c6fbb", "KD": "#5aa65a", "HD": "#b04fa0"}


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(figure)
    return figure


def _save(figure, path: Path) -> Path:
    with replacing(path) as temporary:
        figure.savefig(temporary, format="png")
    return path


def _letter_axes(ax, letter: str, with_template: bool, demos=()) -> None:
    """Template and skeleton (or grey demonstrations) under a letter panel."""
    from klfd.letters.geometry import CANVAS_HEIGHT, CANVAS_WIDTH, template_image

    if with_template:
        from klfd.letters.skeleton import ground_truth

        ax.imshow(template_image(letter), interpolation="nearest")
        path = ground_truth(letter).path
        ax.plot(path[:, 0], path[:, 1], color="red", lw=0.6)
    for demo in demos:
        ax.plot(demo.x[:, 0], demo.x[:, 1], color="0.7", lw=0.6)
    ax.set_xlim(0, CANVAS_WIDTH)
    ax.set_ylim(CANVAS_HEIGHT, 0)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _bars(ax, letters, series: dict, colours: dict, errors: dict | None = None) -> None:
    width = 0.8 / len(series)
    x = np.arange(len(letters))
    for i, (name, values) in enumerate(series.items()):
        ax.bar(x + (i - (len(series) - 1) / 2) * width, values, width, label=name, color=colours[name],
               yerr=(errors or {}).get(name), capsize=3)
    ax.set_xticks(x, letters)
    ax.set_ylabel("normalised DTW cost (px)")
    ax.legend(frameon=False)


def bar_chart_a(table, path: Path, title: str, paper=None) -> Path:
    """Fig. 14(a) from :func:`workstation.letters.summary.table_a`; ``paper``
    (the ``klfd`` column of the paper chain's table, by letter) adds its bars."""
    figure = _figure(7, 3.6)
    ax = figure.add_subplot()
    series = {"demos": table["demos"].to_numpy(), "gmm_gmr": table["gmm_gmr"].to_numpy(),
              "klfd": table["klfd"].to_numpy()}
    names = ["demonstrations", "GMM+GMR", "KLfD"]
    if paper is not None:
        series["paper"] = paper.reindex(table.index).to_numpy(dtype=float)
        names.append("KLfD (paper)")
    _bars(ax, list(table.index), series, METHOD_COLOURS, {"demos": np.nan_to_num(table["demos_sd"].to_numpy())})
    for text, name in zip(ax.get_legend().get_texts(), names):
        text.set_text(name)
    ax.set_title(title)
    figure.tight_layout()
    return _save(figure, path)


def bar_chart_b(table, path: Path, title: str) -> Path:
    """Fig. 14(b) from :func:`workstation.letters.summary.table_b`."""
    figure = _figure(7, 3.6)
    ax = figure.add_subplot()
    _bars(ax, list(table.index), {kind: table[kind].to_numpy(dtype=float) for kind in INPUT_TYPES}, INPUT_COLOURS)
    ax.set_title(title)
    figure.tight_layout()
    return _save(figure, path)


def _row_of_letters(cells, rows: list[tuple[str, str]], path: Path, with_template: bool, title: str) -> Path:
    """Panels: one column per letter, one row per (input type, what) with
    what in {"klfd", "paper", "gmm_gmr", "demos+klfd"} ("paper": the
    cell's ``klfd:paper`` variant)."""
    letters = list(dict.fromkeys(cell.letter for cell in cells))
    by_key = {(cell.letter, cell.input): cell for cell in cells}
    figure = _figure(2.2 * len(letters), 2.4 * len(rows) + 0.4)
    for r, (kind, what) in enumerate(rows):
        for c, letter in enumerate(letters):
            ax = figure.add_subplot(len(rows), len(letters), r * len(letters) + c + 1)
            cell = by_key.get((letter, kind))
            demos = cell.demos if cell is not None and (what == "demos+klfd" or not with_template) else ()
            _letter_axes(ax, letter, with_template, demos)
            trajectory = None
            if cell is not None:
                trajectory = {"gmm_gmr": cell.gmm_trajectory,
                              "paper": cell.alternatives.get("paper", (None, None))[1]}.get(what, cell.klfd)
            if trajectory is not None:
                style = {"ls": "none", "marker": ".", "ms": 2} if what == "demos+klfd" else {"lw": 2.2}
                colour = METHOD_COLOURS[what if what in ("gmm_gmr", "paper") else "klfd"]
                ax.plot(trajectory.x[:, 0], trajectory.x[:, 1], color=colour, **style)
            if c == 0:
                label = {"klfd": "KLfD", "paper": "KLfD (paper)", "gmm_gmr": "GMM+GMR",
                         "demos+klfd": "demos, KLfD"}[what]
                ax.set_ylabel(label + f" ({kind})")
            if r == 0:
                ax.set_title(letter)
    figure.suptitle(title)
    figure.tight_layout()
    return _save(figure, path)


def stages_figure(cell, path: Path, with_template: bool) -> Path:
    """Fig. 3 for one learned cell: (a) demonstrations, (b) keyframes,
    (c) clusters and the SPD means with 2-sigma ellipses, (d) reproduction."""
    from matplotlib.patches import Ellipse

    stages = cell.stages
    figure = _figure(10, 2.9)
    titles = ("(a) demonstrations", "(b) keyframes", "(c) clusters and SPD", "(d) reproduction")
    axes = [figure.add_subplot(1, 4, i + 1) for i in range(4)]
    for ax, title in zip(axes, titles):
        _letter_axes(ax, cell.letter, with_template)
        ax.set_title(title, fontsize=9)
    for demo in stages.demonstrations:
        axes[0].plot(demo.x[:, 0], demo.x[:, 1], lw=0.8)
    for sequence in stages.keyframe_sequences:
        axes[1].plot(sequence.x[:, 0], sequence.x[:, 1], ".--", lw=0.5, ms=5)
    for k, members in enumerate(stages.cluster_members):
        points = np.array([stages.keyframe_sequences[s].x[j] for s, j in members])
        axes[2].plot(points[:, 0], points[:, 1], ".", ms=4, color=f"C{k % 10}")
    spd = stages.spd
    axes[2].plot(spd.means[:, 0], spd.means[:, 1], "kx", ms=5)
    for mean, covariance in zip(spd.means, spd.covariances):
        values, vectors = np.linalg.eigh(covariance[:2, :2])
        angle = np.degrees(np.arctan2(vectors[1, -1], vectors[0, -1]))
        width, height = 4 * np.sqrt(np.maximum(values[::-1], 0))
        axes[2].add_patch(Ellipse(mean[:2], width, height, angle=angle, fill=False, lw=0.7, color="k"))
    axes[3].plot(cell.klfd.x[:, 0], cell.klfd.x[:, 1], color=METHOD_COLOURS["klfd"], lw=2)
    figure.suptitle(f"{cell.letter}, {cell.input} input: the stages of KLfD (Fig. 3)", fontsize=10)
    figure.tight_layout()
    return _save(figure, path)


def write_figures(result, out_dir) -> list[Path]:
    """Every figure of the module docstring for an experiment result; letters
    or inputs absent from the result are left out. Returns the files written."""
    from workstation.letters.summary import alternative_clusterings, rows_as_klfd, table_a, table_b

    out_dir = Path(out_dir)
    with_template = result.scoring == "template"
    rows = result.rows
    learned = [cell for cell in result.cells if cell.klfd is not None]
    what = "against the skeleton" if with_template else "leave-one-out against held-out demonstrations"
    written = []
    has_paper = len(rows) and "paper" in alternative_clusterings(rows)
    if len(rows):
        paper_rows = rows_as_klfd(rows, "paper") if has_paper else None
        paper = table_a(paper_rows)["klfd"] if has_paper else None
        written.append(bar_chart_a(table_a(rows), out_dir / "fig14a.png", f"Trajectory input: {what}", paper))
        if rows["input"].isin(["KD", "HD"]).any():
            written.append(bar_chart_b(table_b(rows), out_dir / "fig14b.png", f"KLfD by input type: {what}"))
            if has_paper:
                written.append(bar_chart_b(table_b(paper_rows), out_dir / "fig14b_paper.png",
                                           f"KLfD (paper) by input type: {what}"))
    kinds = {cell.input for cell in learned}
    if "TD" in kinds:
        rows_shown = [("TD", "klfd")] + ([("TD", "paper")] if has_paper else []) + [("TD", "gmm_gmr")]
        title = ("Trajectory input: KLfD (top), KLfD (paper) (middle), GMM+GMR (bottom) (Fig. 9)" if has_paper
                 else "Trajectory input: KLfD (top), GMM+GMR (bottom) (Fig. 9)")
        written.append(_row_of_letters(learned, rows_shown, out_dir / "fig09_trajectory.png", with_template, title))
    if "KD" in kinds:
        written.append(_row_of_letters(learned, [("KD", "klfd")], out_dir / "fig10_keyframe.png", with_template,
                                       "Keyframe input: KLfD (Fig. 10)"))
    if "HD" in kinds:
        written.append(_row_of_letters(learned, [("HD", "demos+klfd")], out_dir / "fig11_hybrid.png", with_template,
                                       "Hybrid input: demonstrations and KLfD (Fig. 11)"))
    td = [cell for cell in learned if cell.input == "TD"]
    if td:
        cell = next((c for c in td if c.letter == "P"), td[0])
        written.append(stages_figure(cell, out_dir / f"fig03_stages_{cell.letter}.png", with_template))
    return written
