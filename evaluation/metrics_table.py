"""The evaluation table: every trial as a row, and the Table 1-like summary.

``DIR/metrics.csv`` and ``DIR/metrics.parquet`` hold one row per trial with
the columns :data:`COLUMNS` followed by the software versions
(:data:`VERSION_COLUMNS`, the same value on every row); ``skill_turn_deg``
is the turn (deg) of the skill about the goal object's vertical axis (0:
as taught, NaN: no allowed turn reached; ``evaluation.skill_turn``). The summary gives,
per skill and method, the mean (standard deviation) of the skill's measure
over completed trials (grams for scoop and pour, metres for place; §6.2.2,
Table 1), the mean tracking error, and how many trials completed.

The standard deviation is the sample one (ddof = 1), as box-plot statistics
of a few trials usually are; it is NaN for a single trial.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from klfd.atomic_files import replacing
from recorder.files.versions import software_versions
from recorder.world.skills import SKILLS

COLUMNS = ["skill", "method", "location", "trial", "seed", "grams", "placement_error_m", "tracking_error_m",
           "tracking_error_max_m", "completed", "reason", "source", "skill_turn_deg"]
OBJECT_COLUMNS = ["grams_scooped", "bowl_x", "bowl_y", "bowl_yaw_deg", "cup_x", "cup_y", "cup_yaw_deg",
                  "bowl_turn_deg", "cup_turn_deg"]
"""Columns after :data:`COLUMNS` in the tables of a skill of several objects
(``scoop_pour``): the grams scooped, where each object stood (m, m, deg,
base frame) and by how much the skill was turned about each (deg,
``evaluation.skill_turn``; NaN where no turn was reachable). Tables of
one-object skills have none of them."""
VERSION_PACKAGES = {"version_klfd": "klfd-workstation", "version_python": "python", "version_numpy": "numpy",
                    "version_pybullet": "pybullet"}
"""Version column -> the distribution it names (``recorder.files.versions.package_version``)."""
VERSION_COLUMNS = list(VERSION_PACKAGES)
METHOD_LABELS = {"demos": "Demonstrations", "klfd": "Learned skills (KLfD)",
                 "klfd_paper": "Learned skills (KLfD, paper)", "gmm_gmr": "Learned skills (GMM+GMR)",
                 "klfd_cup": "Learned skills (KLfD, cup frame)", "klfd_task": "Learned skills (TP-KLfD)",
                 "gmm_task": "Learned skills (TP-GMM+GMR)", "klfd_cov": "Learned skills (KLfD, covariance-aware)"}
SHORT_METHOD_LABELS = {"demos": "demonstrations", "klfd": "KLfD", "klfd_paper": "KLfD (paper)",
                       "gmm_gmr": "GMM+GMR", "klfd_cup": "KLfD (cup frame)", "klfd_task": "TP-KLfD",
                       "gmm_task": "TP-GMM+GMR", "klfd_cov": "KLfD (covariance-aware)"}
"""Each method's name in figures and viewer titles (the table's labels are ``METHOD_LABELS``)."""
#: Table 1 of the paper, grams: mean (std); demonstrations 18 samples, learned 10. The paper's
#: KLfD is its own chain, so its values stand beside ``klfd_paper`` (once; the default learner
#: ``klfd`` has no published counterpart).
PAPER_TABLE_1 = {("scoop", "demos"): (38.4, 7.3), ("pour", "demos"): (26.2, 5.8),
                 ("scoop", "klfd_paper"): (41.5, 2.0), ("pour", "klfd_paper"): (23.0, 1.7),
                 ("scoop", "gmm_gmr"): (37.8, 1.4), ("pour", "gmm_gmr"): (27.8, 2.3)}


def version_columns() -> dict:
    """The :data:`VERSION_COLUMNS` and their values (``recorder.files.versions``)."""
    versions = software_versions(tuple(VERSION_PACKAGES.values()))
    return {column: versions[name] for column, name in VERSION_PACKAGES.items()}


def metrics_frame(rows: list[dict], versions: dict | None = None) -> pd.DataFrame:
    """Rows (dicts with :data:`COLUMNS`) -> DataFrame with typed columns and versions."""
    extra = [column for column in OBJECT_COLUMNS if any(column in row for row in rows)]
    frame = pd.DataFrame(rows, columns=COLUMNS + extra)
    frame = frame.astype({"skill": str, "method": str, "location": str, "trial": "int64", "seed": "int64",
                          "grams": float, "placement_error_m": float, "tracking_error_m": float,
                          "tracking_error_max_m": float, "completed": bool, "reason": str,
                          "source": str, "skill_turn_deg": float, **{column: float for column in extra}})
    for name, value in (versions or version_columns()).items():
        frame[name] = value
    return frame


def turned_lines(frame: pd.DataFrame) -> list[str]:
    """One line per (method, location) whose trials were turned about the goal
    object: 'klfd at held-out (0.620, 0.240): 3 of 3 trials turned +10° about
    the goal object (out of reach as taught or past a joint's stop)'; for a
    skill of several objects (``bowl_turn_deg``, ``cup_turn_deg``) 'turned
    about its objects: cup +40°'."""
    from evaluation.skill_turn import describe_candidate

    if "skill_turn_deg" not in frame:
        return []
    names = [c[: -len("_turn_deg")] for c in frame.columns if c.endswith("_turn_deg") and c != "skill_turn_deg"]
    columns = [f"{name}_turn_deg" for name in names] or ["skill_turn_deg"]
    values = frame[columns].to_numpy(dtype=float)
    turned = frame[np.isfinite(values).all(axis=1) & (values != 0).any(axis=1)]
    lines = []
    for (method, location), group in turned.groupby(["method", "location"], sort=False):
        total = int(((frame["method"] == method) & (frame["location"] == location)).sum())
        if names:
            turns = "; ".join(sorted({describe_candidate({name: float(row[f"{name}_turn_deg"]) for name in names})
                                      for _, row in group.iterrows()}))
            what = f"about its objects: {turns} (out of reach as placed"
        else:
            turns = ", ".join(f"{turn:+g}°" for turn in sorted(set(group["skill_turn_deg"])))
            what = f"{turns} about the goal object (out of reach as taught"
        lines.append(f"{method} at {location}: {len(group)} of {total} trials turned {what} or past a joint's stop)")
    return lines


def write_metrics(frame: pd.DataFrame, directory) -> tuple[Path, Path]:
    """Write ``metrics.csv`` and ``metrics.parquet`` into ``directory`` (each via a temporary name)."""
    directory = Path(directory)
    csv_path, parquet_path = directory / "metrics.csv", directory / "metrics.parquet"
    with replacing(csv_path) as temporary:
        frame.to_csv(temporary, index=False)
    with replacing(parquet_path) as temporary:
        frame.to_parquet(temporary, index=False)
    return csv_path, parquet_path


def read_metrics(path) -> pd.DataFrame:
    """Read ``metrics.csv`` or ``metrics.parquet`` back with the same dtypes."""
    path = Path(path)
    if path.suffix == ".parquet":
        return pd.read_parquet(path)
    return pd.read_csv(path, keep_default_na=True,
                       dtype={"reason": str, "source": str}).fillna({"reason": "", "source": ""})


def measure_name(skill: str) -> str:
    return "placement_error_m" if skill == "place" else "grams"


def summary(frame: pd.DataFrame) -> pd.DataFrame:
    """Per (skill, method): n, completed, measure mean and std over completed trials, tracking error."""
    records = []
    for (skill, method), group in frame.groupby(["skill", "method"], sort=False):
        done = group[group["completed"]]
        values = done[measure_name(skill)].to_numpy(dtype=float)
        records.append(dict(skill=skill, method=method, measure=measure_name(skill), trials=len(group),
                            completed=len(done), mean=float(np.mean(values)) if values.size else np.nan,
                            std=float(np.std(values, ddof=1)) if values.size > 1 else np.nan,
                            tracking_error_mm=float(done["tracking_error_m"].mean() * 1000) if len(done) else np.nan))
    return pd.DataFrame.from_records(records)


def _cell(mean: float, std: float, unit: str) -> str:
    if not np.isfinite(mean):
        return "—"
    scale = 1000.0 if unit == "mm" else 1.0
    std_text = f"{std * scale:.1f}" if np.isfinite(std) else "–"
    return f"{mean * scale:.1f} ({std_text})"


def format_table(frame: pd.DataFrame, with_paper: bool = True) -> str:
    """Table 1 layout: one line per method, one column per skill, 'mean (std)'.

    Grams for scoop and pour, millimetres for place; each cell also says how
    many trials completed, and the paper's value where it has one.
    """
    table = summary(frame)
    skills = [s for s in SKILLS if s in set(table["skill"])]
    methods = [m for m in METHOD_LABELS if m in set(table["method"])]
    header = (["method"] + [f"{s} ({'mm' if s == 'place' else 'g'})" for s in skills]
              + [f"tracking error (mm): {' / '.join(skills)}"])
    lines = []
    for method in methods:
        cells = [METHOD_LABELS[method]]
        tracking = []
        for skill in skills:
            row = table[(table["skill"] == skill) & (table["method"] == method)]
            if row.empty:
                cells.append("—")
                continue
            row = row.iloc[0]
            text = (f"{_cell(row['mean'], row['std'], 'mm' if skill == 'place' else 'g')} "
                    f"[{row['completed']}/{row['trials']}]")
            paper = PAPER_TABLE_1.get((skill, method))
            if with_paper and paper:
                text += f" paper {paper[0]:.1f} ({paper[1]:.1f})"
            cells.append(text)
            tracking.append(f"{row['tracking_error_mm']:.2f}")
        cells.append(" / ".join(tracking))
        lines.append(cells)
    widths = [max(len(str(r[i])) for r in [header] + lines) for i in range(len(header))]
    render = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    rule = "  ".join("-" * w for w in widths)
    return "\n".join([render(header), rule] + [render(r) for r in lines])
