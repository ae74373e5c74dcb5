"""letters.rrd (viewer_blueprints/letters_log.py): one learning recording per letter and input type,
the skeleton beside the reproductions, scores in the text log, a blueprint tab per skill."""

import pytest

from klfd.letters.skeleton import ground_truth
from viewer_blueprints.letters_log import skill_prefix, write_letters_recording
from viewer_blueprints.rrd_contents import STATIC, blueprint_views, column_values, entity_rows
from workstation.letters.experiment import ExperimentConfig, run_experiment


@pytest.fixture(scope="module")
def result():
    return run_experiment("synthetic", ExperimentConfig(letters=("G",), n_demos=2, seed=4))


@pytest.mark.slow
def test_every_skill_is_logged_under_its_prefix_with_the_skeleton(result, tmp_path):
    written = write_letters_recording(tmp_path / "letters.rrd", result, {"G": ground_truth("G").path})
    assert [p.name for p in written] == ["letters.rrd", "letters.rbl"]
    static = entity_rows(written[0], STATIC)
    for kind in ("TD", "KD", "HD"):
        assert static.get(f"/{skill_prefix('G', kind)}/reproduction/skeleton") == 1
    _, points = column_values(written[0], "/letters/G/HD/reproduction/skeleton", "LineStrips3D:strips")
    assert len(points[0][0]) == len(ground_truth("G").path)
    _, rows = column_values(written[0], "/letters/G/KD/log", "TextLog:text", "time")
    scores = [text for row in rows for text in row if text.startswith("score ")]
    # keyframe input: the demonstrations, then each KLfD learner scored (the default, the paper's chain, keyframe
    # velocities)
    methods = [text.split(":", 1)[0] if text.startswith("score demos") else text.split(": mean", 1)[0]
               for text in scores]
    assert methods[0] == "score demos" and "score klfd" in methods[1:]
    assert all(method.startswith("score klfd") for method in methods[1:]) and len(set(methods)) == len(methods)
    views = blueprint_views(written[1])
    logs = [v for v in views if v["kind"] == "TextLog"]
    assert len(logs) == 1 and sorted(logs[0]["contents"]) == [f"+ /letters/G/{kind}/log" for kind in ("HD", "KD", "TD")]
    scenes = {v["name"]: v["contents"] for v in views if v["kind"] == "3D"}
    assert sorted(scenes) == ["G HD", "G KD", "G TD"]
    assert "+ /letters/G/TD/reproduction/**" in scenes["G TD"] and "+ /letters/G/TD/demos/path/**" in scenes["G TD"]
    assert len(views) == 4  # one letter: three scenes and its log (a blueprint of a few dozen views loads in seconds)


@pytest.mark.slow
def test_without_skeletons_nothing_is_drawn_beside_the_reproductions(result, tmp_path):
    path, _ = write_letters_recording(tmp_path / "letters.rrd", result)
    assert not any(entity.endswith("/skeleton") for entity in entity_rows(path))
    assert not (tmp_path / "letters.rrd.part").exists()
