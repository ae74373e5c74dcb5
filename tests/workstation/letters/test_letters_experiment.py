"""The letters experiment end to end on a small configuration: `klfd letters` writes and reads back
CSV, Parquet, PNG figures and letters.rrd; collected directories with bad files still run."""

import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from klfd.letters.demo_files import demonstration_document, save_document
from klfd.letters.mouse_teacher import demonstrations
from workstation.cli.main import main
from workstation.letters.experiment import (
    Cell,
    ExperimentConfig,
    learn_cell,
    run_experiment,
    score_against_template,
    synthetic_cells,
)
from workstation.letters.results_files import read_table

SMALL = ["--letters", "P,O", "--demos", "2"]
FIGURES = ["fig14a.png", "fig14b.png", "fig09_trajectory.png", "fig10_keyframe.png", "fig11_hybrid.png",
           "fig03_stages_P.png"]


@pytest.fixture(scope="module")
def synthetic_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("letters") / "run"
    import io
    from contextlib import redirect_stdout

    buffer = io.StringIO()
    with redirect_stdout(buffer):
        code = main(["letters", "--out", str(out), *SMALL])
    return code, out, buffer.getvalue()


@pytest.mark.slow
def test_the_command_succeeds_and_prints_both_tables_and_the_findings(synthetic_run):
    code, _, printed = synthetic_run
    assert code == 0
    assert "Fig. 14(a)" in printed and "Fig. 14(b)" in printed
    findings = [line.strip() for line in printed.splitlines() if line.startswith("  (")]
    # the two parts of (a), then (b): for the experiment's KLfD and klfd:paper; keyframe velocities
    # change no trajectory model, so (a) and (b) are undecided there
    assert [line[:3] for line in findings] == ["(a)", "(a)", "(b)"] * 2 + ["(a)", "(b)"]
    assert "=== KLfD variant paper ===" in printed and "=== KLfD variant keyframe-velocities ===" in printed
    assert "KLfD learners from trajectories beside GMM+GMR — learner aligned" in printed
    assert all(re.search(r": (held|did not hold|undecided) \(", line) for line in findings)
    assert sum("undecided" in line for line in findings) == 2  # (a) and (b) of keyframe-velocities (no TD row)
    assert "letter x input cells" in printed


@pytest.mark.slow
def test_csv_and_parquet_hold_the_same_rows_of_every_letter_input_and_method(synthetic_run):
    _, out, _ = synthetic_run
    csv, parquet = read_table(out / "letters.csv"), read_table(out / "letters.parquet")
    pd.testing.assert_frame_equal(csv, parquet, check_dtype=False)
    assert list(csv.columns) == ["letter", "input", "method", "demo", "cost"]
    counts = csv.groupby(["letter", "input", "method"]).size().to_dict()
    for letter in "PO":
        for kind in ("TD", "KD", "HD"):
            assert counts[letter, kind, "demos"] == 2 and counts[letter, kind, "klfd"] == 1
        assert counts[letter, "TD", "gmm_gmr"] == 1 and (letter, "KD", "gmm_gmr") not in counts
    models = csv[csv["method"] != "demos"]
    assert models["demo"].isna().all() and csv[csv["method"] == "demos"]["demo"].tolist() == [0, 1] * 6
    assert np.all(np.isfinite(csv["cost"])) and np.all(csv["cost"] > 0)
    raw = (out / "letters.csv").read_text().splitlines()
    assert raw[0] == "letter,input,method,demo,cost" and any(line.startswith("P,TD,klfd,,") for line in raw)


@pytest.mark.slow
def test_figures_are_non_blank_png_images(synthetic_run):
    from matplotlib.image import imread

    _, out, _ = synthetic_run
    for name in FIGURES:
        image = imread(out / name)
        assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 300, name
        assert image[..., :3].std() > 0.05, name


@pytest.mark.slow
def test_letter_plots_show_the_template_and_the_red_skeleton(synthetic_run):
    from matplotlib.image import imread

    _, out, _ = synthetic_run
    pixels = (imread(out / "fig10_keyframe.png")[..., :3] * 255).round().astype(int)
    assert (np.abs(pixels - 211) <= 2).all(axis=-1).sum() > 1000  # light-grey template
    red = (pixels[..., 0] > 200) & (pixels[..., 1] < 80) & (pixels[..., 2] < 80)
    assert red.sum() > 100


@pytest.mark.slow
def test_recording_holds_every_letter_and_input_with_the_skeleton(synthetic_run):
    from viewer_blueprints.rrd_contents import STATIC, blueprint_views, entity_rows, timeline_names

    _, out, _ = synthetic_run
    rrd = out / "letters.rrd"
    verify = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "verify", str(rrd)], capture_output=True,
                            text=True)
    assert verify.returncode == 0, verify.stderr
    rows = entity_rows(rrd)
    for letter in "PO":
        for kind in ("TD", "KD", "HD"):
            prefix = f"/letters/{letter}/{kind}"
            for part in ("demos/path/demo_0", "conversion/keyframes/demo_1", "alignment/average", "clusters/means",
                         "reproduction/klfd/path", "log"):
                assert rows.get(f"{prefix}/{part}", 0) > 0, f"{prefix}/{part}"
            assert entity_rows(rrd, STATIC).get(f"{prefix}/reproduction/skeleton") == 1
        assert rows.get(f"/letters/{letter}/TD/reproduction/gmm_gmr/path", 0) > 0
    assert {"time", "iteration", "alignment_step"} <= timeline_names(rrd)
    origins = {view["origin"] for view in blueprint_views(out / "letters.rbl")}
    assert {"/letters/P", "/letters/O"} <= origins  # one tab per letter (docs/rerun-mcap.md, blueprint size)


@pytest.mark.slow
def test_an_existing_results_directory_is_not_overwritten(synthetic_run, capsys):
    _, out, _ = synthetic_run
    before = (out / "letters.csv").read_bytes()
    assert main(["letters", "--out", str(out), *SMALL, "--no-figures"]) == 2
    assert "already holds letters.csv" in capsys.readouterr().err
    assert (out / "letters.csv").read_bytes() == before


@pytest.mark.slow
def test_collected_directory_with_bad_files_names_them_and_runs_the_rest(tmp_path, capsys):
    demos = tmp_path / "demos"
    for kind in ("TD", "KD"):
        for demo in demonstrations("P", kind, 2, seed=5):
            save_document(demos, demonstration_document("P", kind, demo))
    (demos / "broken.json").write_text("{ not json")
    (demos / "one_click.json").write_text(
        '{"format": "klfd.letters.demonstration", "version": 1, "letter": "P", "type": "KD",'
        ' "canvas": {"width": 320, "height": 320}, "events": [{"kind": "click", "t": 0, "x": 1, "y": 2}]}')
    (demos / "still_drag.json").write_text(
        '{"format": "klfd.letters.demonstration", "version": 1, "letter": "P", "type": "TD",'
        ' "canvas": {"width": 320, "height": 320}, "events": [{"kind": "drag", "points": [[0, 5, 5], [0.1, 5, 5]]}]}')
    out = tmp_path / "out"
    assert main(["letters", "--out", str(out), "--source", str(demos), "--no-figures"]) == 0
    err = capsys.readouterr().err
    for name, reason in (("broken.json", "not a readable JSON"), ("one_click.json", "at least two points"),
                         ("still_drag.json", "no movement")):
        assert any(name in line and reason in line for line in err.splitlines()), name
    table = read_table(out / "letters.csv")
    assert set(zip(table["input"], table["method"])) == {("TD", "demos"), ("TD", "klfd"), ("TD", "klfd:paper"),
                                                         ("TD", "gmm_gmr"),
                                                         ("KD", "demos"), ("KD", "klfd"), ("KD", "klfd:paper"),
                                                         ("KD", "klfd:keyframe-velocities")}
    assert (out / "letters.rrd").exists()


def test_bad_command_line_values_are_one_line_errors(tmp_path, capsys):
    assert main(["letters", "--out", str(tmp_path / "a"), "--letters", "Q"]) == 2
    assert "--letters: Q has no template" in capsys.readouterr().err
    assert main(["letters", "--out", str(tmp_path / "b"), "--source", str(tmp_path / "missing")]) == 2
    assert "--source: expected synthetic, lasa or a directory" in capsys.readouterr().err
    assert main(["letters", "--out", str(tmp_path / "c"), "--threshold", "-1"]) == 2
    assert "LearningConfig.threshold" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "c").exists()


def test_models_are_scored_against_the_skeleton_and_beat_a_shifted_copy():
    cell = learn_cell(Cell("P", "KD", demonstrations("P", "KD", 2, seed=1), ["a", "b"]), ExperimentConfig())
    rows = score_against_template(cell)
    assert [(r["method"], r["demo"]) for r in rows] == [("demos", 0), ("demos", 1), ("klfd", None),
                                                        ("klfd:paper", None), ("klfd:keyframe-velocities", None)]
    rows = rows[:3]
    from klfd.letters.skeleton import ground_truth
    from klfd.metrics import normalized_dtw_cost

    reference = ground_truth("P").path
    assert rows[-1]["cost"] < normalized_dtw_cost(cell.klfd.x + [15.0, 0.0], reference)


def test_seed_1s_p_from_trajectories_costs_at_most_gmm_gmr():
    """Fig. 14a's one miss at the letters' former 2 Hz filter (seed 1's P:
    3.99 against 3.97 px); the letters domain's cut-off
    (``workstation.presets.LETTERS_CUTOFF_HZ``) keeps the bowl."""
    config = ExperimentConfig(letters=("P",), seed=1)
    cell = synthetic_cells(config)[0]
    assert cell.input == "TD"
    cost = {r["method"]: r["cost"] for r in score_against_template(learn_cell(cell, config)) if r["demo"] is None}
    assert cost["klfd"] <= cost["gmm_gmr"], cost


def test_same_seed_same_rows():
    config = ExperimentConfig(letters=("M",), n_demos=2, seed=3)
    a, b = run_experiment("synthetic", config), run_experiment("synthetic", config)
    pd.testing.assert_frame_equal(a.rows, b.rows)
    assert set(a.rows["input"]) == {"TD", "KD", "HD"}


def test_the_letters_domain_imports_no_simulation_viewer_or_file_format_package():
    modules = ["klfd.letters." + name for name in ("geometry", "skeleton", "mouse_teacher", "demo_files", "lasa")]
    modules += ["workstation.letters." + name
                for name in ("collect", "experiment", "summary", "figures", "results_files")]
    script = "import sys\n" + "".join(f"import {m}\n" for m in modules + ["workstation.cli.letters"])
    script += "print(sorted({m.split('.')[0] for m in sys.modules} & {'pybullet', 'rerun', 'mcap', 'mcap_ros2'}))"
    assert subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          check=True).stdout.strip() == "[]"


def test_compare_covariance_scores_the_same_spd_reproduced_covariance_aware_beside_quintics_and_gmm(tmp_path):
    """``klfd letters --compare-covariance``: klfd:covariance rows for every input type, another path than
    the quintics' (another cost), and the table of both reproductions beside GMM+GMR with finite costs."""
    import io
    from contextlib import redirect_stdout

    out = tmp_path / "run"
    buffer = io.StringIO()
    with redirect_stdout(buffer):
        code = main(["letters", "--out", str(out), "--letters", "O", "--demos", "3", "--compare-covariance",
                     "--no-figures"])
    assert code == 0
    rows = read_table(out / "letters.csv")
    covariance = rows[rows["method"] == "klfd:covariance"]
    assert sorted(covariance["input"]) == ["HD", "KD", "TD"] and np.isfinite(covariance["cost"]).all()
    quintic = rows[(rows["method"] == "klfd") & (rows["input"] == "TD")]["cost"].item()
    assert covariance[covariance["input"] == "TD"]["cost"].item() != pytest.approx(quintic, rel=1e-6)
    text = buffer.getvalue()
    assert "reproduced by quintics (§4.3) and covariance-aware (§4.3.1)" in text
    line = next(line for line in text.splitlines() if line.startswith("O ") and len(line.split()) == 7)
    gmm, quintic_cost, covariance_cost, *ratios = (float(value) for value in line.split()[1:])
    assert np.isfinite([gmm, quintic_cost, covariance_cost, *ratios]).all()
    assert quintic_cost == pytest.approx(quintic, abs=0.005)
    assert ratios[2] == pytest.approx(covariance_cost / quintic_cost, abs=0.01)
    assert "covariance-aware at most the quintics' cost on" in text


def test_the_covariance_benchmark_prints_both_rows_and_chooses_a_weight_of_its_grid(tmp_path):
    """``benchmarks/letters_covariance.py``: ``report`` prints the table in one run, ``choose`` the rule."""
    import os
    from pathlib import Path

    repository = Path(__file__).resolve().parents[3]
    script = [sys.executable, str(repository / "benchmarks/letters_covariance.py")]
    run = dict(capture_output=True, text=True, timeout=300, cwd=repository,
               env=dict(os.environ, PYTHONPATH=str(repository)))
    report = subprocess.run([*script, "report", "--sources", "synthetic", "--seeds", "0", "--letters", "O"], **run)
    assert report.returncode == 0, report.stderr
    summary = next(line for line in report.stdout.splitlines() if line.startswith("synthetic seed 0:"))
    costs = [float(value) for value in re.search(r"cost GMM\+GMR (\S+), quintic (\S+), covariance-aware (\S+);",
                                                 summary).groups()]
    assert all(np.isfinite(costs)) and min(costs) > 0 and costs[1] != costs[2]
    chosen = subprocess.run([*script, "choose", "--seeds", "0", "--letters", "O"], **run)
    assert chosen.returncode == 0, chosen.stderr
    grid = [float(value) for value in re.findall(r"covariance-aware rho (\S+):", chosen.stdout)]
    rho = float(re.search(r"lowest: rho = (\S+)", chosen.stdout).group(1))
    assert len(grid) == 6 and rho in grid
