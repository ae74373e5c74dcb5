"""The two tables of Fig. 14 and the paper's findings, from the result rows.

Rows are ``letter, input, method, demo, cost`` (:mod:`workstation.letters.experiment`).

- Table (a), Fig. 14(a) / §6.2.1: per letter, the trajectory demonstrations'
  mean cost (and standard deviation), GMM+GMR and KLfD, all from TD input.
- Table (b), Fig. 14(b) / §6.3: per letter, KLfD's cost from TD, KD and HD
  input, and the input type with the lowest cost.

For leave-one-out rows (LASA) every figure is the mean over the held-out
demonstrations.

The findings checked:

- (a) KLfD from trajectories scores lower than GMM+GMR on every letter, and
  both score lower than the demonstrations (mean cost);
- (b) the best input type is hybrid for P, B and D, keyframe for M and
  trajectory for O and G.

Rows of further variants (``method="klfd:<name>"``: the paper's learner,
keyframe velocities, further clusterings; :mod:`workstation.letters.experiment`)
get the same two tables and findings each, after the experiment's own KLfD.
:func:`learners_table` sets the experiment's KLfD beside ``klfd:paper`` and
GMM+GMR from trajectories, with their cost ratios; :func:`reproductions_table`
sets its quintic reproduction beside the covariance-aware one
(``klfd:covariance``) and GMM+GMR the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workstation.letters.experiment import ALTERNATIVE_PREFIX, COVARIANCE_VARIANT

PAPER_BEST_INPUT = {"P": "HD", "B": "HD", "D": "HD", "M": "KD", "O": "TD", "G": "TD"}
"""§6.3: the input type that gave the lowest cost per letter in the paper."""
INPUT_NAMES = {"TD": "trajectory", "KD": "keyframe", "HD": "hybrid"}


@dataclass(frozen=True)
class Finding:
    """One of the paper's claims and whether the measurement supports it
    (``held`` None when the data cannot decide, e.g. a missing letter)."""

    claim: str
    held: bool | None
    detail: str


def _letters(rows) -> list[str]:
    return list(dict.fromkeys(rows["letter"]))


def _model_cost(rows, letter, kind, method) -> float:
    picked = rows[(rows["letter"] == letter) & (rows["input"] == kind) & (rows["method"] == method)]
    return float(picked["cost"].mean()) if len(picked) else np.nan


def table_a(rows):
    """Fig. 14(a): DataFrame indexed by letter with columns
    ``demos``, ``demos_sd``, ``gmm_gmr``, ``klfd`` (pixels)."""
    import pandas as pd

    records = []
    for letter in _letters(rows):
        demos = rows[(rows["letter"] == letter) & (rows["input"] == "TD") & (rows["method"] == "demos")]["cost"]
        records.append({
            "letter": letter,
            "demos": float(demos.mean()) if len(demos) else np.nan,
            "demos_sd": float(demos.std(ddof=1)) if len(demos) > 1 else np.nan,
            "gmm_gmr": _model_cost(rows, letter, "TD", "gmm_gmr"),
            "klfd": _model_cost(rows, letter, "TD", "klfd"),
        })
    return pd.DataFrame.from_records(records, index="letter",
                                     columns=["letter", "demos", "demos_sd", "gmm_gmr", "klfd"])


def table_b(rows):
    """Fig. 14(b): DataFrame indexed by letter with KLfD's cost per input
    type (``TD``, ``KD``, ``HD``) and ``best``, the cheapest available one."""
    import pandas as pd

    records = []
    for letter in _letters(rows):
        costs = {kind: _model_cost(rows, letter, kind, "klfd") for kind in INPUT_NAMES}
        present = {k: v for k, v in costs.items() if np.isfinite(v)}
        records.append({"letter": letter, **costs, "best": min(present, key=present.get) if present else None})
    return pd.DataFrame.from_records(records, index="letter", columns=["letter", "TD", "KD", "HD", "best"])


def findings(a, b) -> list[Finding]:
    """The paper's findings (a) and (b) checked against tables ``a`` and ``b``."""
    result = []
    complete = a.dropna(subset=["klfd", "gmm_gmr"])
    if len(complete):
        losers = [letter for letter, row in complete.iterrows() if not row["klfd"] < row["gmm_gmr"]]
        result.append(Finding(
            "(a) KLfD from trajectories scores lower than GMM+GMR on every letter",
            not losers and len(complete) == len(a),
            f"KLfD lower on {len(complete) - len(losers)} of {len(complete)}"
            + (f"; not on {', '.join(losers)}" if losers else ""),
        ))
        worse = [
            f"{letter} ({', '.join(m for m in ('klfd', 'gmm_gmr') if not row[m] < row['demos'])})"
            for letter, row in complete.iterrows()
            if not (row["klfd"] < row["demos"] and row["gmm_gmr"] < row["demos"])
        ]
        result.append(Finding(
            "(a) both learners score lower than the demonstrations",
            not worse and len(complete) == len(a),
            "on every letter" if not worse else f"not on {', '.join(worse)}",
        ))
    else:
        result.append(Finding("(a) KLfD versus GMM+GMR versus demonstrations", None, "no letter has both models"))
    judged = [(letter, row["best"]) for letter, row in b.iterrows()
              if letter in PAPER_BEST_INPUT and np.isfinite(row[list(INPUT_NAMES)].to_numpy(dtype=float)).all()]
    if judged:
        matches = [letter for letter, best in judged if best == PAPER_BEST_INPUT[letter]]
        detail = "; ".join(
            f"{letter}: {INPUT_NAMES[best]} (paper {INPUT_NAMES[PAPER_BEST_INPUT[letter]]})" for letter, best in judged
        )
        result.append(Finding(
            "(b) best input: hybrid for P, B, D; keyframe for M; trajectory for O, G",
            len(matches) == len(judged) == len(PAPER_BEST_INPUT),
            f"{len(matches)} of {len(judged)} letters as in the paper — {detail}",
        ))
    else:
        result.append(Finding("(b) best input type per letter", None,
                              "no letter of the paper has KLfD from all three input types"))
    return result


def _format_table(table, columns: list[str], headers: list[str]) -> str:
    lines = ["letter  " + "".join(f"{h:>10}" for h in headers)]
    for letter, row in table.iterrows():
        cells = []
        for column in columns:
            value = row[column]
            cells.append(f"{value:>10}" if isinstance(value, str) or value is None else f"{value:>10.2f}")
        lines.append(f"{letter:<8}" + "".join(cells))
    return "\n".join(lines).replace(" nan", "   -")


def alternative_clusterings(rows) -> list[str]:
    """Names of the further variants (learners, clusterings) that have rows, in order of appearance."""
    methods = dict.fromkeys(str(m) for m in rows["method"])
    return [m[len(ALTERNATIVE_PREFIX):] for m in methods if m.startswith(ALTERNATIVE_PREFIX)]


def rows_as_klfd(rows, clustering: str):
    """``rows`` with the rows of a further clustering in place of ``klfd``'s."""
    import pandas as pd

    method = ALTERNATIVE_PREFIX + clustering
    kept = rows[(rows["method"] != "klfd") & ~rows["method"].astype(str).str.startswith(ALTERNATIVE_PREFIX)]
    chosen = rows[rows["method"] == method].copy()
    chosen["method"] = "klfd"
    return pd.concat([kept, chosen], ignore_index=True)


def _trajectory_costs_beside(rows, variant: str):
    """Per letter, trajectory input: (letter, GMM+GMR's cost, the experiment's
    KLfD's cost, ``klfd:<variant>``'s cost); None when there are no
    ``klfd:<variant>`` rows."""
    method = ALTERNATIVE_PREFIX + variant
    if not (rows["method"] == method).any():
        return None
    return [(letter, _model_cost(rows, letter, "TD", "gmm_gmr"), _model_cost(rows, letter, "TD", "klfd"),
             _model_cost(rows, letter, "TD", method)) for letter in _letters(rows)]


def learners_table(rows):
    """Trajectory input, per letter: ``gmm_gmr``, ``klfd`` (the experiment's
    learner), ``paper`` (``klfd:paper``) and the ratios ``klfd_ratio``,
    ``paper_ratio`` to GMM+GMR; None when there are no ``klfd:paper`` rows."""
    import pandas as pd

    costs = _trajectory_costs_beside(rows, "paper")
    if costs is None:
        return None
    records = [{"letter": letter, "gmm_gmr": gmm, "klfd": klfd, "paper": other,
                "klfd_ratio": klfd / gmm, "paper_ratio": other / gmm} for letter, gmm, klfd, other in costs]
    return pd.DataFrame.from_records(records, index="letter")


def reproductions_table(rows):
    """Trajectory input, per letter: ``gmm_gmr``, ``quintic`` (the
    experiment's KLfD, §4.3), ``covariance`` (the same SPD reproduced
    covariance-aware, §4.3.1, ``klfd:covariance``), and the ratios
    ``quintic_ratio``, ``covariance_ratio`` to GMM+GMR and
    ``covariance_to_quintic``; None when there are no ``klfd:covariance`` rows."""
    import pandas as pd

    costs = _trajectory_costs_beside(rows, COVARIANCE_VARIANT)
    if costs is None:
        return None
    records = [{"letter": letter, "gmm_gmr": gmm, "quintic": quintic, "covariance": other,
                "quintic_ratio": quintic / gmm, "covariance_ratio": other / gmm,
                "covariance_to_quintic": other / quintic} for letter, gmm, quintic, other in costs]
    return pd.DataFrame.from_records(records, index="letter")


def format_reproductions(rows, label: str = "KLfD") -> str:
    """:func:`reproductions_table` as text with its ratio counts ('' without covariance rows)."""
    table = reproductions_table(rows)
    if table is None:
        return ""
    ratios = table["covariance_to_quintic"].to_numpy(dtype=float)
    ratios = ratios[np.isfinite(ratios)]
    lines = [
        f"{label} reproduced by quintics (§4.3) and covariance-aware (§4.3.1) from trajectories, beside GMM+GMR "
        "(cost, ratios)",
        _format_table(table, ["gmm_gmr", "quintic", "covariance", "quintic_ratio", "covariance_ratio",
                              "covariance_to_quintic"],
                      ["GMM+GMR", "quintic", "cov.", "quint/GMM", "cov/GMM", "cov/quint"]),
        _ratio_line("quintic", table["quintic_ratio"]),
        _ratio_line("covariance-aware", table["covariance_ratio"]),
    ]
    if ratios.size:
        lines.append(f"  covariance-aware at most the quintics' cost on {int(np.sum(ratios <= 1.0))} of "
                     f"{ratios.size}; geometric-mean ratio {float(np.exp(np.mean(np.log(ratios)))):.3f}")
    return "\n".join(lines)


def _ratio_line(name: str, ratios) -> str:
    ratios = np.asarray(ratios, dtype=float)
    ratios = ratios[np.isfinite(ratios)]
    if not ratios.size:
        return f"  {name}: no letter with both"
    return (f"  {name}: at most GMM+GMR's cost on {int(np.sum(ratios <= 1.0))} of {ratios.size}; "
            f"geometric-mean ratio {float(np.exp(np.mean(np.log(ratios)))):.3f}")


def format_learners(rows, label: str = "KLfD") -> str:
    """:func:`learners_table` as text with its ratio counts ('' without paper rows)."""
    table = learners_table(rows)
    if table is None:
        return ""
    lines = [
        f"KLfD learners from trajectories beside GMM+GMR — {label} and the paper's chain (cost, ratio to GMM+GMR)",
        _format_table(table, ["gmm_gmr", "klfd", "paper", "klfd_ratio", "paper_ratio"],
                      ["GMM+GMR", "KLfD", "paper", "KLfD/GMM", "paper/GMM"]),
        _ratio_line(label, table["klfd_ratio"]),
        _ratio_line("paper", table["paper_ratio"]),
    ]
    return "\n".join(lines)


def format_summary(rows, scoring: str = "template", label: str | None = None) -> str:
    """The two tables and the findings as text; ``label`` names the
    experiment's KLfD (printed when given; e.g. "learner aligned"), every
    further variant in ``rows`` gets its own tables and findings, and the
    learners table (:func:`format_learners`) closes the text."""
    parts = [_format_one(rows, scoring, label)]
    for other in alternative_clusterings(rows):
        parts += ["", f"=== KLfD variant {other} ===", _format_one(rows_as_klfd(rows, other), scoring, other)]
    for extra in (format_learners(rows, label or "KLfD"), format_reproductions(rows, label or "KLfD")):
        if extra:
            parts += ["", extra]
    return "\n".join(parts)


def _format_one(rows, scoring: str, label: str | None) -> str:
    a, b = table_a(rows), table_b(rows)
    unit = "mean normalised DTW cost, px" + (" (leave-one-out against held-out demonstrations)"
                                             if scoring != "template" else " against the skeleton")
    parts = [] if label is None else [f"KLfD: {label}"]
    parts += [
        f"Fig. 14(a) trajectory input — {unit}",
        _format_table(a, ["demos", "demos_sd", "gmm_gmr", "klfd"], ["demos", "demos sd", "GMM+GMR", "KLfD"]),
    ]
    if b[["KD", "HD"]].notna().any().any():
        parts += ["", f"Fig. 14(b) KLfD by input type — {unit}",
                  _format_table(b, ["TD", "KD", "HD", "best"], ["TD", "KD", "HD", "best"])]
    parts += ["", "Findings of the paper:"]
    for finding in findings(a, b):
        verdict = {True: "held", False: "did not hold", None: "undecided"}[finding.held]
        parts.append(f"  {finding.claim}: {verdict} ({finding.detail})")
    return "\n".join(parts)
