"""letters.csv and letters.parquet: written whole, read back with the five columns."""

import pandas as pd
import pytest

from klfd.errors import UserError
from workstation.letters.results_files import read_table, write_tables


def _rows():
    rows = pd.DataFrame([("P", "TD", "demos", 0, 4.5), ("P", "TD", "demos", 1, 5.0), ("P", "TD", "klfd", None, 3.25),
                         ("P", "TD", "gmm_gmr", None, 3.5), ("P", "KD", "klfd", None, 2.0)],
                        columns=["letter", "input", "method", "demo", "cost"])
    rows["demo"] = rows["demo"].astype("Int64")
    return rows


def test_both_files_read_back_equal_to_what_was_written(tmp_path):
    paths = write_tables(_rows(), tmp_path)
    assert [p.name for p in paths] == ["letters.csv", "letters.parquet"]
    for path in paths:
        table = read_table(path)
        pd.testing.assert_frame_equal(table, _rows())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["letters.csv", "letters.parquet"]  # no temporary left


def test_models_have_an_empty_demo_cell_in_the_csv(tmp_path):
    write_tables(_rows(), tmp_path)
    lines = (tmp_path / "letters.csv").read_text().splitlines()
    assert lines[0] == "letter,input,method,demo,cost"
    assert lines[1] == "P,TD,demos,0,4.5" and lines[3] == "P,TD,klfd,,3.25"


def test_a_table_without_the_columns_is_refused_with_its_name(tmp_path):
    path = tmp_path / "other.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(UserError, match="other.csv: missing column"):
        read_table(path)
    with pytest.raises(UserError, match="not a readable letters table"):
        read_table(tmp_path / "absent.parquet")
