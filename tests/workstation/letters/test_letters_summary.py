"""The Fig. 14 tables and the paper's findings, on hand-made result rows."""

import pandas as pd
import pytest

from workstation.letters.summary import PAPER_BEST_INPUT, findings, format_summary, table_a, table_b


def _rows(klfd_td=1.0, gmm=2.0, demos=(3.0, 4.0), best=None):
    """Rows for all six letters; KLfD from the paper's best input costs 0.5,
    the others 1.5 (TD: ``klfd_td`` unless TD is best)."""
    rows = []
    for letter in "BDGMOP":
        winner = (best or PAPER_BEST_INPUT)[letter]
        for i, cost in enumerate(demos):
            rows.append((letter, "TD", "demos", i, cost))
        rows.append((letter, "TD", "gmm_gmr", None, gmm))
        for kind in ("TD", "KD", "HD"):
            cost = 0.5 if kind == winner else (klfd_td if kind == "TD" else 1.5)
            rows.append((letter, kind, "klfd", None, cost))
    frame = pd.DataFrame(rows, columns=["letter", "input", "method", "demo", "cost"])
    frame["demo"] = frame["demo"].astype("Int64")
    return frame


def test_tables_have_one_row_per_letter():
    a, b = table_a(_rows()), table_b(_rows())
    assert list(a.index) == list(b.index) == list("BDGMOP")
    assert a.loc["B", "demos"] == pytest.approx(3.5) and a.loc["B", "demos_sd"] == pytest.approx(0.7071, abs=1e-4)
    assert b["best"].to_dict() == PAPER_BEST_INPUT | {}


def test_findings_hold_when_the_rows_say_what_the_paper_says():
    result = findings(table_a(_rows()), table_b(_rows()))
    assert [f.held for f in result] == [True, True, True]


def test_findings_fail_and_name_the_letters_that_break_them():
    best = dict(PAPER_BEST_INPUT, M="HD")
    rows = _rows(best=best)
    rows.loc[(rows["letter"] == "O") & (rows["method"] == "gmm_gmr"), "cost"] = 0.1
    rows.loc[(rows["letter"] == "D") & (rows["method"] == "demos"), "cost"] = 1.0
    a_vs_gmm, a_vs_demos, b = findings(table_a(rows), table_b(rows))
    assert a_vs_gmm.held is False and "not on O" in a_vs_gmm.detail
    assert a_vs_demos.held is False and "D (klfd, gmm_gmr)" in a_vs_demos.detail
    assert b.held is False and "5 of 6" in b.detail and "M: hybrid (paper keyframe)" in b.detail


def test_missing_input_types_leave_finding_b_undecided():
    rows = _rows()
    rows = rows[rows["input"] == "TD"]
    *_, b = findings(table_a(rows), table_b(rows))
    assert b.held is None and "all three input types" in b.detail
    text = format_summary(rows)
    assert "Fig. 14(a)" in text and "Fig. 14(b)" not in text


def test_summary_prints_both_tables_and_every_finding():
    text = format_summary(_rows())
    assert "Fig. 14(a)" in text and "Fig. 14(b)" in text
    assert text.count(": held") == 3
    assert "GMM+GMR" in text and "KLfD" in text
