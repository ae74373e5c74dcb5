"""The letters experiment with several keyframe clusterings (§4.2 and the §4.2.1
alternatives): rows per clustering, tables per clustering, command-line checks."""

import pandas as pd
import pytest

from workstation.cli.main import main
from workstation.letters.experiment import ExperimentConfig, alternative_method, run_experiment
from workstation.letters.results_files import read_table
from workstation.letters.summary import format_summary
from workstation.presets import LETTERS_PAPER


@pytest.fixture(scope="module")
def both():
    paper = dict(letters=("O",), n_demos=2, seed=1, learning=LETTERS_PAPER, compare_keyframe_velocities=False)
    config = ExperimentConfig(clusterings=("connected", "ordered-split"), **paper)
    return run_experiment("synthetic", config), run_experiment("synthetic", ExperimentConfig(**paper))


def test_a_further_clustering_adds_its_own_rows_and_leaves_the_experiment_s_klfd_alone(both):
    with_split, plain = both
    rows = with_split.rows
    split = rows[rows["method"] == alternative_method("ordered-split")]
    assert sorted(split["input"]) == ["HD", "KD", "TD"] and split["demo"].isna().all()
    assert (split["cost"] > 0).all()
    pd.testing.assert_frame_equal(rows[rows["method"] != "klfd:ordered-split"].reset_index(drop=True), plain.rows)
    for cell in with_split.cells:
        stages, trajectory = cell.alternatives["ordered-split"]
        assert stages.config.clustering == "ordered-split" and len(trajectory.t) > 1
        assert cell.stages.config.clustering == "connected"


def test_the_summary_prints_tables_and_findings_for_every_clustering(both):
    text = format_summary(both[0].rows, "template", "connected")
    first, _, second = text.partition("=== KLfD variant ordered-split ===")
    assert "KLfD: connected" in first and "KLfD: ordered-split" in second
    for part in (first, second):
        assert "Fig. 14(a)" in part and "Fig. 14(b)" in part and part.count("  (a)") == 2
    split_cost = both[0].rows.query("method == 'klfd:ordered-split' and input == 'TD'")["cost"].iloc[0]
    assert f"{split_cost:.2f}" in second.split("Fig. 14(b)")[0]


def test_the_command_writes_rows_of_every_clustering_named(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["letters", "--out", str(out), "--letters", "P", "--demos", "2", "--no-figures", "--no-recording",
                 "--clustering", "connected,graph-cut,max-count"])
    assert code == 0
    table = read_table(out / "letters.csv")
    assert {"klfd", "klfd:paper", "klfd:graph-cut", "klfd:max-count"} <= set(table["method"])
    printed = capsys.readouterr().out
    assert "=== KLfD variant graph-cut ===" in printed and "=== KLfD variant max-count ===" in printed
    assert "=== KLfD variant paper ===" in printed and "KLfD learners from trajectories beside GMM+GMR" in printed


def test_bad_clusterings_are_one_line_errors(tmp_path, capsys):
    assert main(["letters", "--out", str(tmp_path / "a"), "--clustering", "kmeans"]) == 2
    assert "--clustering: expected distinct names among connected" in capsys.readouterr().err
    assert main(["letters", "--out", str(tmp_path / "b"), "--clustering", "connected,connected"]) == 2
    assert "--clustering" in capsys.readouterr().err
    assert main(["letters", "--out", str(tmp_path / "c"), "--clustering", "median-count",
                 "--cluster-distance-threshold", "38"]) == 2
    assert "own stopping rule" in capsys.readouterr().err
    assert not any((tmp_path / name).exists() for name in "abc")
    with pytest.raises(ValueError, match="ExperimentConfig.clusterings"):
        ExperimentConfig(clusterings=("connected", "nearest"))
