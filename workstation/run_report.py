"""The results report of a ``klfd run``: ``DIR/report.md`` and ``DIR/report.html``.

Both are rendered from one list of blocks (heading, paragraph, table, image,
code), so they always say the same thing. Sections: what was run (profile,
versions, seeds, stage timings and commands), Table 1 (grams scooped and
poured, block placement error) beside the paper's values with Fig. 15-like
box plots, the goal maps beside it (``workstation.goal_map_report``), the letters' Fig. 14 tables and findings with
their figures, and for every recording the command that opens it.
"""

from __future__ import annotations

import html
import json
import os
from dataclasses import asdict
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from klfd.atomic_files import replacing, write_text
from recorder.files.earlier_results import EARLIER
from workstation.goal_map_report import goal_map_section

PAPER_FIG14_NOTE = ("The paper gives Fig. 14 as bar charts without numbers; its findings are (a) KLfD from "
                    "trajectories scores lower than GMM+GMR on all six letters and both lower than the "
                    "demonstrations, (b) the best input type is hybrid for P, B and D, keyframe for M and "
                    "trajectory for O and G.")


def _relative(path: Path, run_dir: Path) -> str:
    return os.path.relpath(path, run_dir)


def _box_plot(frame, skill: str, path: Path) -> Path | None:
    """Fig. 15-like box plot of one skill's measure per method; None without data."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from evaluation.metrics_table import METHOD_LABELS, measure_name

    measure = measure_name(skill)
    done = frame[(frame["skill"] == skill) & frame["completed"]]
    methods = [m for m in METHOD_LABELS if m in set(done["method"])]
    if not methods:
        return None
    scale, unit = (1000.0, "placement error (mm)") if skill == "place" else (1.0, "beans (g)")
    figure = Figure(figsize=(5.0, 3.6), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot(1, 1, 1)
    data = [done[done["method"] == m][measure].to_numpy(dtype=float) * scale for m in methods]
    axes.boxplot(data, tick_labels=[METHOD_LABELS[m].removeprefix("Learned skills ").strip("()") for m in methods])
    axes.set_ylabel(unit)
    axes.set_title(f"{skill}: {len(done)} completed trials")
    figure.tight_layout()
    with replacing(path) as temporary:
        figure.savefig(temporary, format="png")
    return path


def _run_section(run_dir: Path, profile, stages: dict, skills) -> list:
    from evaluation.metrics_table import version_columns
    from recorder.files.versions import package_version

    versions = dict(version_columns())
    versions.update({"version_rerun_sdk": package_version("rerun-sdk"), "version_mcap": package_version("mcap"),
                     "version_scipy": package_version("scipy")})
    blocks = [("h2", "What was run"),
              ("p", f"Profile `{profile.name}` "
                    f"({', '.join(f'{k}={v}' for k, v in asdict(profile).items() if k != 'name')}), "
                    f"report written {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}."),
              ("table", ["package", "version"], [[k.removeprefix("version_"), v] for k, v in versions.items()])]
    seeds = []
    for skill in skills:
        manifest = run_dir / skill / "manifest.json"
        if manifest.exists():
            session = json.loads(manifest.read_text()).get("session", {})
            seeds.append([skill, str(session.get("seed", "?")), str(session.get("n_beans", "?")),
                          json.dumps(session.get("teaching_goals")), json.dumps(session.get("evaluation_goal"))])
    if seeds:
        blocks += [("p", "Teaching sessions (demonstration j at location i uses world seed seed+100i+j):"),
                   ("table", ["skill", "seed", "beans", "teaching goals (m)", "held-out goal (m)"], seeds)]
    rows = [[name, record.get("status", "?"), f"{record.get('seconds', float('nan')):.1f}",
             "`klfd " + " ".join(record.get("parameters", {}).get("argv", [])) + "`"]
            for name, record in stages.items()]
    total = sum(record.get("seconds", 0.0) for record in stages.values())
    blocks += [("p", f"Stages ({total:.0f} s in all; a resumed run counts each stage's own time):"),
               ("table", ["stage", "status", "seconds", "command"], rows)]
    return blocks


def _robot_section(run_dir: Path, skills) -> list:
    import pandas as pd

    from evaluation.metrics_table import format_table, read_metrics

    frames = [read_metrics(run_dir / skill / "metrics.csv")
              for skill in skills if (run_dir / skill / "metrics.csv").exists()]
    blocks = [("h2", "Robot skills (Table 1, Fig. 15)")]
    if not frames:
        return blocks + [("p", "No evaluation metrics were found.")]
    frame = pd.concat(frames, ignore_index=True)
    blocks += [("p", "Mean (standard deviation) over completed trials [completed/trials]; grams for scoop and pour, "
                     "millimetres from the target for place; the paper's values beside them (demonstrations: 18 "
                     "samples, learned skills: 10; the paper's KLfD beside the paper's chain, KLfD, paper); the "
                     "tracking error is the mean per skill, in the skills' order."),
               ("code", format_table(frame, with_paper=True))]
    blocks += _several_objects_blocks(frame)
    failures = frame[~frame["completed"]]
    if len(failures):
        reasons = failures.groupby(["skill", "method", "reason"]).size().reset_index(name="trials")
        blocks += [("p", "Trials that did not complete:"),
                   ("table", ["skill", "method", "reason", "trials"], reasons.astype(str).values.tolist())]
    for skill in skills:
        image = _box_plot(frame, skill, run_dir / f"fig15_{skill}.png")
        if image is not None:
            blocks.append(("image", _relative(image, run_dir), f"{skill}: measure per method"))
    return blocks


def _several_objects_blocks(frame) -> list:
    """Per skill of several objects (``scoop_pour``): grams in the cup and
    grams scooped per method, mean (standard deviation) over completed
    trials, at the held-out placement (the demonstrations: at their own)."""
    from evaluation.metrics_table import METHOD_LABELS
    from recorder.world.skills import MULTI_OBJECT_SKILLS

    def cell(values) -> str:
        values = np.asarray(values, dtype=float)
        values = values[np.isfinite(values)]
        if not values.size:
            return "—"
        return f"{values.mean():.1f} ({values.std(ddof=1):.1f})" if values.size > 1 else f"{values.mean():.1f} (–)"

    blocks = []
    for skill in MULTI_OBJECT_SKILLS:
        part = frame[frame["skill"] == skill]
        if part.empty or "grams_scooped" not in part:
            continue
        held_out = ", ".join(sorted({str(v) for v in part[part["method"] != "demos"]["location"]}))
        rows = []
        for method in [m for m in METHOD_LABELS if m in set(part["method"])]:
            group = part[part["method"] == method]
            done = group[group["completed"]]
            rows.append([METHOD_LABELS[method], cell(done["grams"]), cell(done["grams_scooped"]),
                         f"{len(done)}/{len(group)}"])
        blocks += [("p", f"`{skill}` (one hybrid demonstration scoops from the bowl and pours into the cup, each "
                         f"object placed on its own): grams in the cup and grams scooped (the most the spoon held), "
                         f"mean (standard deviation) over completed trials; learned skills at {held_out or '—'}, "
                         "the demonstrations where their objects stood."),
                   ("table", ["method", "grams in the cup", "grams scooped", "completed"], rows)]
    return blocks


def _letters_section(run_dir: Path) -> list:
    from workstation.letters.results_files import read_table
    from workstation.letters.summary import (
        PAPER_BEST_INPUT,
        alternative_clusterings,
        findings,
        rows_as_klfd,
        table_a,
        table_b,
    )

    letters_dir = run_dir / "letters"
    blocks = [("h2", "Letters (Fig. 14)")]
    csv_path = letters_dir / "letters.csv"
    if not csv_path.exists():
        return blocks + [("p", "The letters experiment has not run.")]
    rows = read_table(csv_path)
    a, b = table_a(rows), table_b(rows)
    variants = alternative_clusterings(rows)
    paper_a = paper_b = velocities_b = None
    if "paper" in variants:
        paper_rows = rows_as_klfd(rows, "paper")
        paper_a, paper_b = table_a(paper_rows), table_b(paper_rows)
    if "keyframe-velocities" in variants:
        velocities_b = table_b(rows_as_klfd(rows, "keyframe-velocities"))
    fmt = lambda value: "–" if value is None or (isinstance(value, float) and not np.isfinite(value)) else (  # noqa: E731
        f"{value:.2f}" if isinstance(value, float) else str(value))
    column = lambda table, letter, name: None if table is None or letter not in table.index else table.loc[letter, name]  # noqa: E731
    blocks += [("p",
                "Mean normalised DTW cost against the letter's skeleton, pixels (lower is better). " + PAPER_FIG14_NOTE
                + " KLfD is the default learner (joint keyframes after a dense alignment); KLfD (paper) is the paper's "
                  "chain (§4.1 per demonstration, §4.2 pool alignment and connected components, §4.3)."),
               ("p", "(a) Trajectory input:"),
               ("table", ["letter", "demonstrations", "demos sd", "GMM+GMR", "KLfD", "KLfD (paper)"],
                [[letter] + [fmt(row[c]) for c in ("demos", "demos_sd", "gmm_gmr", "klfd")]
                 + [fmt(column(paper_a, letter, "klfd"))]
                 for letter, row in a.iterrows()]),
               ("p", "(b) KLfD by input type (KD + velocities: keyframe clusters with velocities estimated from their "
                     "neighbours instead of §4.3's zeros):"),
               ("table", ["letter", "TD", "KD", "HD", "best", "KLfD (paper) TD", "KLfD (paper) KD",
                          "KLfD (paper) HD", "KLfD (paper) best", "KD + velocities", "best input in the paper"],
                [[letter] + [fmt(row[c]) for c in ("TD", "KD", "HD", "best")]
                 + [fmt(column(paper_b, letter, c)) for c in ("TD", "KD", "HD", "best")]
                 + [fmt(column(velocities_b, letter, "KD")), PAPER_BEST_INPUT.get(letter, "–")]
                 for letter, row in b.iterrows()]),
               ("table", ["learner", "finding", "held", "measured"],
                [[name, f.claim, {True: "yes", False: "no", None: "undecided"}[f.held], f.detail]
                 for name, (ta, tb) in (("KLfD", (a, b)), ("KLfD (paper)", (paper_a, paper_b)))
                 if ta is not None for f in findings(ta, tb)])]
    for name, caption in (("fig14a.png", "Fig. 14(a)"), ("fig14b.png", "Fig. 14(b)"),
                          ("fig14b_paper.png", "Fig. 14(b), KLfD (paper)"),
                          ("fig09_trajectory.png", "Fig. 9: KLfD and GMM+GMR from trajectories"),
                          ("fig10_keyframe.png", "Fig. 10: KLfD from keyframes"),
                          ("fig11_hybrid.png", "Fig. 11: KLfD from hybrid demonstrations")):
        if (letters_dir / name).exists():
            blocks.append(("image", _relative(letters_dir / name, run_dir), caption))
    return blocks


def _recordings_section(run_dir: Path) -> list:
    rows = []
    for recording in sorted(run_dir.rglob("*.rrd")):
        relative = recording.relative_to(run_dir)
        if ".incomplete-" in str(relative) or EARLIER in relative.parts:  # moved aside, not this run's results
            continue
        rows.append([_relative(recording, run_dir), f"`klfd view {recording}`", f"`klfd view {recording} --web`"])
    blocks = [("h2", "Recordings")]
    if not rows:
        return blocks + [("p", "No recordings were written.")]
    return blocks + [("p", "Each opens with its blueprint; `--web` serves the viewer on 127.0.0.1 and prints the "
                           "address. The demonstrations' MCAP files are in each skill's `demos/`."),
                     ("table", ["recording", "native viewer", "browser"], rows)]


def build_blocks(run_dir: Path, profile, stages: dict, skills) -> list:
    return ([("h1", f"KLfD workstation results: {run_dir.name}")] + _run_section(run_dir, profile, stages, skills)
            + _robot_section(run_dir, skills) + goal_map_section(run_dir, skills) + _letters_section(run_dir)
            + _recordings_section(run_dir))


def render_markdown(blocks: list) -> str:
    out = []
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2"):
            out.append(("# " if kind == "h1" else "## ") + block[1])
        elif kind == "p":
            out.append(block[1])
        elif kind == "code":
            out.append("```\n" + block[1] + "\n```")
        elif kind == "image":
            out.append(f"![{block[2]}]({block[1]})")
        elif kind == "table":
            headers, rows = block[1], block[2]
            cell = lambda text: str(text).replace("|", "\\|")  # noqa: E731
            out.append("\n".join(["| " + " | ".join(map(cell, headers)) + " |", "|" + "---|" * len(headers)]
                                 + ["| " + " | ".join(map(cell, row)) + " |" for row in rows]))
    return "\n\n".join(out) + "\n"


def _inline_html(text: str) -> str:
    parts = html.escape(str(text)).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def render_html(blocks: list) -> str:
    body = []
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2"):
            body.append(f"<{kind}>{html.escape(block[1])}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{_inline_html(block[1])}</p>")
        elif kind == "code":
            body.append(f"<pre>{html.escape(block[1])}</pre>")
        elif kind == "image":
            body.append(f'<figure><img src="{html.escape(block[1])}" alt="{html.escape(block[2])}">'
                        f"<figcaption>{html.escape(block[2])}</figcaption></figure>")
        elif kind == "table":
            head = "".join(f"<th>{html.escape(str(h))}</th>" for h in block[1])
            rows = "".join("<tr>" + "".join(f"<td>{_inline_html(c)}</td>" for c in row) + "</tr>" for row in block[2])
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
    style = ("body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}table{border-collapse:collapse;"
             "margin:1em 0}td,th{border:1px solid #ccc;padding:.25em .5em;text-align:left}pre{background:#f6f6f6;"
             "padding:.5em;overflow-x:auto}img{max-width:100%}")
    title = next((b[1] for b in blocks if b[0] == "h1"), "KLfD results")
    return (f"<!doctype html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def write_report(run_dir, profile, stages: dict, skills) -> list[Path]:
    """Write ``report.md`` and ``report.html`` into ``run_dir``; returns their paths."""
    run_dir = Path(run_dir)
    blocks = build_blocks(run_dir, profile, stages, skills)
    markdown_path, html_path = run_dir / "report.md", run_dir / "report.html"
    write_text(markdown_path, render_markdown(blocks))
    write_text(html_path, render_html(blocks))
    return [markdown_path, html_path]
