"""The metrics table: typed columns with software versions, CSV and Parquet
that read back equal, and a Table 1-like summary of completed trials."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from evaluation.metrics_table import (
    COLUMNS,
    VERSION_COLUMNS,
    format_table,
    metrics_frame,
    read_metrics,
    summary,
    write_metrics,
)


def _rows():
    rows = []
    grams = {"demos": [30.0, 34.0, 38.0, 26.0], "klfd": [40.0, 42.0, 41.0], "gmm_gmr": [37.0, 39.0, 0.0]}
    for method, values in grams.items():
        for trial, value in enumerate(values):
            completed = not (method == "gmm_gmr" and trial == 2)
            rows.append(dict(skill="scoop", method=method, location="held-out (0.700, 0.100)", trial=trial,
                             seed=100 + trial, grams=value if completed else math.nan, placement_error_m=math.nan,
                             tracking_error_m=2e-4, tracking_error_max_m=1e-3, completed=completed,
                             reason="" if completed else "unreachable at goal (0.700, 0.100): sample 3",
                             source="model/gmm_gmr.json"))
    rows.append(dict(skill="place", method="klfd", location="held-out (0.6, 0.0)", trial=0, seed=1, grams=math.nan,
                     placement_error_m=0.012, tracking_error_m=1e-4, tracking_error_max_m=5e-4, completed=True,
                     reason="", source="model/klfd.spd.json"))
    return rows


def test_frame_has_contract_columns_and_versions():
    frame = metrics_frame(_rows())
    assert list(frame.columns) == COLUMNS + VERSION_COLUMNS
    assert frame["completed"].dtype == bool and frame["trial"].dtype == np.int64
    assert (frame["version_pybullet"] == "3.2.7").all()


def test_csv_and_parquet_read_back_equal(tmp_path):
    frame = metrics_frame(_rows())
    csv_path, parquet_path = write_metrics(frame, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.csv", "metrics.parquet"]
    pd.testing.assert_frame_equal(read_metrics(parquet_path), frame)
    pd.testing.assert_frame_equal(read_metrics(csv_path), frame, check_dtype=False)


def test_summary_uses_completed_trials_and_sample_std():
    table = summary(metrics_frame(_rows())).set_index(["skill", "method"])
    demos = table.loc[("scoop", "demos")]
    assert demos["mean"] == pytest.approx(32.0)
    assert demos["std"] == pytest.approx(np.std([30, 34, 38, 26], ddof=1))
    gmm = table.loc[("scoop", "gmm_gmr")]
    assert (gmm["trials"], gmm["completed"]) == (3, 2)
    assert gmm["mean"] == pytest.approx(38.0)
    assert table.loc[("place", "klfd")]["measure"] == "placement_error_m"


def test_table_prints_mean_std_per_skill_and_method():
    text = format_table(metrics_frame(_rows()))
    lines = text.splitlines()
    assert "scoop (g)" in lines[0] and "place (mm)" in lines[0]
    demos = next(line for line in lines if line.startswith("Demonstrations"))
    assert "32.0 (5.2) [4/4]" in demos and "paper 38.4 (7.3)" in demos
    klfd_line = next(line for line in lines if line.startswith("Learned skills (KLfD)"))
    assert "41.0 (1.0) [3/3]" in klfd_line and "12.0 (–) [1/1]" in klfd_line
    assert "[2/3]" in next(line for line in lines if "GMM+GMR" in line)


def test_table_labels_the_tracking_errors_and_shows_the_papers_values_once():
    rows = _rows() + [dict(row, method="klfd_paper") for row in _rows() if row["method"] == "klfd"]
    lines = format_table(metrics_frame(rows)).splitlines()
    assert "tracking error (mm): scoop / place" in lines[0]
    klfd_line = next(line for line in lines if line.startswith("Learned skills (KLfD)"))
    paper_line = next(line for line in lines if line.startswith("Learned skills (KLfD, paper)"))
    assert "paper 41.5 (2.0)" in paper_line and "paper" not in klfd_line.removeprefix("Learned skills (KLfD)")


def test_turned_trials_are_kept_in_the_table_and_named():
    from evaluation.metrics_table import turned_lines

    rows = _rows()
    for row in rows:
        row["skill_turn_deg"] = 0.0
    rows[4]["skill_turn_deg"] = rows[5]["skill_turn_deg"] = 10.0  # two of klfd's three trials turned
    rows[6]["skill_turn_deg"] = math.nan  # klfd trial 2: no allowed turn reached
    frame = metrics_frame(rows)
    assert frame["skill_turn_deg"].dtype == float
    assert turned_lines(frame) == ["klfd at held-out (0.700, 0.100): 2 of 3 trials turned +10° about the goal object "
                                   "(out of reach as taught or past a joint's stop)"]
    assert turned_lines(metrics_frame(_rows())) == []  # rows without a turn (older tables): none


def test_trials_turned_about_the_objects_of_a_two_object_skill_are_named_by_object():
    from evaluation.metrics_table import turned_lines

    rows = _rows()[4:7]
    for row, turns in zip(rows, [(0.0, 40.0), (180.0, -10.0), (0.0, 0.0)]):
        row.update(bowl_x=0.69, bowl_y=-0.1, bowl_yaw_deg=-14.0, cup_x=0.62, cup_y=0.2, cup_yaw_deg=24.0,
                   grams_scooped=30.0, bowl_turn_deg=turns[0], cup_turn_deg=turns[1], skill_turn_deg=turns[0])
    frame = metrics_frame(rows)
    assert frame["cup_turn_deg"].dtype == float
    assert turned_lines(frame) == ["klfd at held-out (0.700, 0.100): 2 of 3 trials turned about its objects: "
                                   "bowl +180°, cup -10°; cup +40° (out of reach as placed or past a joint's stop)"]
