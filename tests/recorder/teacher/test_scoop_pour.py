"""The two-object skill ``scoop_pour`` (issue 22, items 1 and 2): the session
file and its placements, the world with the bowl and the cup placed apart,
the scripted teacher's hybrid demonstration, what the files record, and the
task-parameterised SPD ``klfd learn`` writes from it (frames base, bowl, cup),
the peer (TP-GMM + GMR) and the one-frame KLfD in the cup's frame beside it
(item 4), and their evaluation at a placement with the per-cluster frame
weights (item 5)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from klfd.errors import UserError
from recorder.teacher.session_config import load_session, parse_session

SESSIONS = Path(__file__).resolve().parents[3] / "sessions"
ROOT = SESSIONS.parent
IDENTITY = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))


def _frame(x: float, y: float, yaw_deg: float):
    from recorder.world.poses import yaw_quaternion

    return np.array([x, y, 0.0]), yaw_quaternion(math.radians(yaw_deg))


# ----------------------------------------------------------------- the session file
def test_the_full_session_places_three_bowls_by_three_cups_each_pair_once():
    config = load_session(SESSIONS / "scoop_pour.toml")
    pairs = [(tuple(p["bowl"]), tuple(p["cup"])) for p in config.teaching_placements]
    bowls, cups = {b for b, _ in pairs}, {c for _, c in pairs}
    assert len(bowls) == 3 and len(cups) == 3 and len(set(pairs)) == 9 == config.n_demos
    assert config.demo_types == ("hybrid",)
    # the goal is the bowl's, derived; every demonstration has its own world seed and object poses
    plan = config.demo_plan()
    assert [item["goal_xy"] for item in plan] == [b[:2] for b, _ in pairs]
    assert len({item["world_seed"] for item in plan}) == 9
    assert plan[4]["object_poses"]["cup"] == pytest.approx((0.70, 0.16, math.radians(13.0)))
    small = load_session(SESSIONS / "scoop_pour.toml", small=True)
    small_pairs = [(tuple(p["bowl"]), tuple(p["cup"])) for p in small.teaching_placements]
    assert small.n_demos == 3 and len({b for b, _ in small_pairs}) == 3 and len({c for _, c in small_pairs}) == 3
    world = small.world_config()
    assert world.skill == "scoop_pour" and world.goal_xy == small_pairs[0][0][:2]
    assert world.object_yaw == pytest.approx(math.radians(small_pairs[0][0][2]))


def _scoop_pour_table(**changes) -> dict:
    table = {
        "skill": "scoop_pour", "demo_types": ["hybrid"], "demos_per_location": 1, "seed": 1,
        "teaching_placements": [{"bowl": [0.74, -0.1, -14.0], "cup": [0.7, 0.16, 13.0]}],
        "evaluation_placement": {"bowl": [0.75, -0.12, -9.0], "cup": [0.68, 0.19, 18.0]},
    }
    table.update(changes)
    return {key: value for key, value in table.items() if value is not None}


@pytest.mark.parametrize("changes, message", [
    ({"teaching_placements": [{"bowl": [0.74, -0.1, -14.0], "cup": [0.7, 0.16, 13.0]},
                              {"bowl": [0.74, -0.1, -14.0], "cup": [0.7, 0.16]}]},
     "key 'teaching_placements[1]': cup: expected [x m, y m, yaw deg], three numbers, got [0.7, 0.16]"),
    ({"teaching_placements": [{"bowl": [0.74, -0.1, -14.0]}]},
     "key 'teaching_placements[0]': the scoop_pour session places bowl, cup, got bowl"),
    ({"evaluation_placement": {"bowl": [0.75, -0.12, -9.0], "mug": [0.68, 0.19, 18.0]}},
     "key 'evaluation_placement': unknown object 'mug' (expected some of: bowl, cup)"),
    ({"evaluation_placement": {"bowl": [0.75, -0.12, 400.0], "cup": [0.68, 0.19, 18.0]}},
     "key 'evaluation_placement': bowl: expected x, y within 2 m and yaw within ±180 degrees"),
    ({"teaching_placements": []}, "key 'teaching_placements': expected a non-empty list of placements"),
    ({"evaluation_placement": None}, "missing key 'evaluation_placement'"),
    ({"teaching_goals": [[0.74, -0.1]]}, "key 'teaching_goals': the scoop_pour session places each object"),
    ({"skill": "scoop", "teaching_goals": [[0.74, -0.1]], "evaluation_goal": [0.77, 0.0]},
     "key 'teaching_placements': only for skills of several objects (scoop_pour)"),
])
def test_a_bad_placement_is_one_line_naming_the_field(changes, message):
    with pytest.raises(UserError) as error:
        parse_session(_scoop_pour_table(**changes), "bad.toml")
    text = str(error.value)
    assert text.startswith("bad.toml: ") and message in text and "\n" not in text


def test_a_bad_small_placement_names_the_small_table():
    table = _scoop_pour_table(small={"teaching_placements": [{"bowl": [0.74, -0.1, -14.0], "cup": "left"}]})
    with pytest.raises(UserError, match=r"key 'small.teaching_placements\[0\]': cup: expected \[x m, y m, yaw deg\]"):
        parse_session(table, "bad.toml")


def test_the_command_line_prints_a_bad_placement_as_one_line(tmp_path):
    text = (SESSIONS / "scoop_pour.toml").read_text().replace("cup = [0.70, 0.16, 13.0]}", "cup = [0.70, 0.16]}", 1)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    done = subprocess.run([sys.executable, "-m", "workstation.cli.main", "teach", str(path), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode != 0 and not (tmp_path / "out").exists()
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert lines[-1] == (f"klfd teach: {path}: key 'teaching_placements[1]': cup: expected [x m, y m, yaw deg], "
                         "three numbers, got [0.7, 0.16]")


def test_world_config_object_poses_are_checked_by_name():
    from recorder.world.world_config import WorldConfig

    with pytest.raises(ValueError, match=r"^object_poses\['cup'\]: expected \(x m, y m, yaw rad\)"):
        WorldConfig(skill="scoop_pour", object_poses={"bowl": (0.74, -0.1, 0.0), "cup": (0.7, float("nan"), 0.0)})
    with pytest.raises(ValueError, match=r"^object_poses: expected \{bowl, cup: "):
        WorldConfig(skill="scoop_pour", object_poses={"bowl": (0.74, -0.1, 0.0)})
    with pytest.raises(ValueError, match=r"^object_poses: only for the skills that place several objects"):
        WorldConfig(skill="scoop", object_poses={"bowl": (0.74, -0.1, 0.0)})
    config = WorldConfig(skill="scoop_pour", object_poses={"bowl": (0.74, -0.1, -0.2), "cup": (0.7, 0.16, 0.2)})
    assert config.goal_xy == (0.74, -0.1) and config.object_yaw == -0.2


def test_reset_objects_are_checked_field_by_field():
    from recorder.daemon.protocol import ProtocolError, parse_request

    ok = parse_request('{"cmd": "reset", "objects": {"bowl": [0.74, -0.1, -0.2], "cup": [0.7, 0.16, 0.2]}}')
    assert ok.args["objects"]["cup"] == [0.7, 0.16, 0.2]
    with pytest.raises(ProtocolError, match=r"reset.objects\['cup'\]: expected \[x m, y m, yaw rad\]"):
        parse_request('{"cmd": "reset", "objects": {"bowl": [0.74, -0.1, -0.2], "cup": [0.7, 0.16]}}')
    with pytest.raises(ProtocolError, match=r"reset.objects\['cup'\]: expected -6.28319 to 6.28319 rad"):
        parse_request('{"cmd": "reset", "objects": {"bowl": [0.74, -0.1, -0.2], "cup": [0.7, 0.16, 9]}}')
    with pytest.raises(ProtocolError, match="reset: expected goal_xy"):
        parse_request('{"cmd": "reset"}')


def test_the_teacher_works_on_each_object_in_its_own_frame():
    """The script's scoop (the dip, in the plan's bowl frame) moves with the
    bowl, its pour (the pour waypoint) with the cup, the carry stays put."""
    from recorder.teacher.skill_plans import SCOOP_POUR
    from recorder.teacher.virtual_teacher import Variation, teacher_script
    from recorder.world.poses import compose, inverse

    names = [w.name for w in SCOOP_POUR.waypoints]
    scripts = []
    for bowl, cup in (((0.74, -0.10, -14.0), (0.70, 0.16, 13.0)), ((0.77, -0.16, -6.0), (0.66, 0.22, 24.0))):
        frames = {"bowl": _frame(*bowl), "cup": _frame(*cup)}
        script = teacher_script("scoop_pour", None, frames["bowl"], seed=5, variation=Variation.none(),
                                object_frames=frames)
        scripts.append((script, frames))
        assert script.mode == "hybrid" and len(script.event_times("segment_on")) == 2
        assert len(script.event_times("keyframe")) == 7
        np.testing.assert_allclose(script.position_object, compose(inverse(frames["bowl"]),
                                                                   (script.position, script.quaternion))[0], atol=1e-12)
    for name, frame, waypoint in (("dip", "bowl", SCOOP_POUR.waypoints[names.index("dip")]),
                                  ("pour", "cup", SCOOP_POUR.waypoints[names.index("pour")])):
        for script, frames in scripts:
            local = compose(inverse(frames[frame]), (script.position, script.quaternion))[0]
            closest = np.min(np.linalg.norm(local - np.array(waypoint.position), axis=1))
            assert closest < 1e-3, (name, closest)
    carry = np.array(SCOOP_POUR.waypoints[names.index("carry")].position)
    for script, _ in scripts:
        assert np.min(np.linalg.norm(script.position - carry, axis=1)) < 1e-3


# ------------------------------------------------- a small session, taught, read and learned
@pytest.fixture(scope="module")
def taught(tmp_path_factory):
    from recorder.teacher.teach_session import teach_session

    config = load_session(SESSIONS / "scoop_pour.toml", small=True)
    out = tmp_path_factory.mktemp("scoop_pour") / "session"
    summary = teach_session(config, out, progress=False)
    return config, out, summary


@pytest.mark.slow
def test_a_small_session_records_both_objects_poses(taught):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from recorder.files.manifest import SessionManifest
    from recorder.files.session_reader import read_session

    config, out, summary = taught
    assert [d["status"] for d in summary.demos] == ["complete"] * 3
    manifest = SessionManifest.load(out)
    assert manifest.session["teaching_placements"] == [
        {name: list(pose) for name, pose in placement.items()} for placement in config.teaching_placements]
    recorded = read_session(out)
    assert len(recorded) == 3
    for entry, item, demo in zip(manifest.demos, config.demo_plan(), recorded):
        expected = {name: list(pose) for name, pose in item["object_poses"].items()}
        assert entry["object_poses"] == expected
        facts = demo.metadata["klfd.demo"]
        assert json.loads(facts["object_poses"]) == expected
        for name, (x, y, yaw) in item["object_poses"].items():
            position, quaternion = demo.object_frames[name]
            np.testing.assert_allclose(position, [x, y, 0.0], atol=1e-12)
            assert 2 * math.atan2(quaternion[2], quaternion[3]) == pytest.approx(yaw, abs=1e-12)
        np.testing.assert_allclose(demo.object_frame[0], demo.object_frames["bowl"][0])
        with open(demo.path, "rb") as stream:  # /tf_static: base -> object, bowl, cup
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            (_, _, _, message), = list(reader.iter_decoded_messages(topics=["/tf_static"]))
        static = {t.child_frame_id: t.transform.translation for t in message.transforms}
        assert sorted(static) == ["bowl", "cup", "object"]
        for name, (x, y, _) in item["object_poses"].items():
            assert (static[name].x, static[name].y, static[name].z) == pytest.approx((x, y, 0.0), abs=1e-12)
        assert (static["object"].x, static["object"].y) == pytest.approx(item["object_poses"]["bowl"][:2], abs=1e-12)
        # the teacher scooped beans and carried them to the cup, where some ended
        scooped, in_cup = demo.scoop_pour_grams()
        assert scooped > 2.0 and 0.0 < in_cup <= scooped + 1e-9
    done = subprocess.run([sys.executable, "-m", "workstation.cli.main", "inspect", str(out)], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "objects: bowl (0.740, -0.100) m, yaw -14.0°, cup (0.700, 0.160) m, yaw 13.0°" in done.stdout


def _landmarks(x: np.ndarray, bowl, cup):
    """The scoop's lowest point (first half, in ``bowl``'s frame) and the most
    tilted pose of the pour (second half, in ``cup``'s frame) of tool poses
    (n, 7) in the base frame."""
    from scipy.spatial.transform import Rotation

    from recorder.world.poses import compose, inverse

    half = len(x) // 2
    bottom = int(np.argmin(x[:half, 2]))
    up = Rotation.from_quat(x[half:, 3:]).apply([0.0, 0.0, 1.0])[:, 2]
    pour = half + int(np.argmin(up))
    return (compose(inverse(bowl), (x[bottom, :3], x[bottom, 3:]))[0],
            compose(inverse(cup), (x[pour, :3], x[pour, 3:]))[0])


@pytest.mark.slow
def test_learning_writes_a_task_parameterised_model_whose_scoop_follows_the_bowl_and_pour_the_cup(taught):
    from klfd.spd.model import SPD
    from klfd.task_spd import TaskParameterisedSPD
    from recorder.files.session_reader import read_session
    from recorder.world.poses import compose

    _, out, _ = taught
    done = subprocess.run([sys.executable, "-m", "workstation.cli.main", "learn", str(out), "--no-recording"],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "TP-SPD (frames base, bowl, cup" in done.stdout
    assert "TP-GMM+GMR (frames base, bowl, cup): " in done.stdout and "TP-GMM+GMR " in done.stdout.splitlines()[-2]
    for name in ("klfd.spd.json", "klfd_paper.spd.json", "klfd.task_spd.json", "klfd_cup.spd.json",
                 "gmm_gmr.task.json"):
        assert (out / "model" / name).is_file()
    document = json.loads((out / "model" / "klfd.task_spd.json").read_text())
    assert document["format"] == "klfd.task_spd" and document["version"] == 1
    model = TaskParameterisedSPD.load(out / "model" / "klfd.task_spd.json")
    assert model.frame_names == ("base", "bowl", "cup")
    cup_only = SPD.load(out / "model" / "klfd_cup.spd.json")  # the one-frame KLfD in the cup's frame
    assert cup_only.metadata["frame"] == "cup"
    np.testing.assert_array_equal(cup_only.means, model.frame_model("cup").means)
    assert json.loads((out / "model" / "gmm_gmr.task.json").read_text())["frames"] == ["base", "bowl", "cup"]

    taught_landmarks = []
    for demo in read_session(out):
        frames = demo.object_frames
        position, quaternion = compose(demo.object_frame, (demo.demonstration.x[:, :3], demo.demonstration.x[:, 3:]))
        taught_landmarks.append(_landmarks(np.hstack([position, quaternion]), frames["bowl"], frames["cup"]))
    scoop_taught = np.mean([b for b, _ in taught_landmarks], axis=0)
    pour_taught = np.mean([c for _, c in taught_landmarks], axis=0)

    one_frame = SPD.load(out / "model" / "klfd.spd.json")  # today's model, in the bowl's frame
    for bowl_pose, cup_pose in (((0.755, -0.13, -11.0), (0.68, 0.19, 18.0)), ((0.75, -0.14, -4.0), (0.69, 0.12, 8.0))):
        bowl, cup = _frame(*bowl_pose), _frame(*cup_pose)
        reproduction = model.reproduce({"base": IDENTITY, "bowl": bowl, "cup": cup})
        scoop, pour = _landmarks(reproduction.trajectory.x, bowl, cup)
        assert np.linalg.norm(scoop - scoop_taught) < 0.01
        assert np.linalg.norm(pour - pour_taught) < 0.01
        weights = reproduction.position_weights  # (K, 3): base, bowl, cup
        followed = np.argmax(weights, axis=1)
        assert followed[0] == 1 and followed[-1] == 2  # starts on the bowl, ends on the cup
        assert set(followed.tolist()) >= {1, 2}
        # one frame cannot do it: the bowl-frame model pours where the cup stood relative to the bowl when taught
        x = one_frame.reproduce().x
        position, quaternion = compose(bowl, (x[:, :3], x[:, 3:]))
        _, pour_one = _landmarks(np.hstack([position, quaternion]), bowl, cup)
        assert np.linalg.norm(pour_one - pour_taught) > 0.03


# ------------------------------------------------- evaluation over placements (issue 22, item 5)
def test_goal_options_name_each_object_and_round_trip_on_the_command_line():
    from workstation.config_options import command_line
    from workstation.stages.evaluate_stage import EvaluateConfig, _parse_goal

    assert _parse_goal(None) is None
    assert _parse_goal(("0.62,-0.25",)) == (0.62, -0.25)
    assert _parse_goal(("bowl=0.75,-0.14", "cup=0.69,0.12")) == {"bowl": (0.75, -0.14), "cup": (0.69, 0.12)}
    for goals, message in ((("bowl=0.75",), "--goal: expected bowl=X,Y in metres"),
                           (("bowl=0.75,-0.14", "0.69,0.12"), "--goal: either one X,Y or NAME=X,Y"),
                           (("bowl=0.75,-0.14", "bowl=0.7,0.1"), "--goal: bowl given twice"),
                           (("0.7,0.1", "0.6,0.1"), "--goal: one X,Y for a session of one object")):
        with pytest.raises(UserError, match=message):
            _parse_goal(goals)
    config = EvaluateConfig(directory=Path("DIR"), goal=("bowl=0.75,-0.14", "cup=0.69,0.12"))
    line = command_line("evaluate", config)
    assert line[-4:] == ["--goal", "bowl=0.75,-0.14", "--goal", "cup=0.69,0.12"]


@pytest.mark.slow
def test_evaluate_reproduces_the_task_model_at_a_new_pair_and_records_both_locations(taught):
    from evaluation.metrics_table import read_metrics

    _, out, _ = taught
    if not (out / "model" / "klfd.task_spd.json").is_file():  # when run alone
        subprocess.run([sys.executable, "-m", "workstation.cli.main", "learn", str(out), "--no-recording"],
                       check=True, capture_output=True, cwd=ROOT, timeout=300)
    base = [sys.executable, "-m", "workstation.cli.main", "evaluate", str(out), "--trials", "1", "--quiet",
            "--workers", "1", "--no-recording", "--methods", "klfd_task"]
    wrong = subprocess.run(base + ["--goal", "0.75,-0.14"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert wrong.returncode == 2
    assert wrong.stderr.strip().splitlines()[-1] == (
        "klfd evaluate: --goal: the scoop_pour session places bowl, cup: give --goal bowl=X,Y --goal cup=X,Y "
        "(got one X,Y)")
    done = subprocess.run(base + ["--goal", "bowl=0.75,-0.14", "--goal", "cup=0.69,0.12"], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    frame = read_metrics(out / "metrics.csv")
    (_, row), = frame.iterrows()
    assert row["method"] == "klfd_task" and row["completed"]
    assert (row["bowl_x"], row["bowl_y"], row["cup_x"], row["cup_y"]) == (0.75, -0.14, 0.69, 0.12)
    assert row["bowl_yaw_deg"] == pytest.approx(math.degrees(math.atan2(-0.14, 0.75)))
    assert row["location"] == "held-out bowl (0.750, -0.140) cup (0.690, 0.120)"
    assert row["grams_scooped"] > 0.0 and 0.0 <= row["grams"] <= row["grams_scooped"] + 1e-9


def test_the_cup_frame_model_is_the_one_frame_learner_in_the_cup_and_the_summary_names_runs_of_clusters():
    """``klfd_cup`` (``learn_session.one_frame_model``) is what the
    task-parameterised learner gives with the cup as its only frame; the
    printed summary and ``frame_weights.csv``'s rows follow the weights."""
    from evaluation.session_plan import FrameWeights, followed_summary, frame_weights_frame
    from klfd.task_learning import learn_task_stages
    from klfd.two_object_demonstrations import TEACHING_BOWLS, TEACHING_CUPS, two_object_set
    from workstation.learn_session import one_frame_model
    from workstation.presets import ROBOT

    demos, frames = two_object_set(TEACHING_BOWLS, TEACHING_CUPS)
    model = learn_task_stages(demos, frames, ROBOT).model
    alone = learn_task_stages(demos, [{"cup": poses["cup"]} for poses in frames], ROBOT).model.frame_model("cup")
    cup = one_frame_model(model, "cup")
    for field in ("means", "covariances", "velocities", "accelerations", "durations"):
        np.testing.assert_array_equal(getattr(cup, field), getattr(alone, field), err_msg=field)
    assert cup.metadata == {**alone.metadata, "frame": "cup"}

    bowl, cup_pose = _frame(0.75, -0.14, -4.0), _frame(0.69, 0.12, 8.0)
    reproduction = model.reproduce({"base": IDENTITY, "bowl": bowl, "cup": cup_pose})
    record = FrameWeights("klfd_task", "held-out here", reproduction)
    followed = record.followed()
    assert {"bowl", "cup"} <= set(followed)
    line = followed_summary(record)
    assert line.startswith(f"klfd_task at held-out here: follows {followed[0]} cluster")
    assert line.count("bowl") + line.count("base") + line.count("cup") == 1 + sum(
        1 for a, b in zip(followed, followed[1:]) if a != b)
    table = frame_weights_frame([record])
    K = len(followed)
    assert len(table) == 3 * K and list(table["cluster"].unique()) == list(range(1, K + 1))
    sums = table.groupby("cluster")[["position_weight", "orientation_weight"]].sum()
    np.testing.assert_allclose(sums.to_numpy(), 1.0, atol=1e-9)
    largest = table.loc[table.groupby("cluster")["position_weight"].idxmax(), "frame"].tolist()
    assert largest == followed


@pytest.mark.slow
def test_evaluate_runs_the_peer_and_the_one_frame_learners_and_records_which_frame_each_cluster_followed(taught):
    """``klfd evaluate --methods klfd_task,gmm_task,klfd_cup`` at the session's
    evaluation placement: a completed row each, ``frame_weights.csv`` in
    which the clusters on the bowl (knots within 6 cm of it) follow the bowl
    and those on the cup follow the cup, and the weights in evaluate.rrd."""
    import pandas as pd

    from evaluation.metrics_table import read_metrics
    from evaluation.session_plan import _placement_frames
    from klfd.task_spd import TaskParameterisedSPD
    from recorder.files.manifest import SessionManifest
    from viewer_blueprints.rrd_contents import blueprint_views, column_values, entity_rows

    _, out, _ = taught
    if not (out / "model" / "gmm_gmr.task.json").is_file():  # when run alone
        subprocess.run([sys.executable, "-m", "workstation.cli.main", "learn", str(out), "--no-recording"],
                       check=True, capture_output=True, cwd=ROOT, timeout=300)
    done = subprocess.run([sys.executable, "-m", "workstation.cli.main", "evaluate", str(out), "--trials", "1",
                           "--quiet", "--workers", "1", "--methods", "klfd_task,gmm_task,klfd_cup"],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    frame = read_metrics(out / "metrics.csv")
    assert frame["method"].tolist() == ["klfd_cup", "klfd_task", "gmm_task"]
    assert frame["completed"].all() and (frame["source"] == ["model/klfd_cup.spd.json", "model/klfd.task_spd.json",
                                                              "model/gmm_gmr.task.json"]).all()
    assert "Learned skills (TP-GMM+GMR)" in done.stdout and "Learned skills (KLfD, cup frame)" in done.stdout

    placement = SessionManifest.load(out).session["evaluation_placement"]
    objects = {name: (x, y, math.radians(yaw)) for name, (x, y, yaw) in placement.items()}
    weights = pd.read_csv(out / "frame_weights.csv")
    assert list(weights.columns) == ["method", "location", "cluster", "frame", "position_weight",
                                     "orientation_weight"]
    assert set(weights["method"]) == {"klfd_task"} and set(weights["location"]) == set(frame["location"][1:2])
    followed = weights.loc[weights.groupby("cluster")["position_weight"].idxmax()].set_index("cluster")["frame"]
    model = TaskParameterisedSPD.load(out / "model" / "klfd.task_spd.json")
    poses = _placement_frames(objects)
    knots = model.fuse({name: poses[name] for name in model.frame_names})[0].means[:, :2]
    assert len(followed) == len(knots)
    on = {name: [k + 1 for k, knot in enumerate(knots) if np.hypot(*(knot - objects[name][:2])) < 0.06]
          for name in ("bowl", "cup")}
    assert len(on["bowl"]) >= 5 and len(on["cup"]) >= 5, on
    assert followed[on["bowl"]].tolist() == ["bowl"] * len(on["bowl"])   # the scoop follows the bowl
    assert followed[on["cup"]].tolist() == ["cup"] * len(on["cup"])      # the pour follows the cup
    assert "klfd_task at held-out bowl" in done.stderr and ": follows bowl cluster" in done.stderr

    rrd = out / "evaluate.rrd"
    per_trial = entity_rows(rrd, "trial")
    for name in ("base", "bowl", "cup"):
        assert per_trial[f"/frame_weights/klfd_task/position/{name}"] == 1
    _, bars = column_values(rrd, "/frame_weights/klfd_task/position/bowl", "BarChart:values", "trial")
    np.testing.assert_allclose(bars[0][0]["buffer"], weights.loc[weights["frame"] == "bowl", "position_weight"])
    _, labels = column_values(rrd, "/world/knots/klfd_task", "Points3D:labels", "trial")
    assert labels[0] == [f"{k} {followed[k]}" for k in followed.index]
    assert {v["origin"] for v in blueprint_views(out / "evaluate.rbl") if v["kind"] == "BarChart"} == {
        "/frame_weights/klfd_task/position", "/frame_weights/klfd_task/orientation"}


def test_inspect_summarises_a_task_parameterised_model(tmp_path):
    from klfd.task_learning import learn_task_stages
    from klfd.two_object_demonstrations import TEACHING_BOWLS, TEACHING_CUPS, two_object_set
    from workstation.presets import ROBOT

    demos, frames = two_object_set(TEACHING_BOWLS, TEACHING_CUPS)
    model = learn_task_stages(demos, frames, ROBOT).model
    path = model.save(tmp_path / "klfd.task_spd.json")
    done = subprocess.run([sys.executable, "-m", "workstation.cli.main", "inspect", str(path)], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    n = len(model.frame_model(model.frame_names[0]).means)
    assert done.stdout.startswith(f"{path}: task-parameterised SPD with {n} clusters over 7 state dimensions")
    assert done.stdout.rstrip().endswith("frames " + ", ".join(model.frame_names))

    from klfd.gmm_gmr.task_gmm_gmr import TaskGMMGMR

    peer = TaskGMMGMR(components=(5,), quaternion_start=3).fit(demos, frames)
    path = peer.save(tmp_path / "gmm_gmr.task.json")
    done = subprocess.run([sys.executable, "-m", "workstation.cli.main", "inspect", str(path)], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"{path}: TP-GMM+GMR with 5 components over time and 7 state dimensions")
    assert done.stdout.rstrip().endswith("frames base, bowl, cup")


@pytest.mark.parametrize("method", ["klfd_cup", "klfd_task", "gmm_task"])
def test_a_missing_or_malformed_placed_model_is_one_line_naming_the_file(tmp_path, method):
    from evaluation.session_plan import placement_path
    from recorder.files.result_names import PLACEMENT_MODEL_FILES

    objects = {"bowl": (0.75, -0.14, -0.2), "cup": (0.69, 0.12, 0.2)}
    path = tmp_path / PLACEMENT_MODEL_FILES[method]
    with pytest.raises(UserError, match=f"^{path}: {method} model file not found; run 'klfd learn "):
        placement_path(tmp_path, method, objects)
    path.parent.mkdir(parents=True)
    for text in ('{"format": "klfd.task_gmm_gmr", "version": 1', '{"format": "klfd.other", "version": 1}', "[]"):
        path.write_text(text)
        with pytest.raises(UserError) as caught:
            placement_path(tmp_path, method, objects)
        message = str(caught.value)
        assert message.startswith(f"{path}: ") and "\n" not in message, message
