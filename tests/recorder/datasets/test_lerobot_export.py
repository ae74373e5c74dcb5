"""``klfd export DIR --format lerobot`` and ``klfd learn DATASET``
(recorder/datasets/, workstation/cli/export.py) on a small session recorded
by the real teaching daemon (trajectory, keyframe and hybrid demonstrations,
one discarded): the v3.0 layout and its metadata, lerobot-doctor finds no
failure, Rerun 0.41's LeRobot loader makes one recording per episode with
every frame, reading the dataset back gives the session reader's
demonstrations bit for bit and ``klfd learn`` the same model files, and bad
input is a one-line error that leaves nothing behind."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from recorder.datasets.lerobot_reader import read_lerobot
from recorder.files.session_reader import read_session
from workstation.cli.main import main


@pytest.fixture(scope="module")
def dataset(session, tmp_path_factory):
    out = tmp_path_factory.mktemp("lerobot") / "dataset"
    assert main(["export", str(session), "--format", "lerobot", "--out", str(out)]) == 0
    return out


def _same(a, b) -> bool:
    marks = (a.keyframe is None and b.keyframe is None) or (
        a.keyframe is not None and b.keyframe is not None and np.array_equal(a.keyframe, b.keyframe))
    return a.t.dtype == b.t.dtype and np.array_equal(a.t, b.t) and np.array_equal(a.x, b.x) and marks


def test_layout_and_metadata_follow_v3(session, dataset):
    recorded = read_session(session)
    info = json.loads((dataset / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 240
    assert info["total_episodes"] == len(recorded) == 4  # the discarded one is not exported
    frames = sum(len(r.times) for r in recorded)
    assert info["total_frames"] == frames and info["total_tasks"] == 1
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["features"]["observation.state"]["shape"] == [14]
    assert info["features"]["observation.state"]["names"][7:] == ["px", "py", "pz", "qx", "qy", "qz", "qw"]
    data = pq.read_table(dataset / "data" / "chunk-000" / "file-000.parquet")
    assert set(info["features"]) == set(data.column_names) and data.num_rows == frames
    assert data.schema.field("observation.state").type.value_type == "double"
    episodes = pq.read_table(dataset / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [e["length"] for e in episodes] == [len(r.times) for r in recorded]
    assert [e["klfd/demo_type"] for e in episodes] == [r.demo_type for r in recorded]
    assert episodes[1]["dataset_from_index"] == episodes[0]["dataset_to_index"] == len(recorded[0].times)
    tasks = pq.read_table(dataset / "meta" / "tasks.parquet").to_pylist()
    assert tasks == [{"task_index": 0, "__index_level_0__": "Place the held block on the target area."}]
    stats = json.loads((dataset / "meta" / "stats.json").read_text())
    state = np.vstack([np.hstack([r.joint_positions, r.tool_pose_object]) for r in recorded])
    assert np.allclose(stats["observation.state"]["mean"], state.mean(axis=0))
    assert stats["observation.state"]["count"] == [frames]
    # the action is the next frame's state, the last frame repeating its own
    first = data.slice(0, len(recorded[0].times))
    action = np.array(first.column("action").to_pylist())
    assert np.array_equal(action[:-1], np.hstack([recorded[0].joint_positions, recorded[0].tool_pose_object])[1:])
    assert np.array_equal(action[-1], action[-2])


def test_lerobot_doctor_finds_no_failure(dataset):
    pytest.importorskip("lerobot_doctor")
    run = subprocess.run([sys.executable, "-m", "lerobot_doctor.cli", "check", str(dataset), "--fail-on", "fail"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "[FAIL]" not in run.stdout and "Metadata & Format Compliance" in run.stdout


def rerun_episodes(dataset: Path, out: Path) -> dict[str, dict[str, int]]:
    """Rows per entity of each recording Rerun's LeRobot loader makes of ``dataset``."""
    from rerun.chunk import RrdReader

    run = subprocess.run([shutil.which("rerun") or "rerun", str(dataset), "--save", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    reader = RrdReader(str(out))
    found = {}
    for store in reader.recordings():
        rows = defaultdict(int)
        for chunk in reader.stream(store=store).to_chunks():
            rows[chunk.entity_path] += chunk.num_rows
        found[store.recording_id] = dict(rows)
    return found


def test_rerun_loads_every_episode_with_every_frame(session, dataset, tmp_path):
    if shutil.which("rerun") is None:
        pytest.skip("the rerun command is not installed")
    recorded = read_session(session)
    found = rerun_episodes(dataset, tmp_path / "dataset.rrd")
    assert sorted(found) == [f"episode_{k}" for k in range(len(recorded))]
    for k, r in enumerate(recorded):
        # one row per frame, plus the static row naming the entries
        assert found[f"episode_{k}"]["/observation.state"] == len(r.times) + 1
        assert found[f"episode_{k}"]["/task"] == len(r.times)


def test_reading_the_dataset_gives_the_session_readers_demonstrations(session, dataset):
    recorded = read_session(session)
    back = read_lerobot(dataset)
    assert [b.demonstration.kind for b in back] == [r.demonstration.kind for r in recorded] == ["TD", "TD", "KD", "HD"]
    for r, b in zip(recorded, back):
        assert _same(r.demonstration, b.demonstration), b.path.name
    # the same poses from the base-frame column and the object's pose (to rounding)
    rebuilt = read_lerobot(dataset, pose_column="observation.tool_pose_base",
                           object_column="observation.object_pose_base")
    for r, b in zip(recorded, rebuilt):
        assert np.allclose(b.tool_pose_object, r.tool_pose_object, atol=1e-12)
    # and from klfd's observation.state, the pose after the 7 joints
    for r, b in zip(recorded, read_lerobot(dataset, pose_column="observation.state", pose_start=7)):
        assert _same(r.demonstration, b.demonstration)


def test_learning_from_the_export_gives_the_sessions_models(session, dataset, tmp_path, capsys):
    learned = tmp_path / "session"
    shutil.copytree(session, learned)
    assert main(["learn", str(learned), "--no-recording"]) == 0
    out = tmp_path / "from-dataset"
    assert main(["learn", str(dataset), "--out", str(out), "--no-recording"]) == 0
    printed = capsys.readouterr().out
    used = "demonstrations used: 4 (episode_000000 TD, episode_000001 TD, episode_000002 KD, episode_000003 HD)"
    assert used in printed
    models = sorted(p.name for p in (learned / "model").glob("*.json"))
    assert models and models == sorted(p.name for p in (out / "model").glob("*.json"))
    for name in models:
        assert (out / "model" / name).read_bytes() == (learned / "model" / name).read_bytes(), name
    assert not (dataset / "model").exists()  # the dataset is left as it was


def _one_line_error(capsys, argv, *expected) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for text in expected:
        assert text in err, err
    return err


def test_bad_input_is_one_line_and_leaves_nothing(session, dataset, tmp_path, capsys):
    before = sorted(p.relative_to(dataset) for p in dataset.rglob("*"))
    _one_line_error(capsys, ["export", str(session), "--format", "lerobot", "--out", str(dataset)], "already exists")
    assert sorted(p.relative_to(dataset) for p in dataset.rglob("*")) == before
    _one_line_error(capsys, ["export", str(tmp_path / "nowhere"), "--format", "lerobot", "--out", str(tmp_path / "x")],
                    "not a directory")
    _one_line_error(capsys, ["export", str(session), "--format", "robomimic", "--out", str(tmp_path / "x"), "--video"],
                    "--video", "only for --format lerobot")
    _one_line_error(capsys, ["export", str(session), "--format", "lerobot", "--out", str(tmp_path / "x"), "--video",
                             "--video-size", "100x7"], "--video-size 100x7", "multiples of 8")
    _one_line_error(capsys, ["export", str(session), "--format", "lerobot", "--out", str(tmp_path / "x"),
                             "--camera", "side"], "only with --video")
    _one_line_error(capsys, ["learn", str(dataset), "--no-recording"], "give --out")
    _one_line_error(capsys, ["learn", str(dataset), "--out", str(tmp_path / "m"), "--pose-column", "observation.nope"],
                    "observation.nope", "--pose-column")
    _one_line_error(capsys, ["learn", str(dataset), "--out", str(tmp_path / "m"), "--pose-start", "9",
                             "--pose-column", "observation.state"], "--pose-start 9")
    assert not (tmp_path / "x").exists() and not (tmp_path / "m" / "model").exists()
    assert not list(tmp_path.glob(".*.part"))
    empty = tmp_path / "empty"
    empty.mkdir()  # an empty directory is accepted
    assert main(["export", str(session), "--format", "lerobot", "--out", str(empty)]) == 0
    assert (empty / "meta" / "info.json").is_file()


def test_a_missing_column_names_the_file_and_column(dataset, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(dataset, copy)
    data = copy / "data" / "chunk-000" / "file-000.parquet"
    table = pq.read_table(data)
    pq.write_table(table.drop_columns(["frame_index"]), data)
    _one_line_error(capsys, ["learn", str(copy), "--out", str(tmp_path / "m")], str(data), "'frame_index'")
    (copy / "meta" / "info.json").unlink()
    # without meta/info.json it is not a dataset: read as a session directory, which it is not either
    _one_line_error(capsys, ["learn", str(copy), "--out", str(tmp_path / "m")], "--out", "no meta/info.json")


def test_a_failed_export_leaves_no_output(session, tmp_path, monkeypatch, capsys):
    import recorder.datasets.lerobot_writer as writer

    def broken(root, task):
        (root / "meta" / "half-written").write_text("")
        raise OSError("disk full")

    monkeypatch.setattr(writer, "_write_tasks", broken)
    out = tmp_path / "dataset"
    _one_line_error(capsys, ["export", str(session), "--format", "lerobot", "--out", str(out)], "disk full")
    assert not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.slow
def test_video_frames_are_rendered_encoded_and_load(session, tmp_path, capsys):
    import os

    av = pytest.importorskip("av")
    out = tmp_path / "video"
    policy = os.sched_getscheduler(0)
    assert main(["export", str(session), "--format", "lerobot", "--out", str(out), "--video",
                 "--camera", "front", "--camera", "side", "--video-size", "64x48"]) == 0
    # the AV1 encoder set this thread to SCHED_FIFO where it could; the export puts the policy back
    assert os.sched_getscheduler(0) == policy
    assert "ms each" in capsys.readouterr().out
    recorded = read_session(session)
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["features"]["observation.images.front"]["shape"] == [48, 64, 3]
    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    for k, r in enumerate(recorded):
        assert episodes[k]["videos/observation.images.side/file_index"] == k
        path = out / "videos" / "observation.images.side" / "chunk-000" / f"file-{k:03d}.mp4"
        with av.open(str(path)) as container:
            frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
        assert len(frames) == len(r.times)
        # the arm is drawn: the image is not one flat colour, and the arm moves between first and last frame
        assert frames[0].std() > 10 and np.abs(frames[0].astype(int) - frames[-1].astype(int)).max() > 30
    stats = json.loads((out / "meta" / "stats.json").read_text())
    assert np.array(stats["observation.images.front"]["mean"]).shape == (3, 1, 1)
    if pytest.importorskip("lerobot_doctor") and shutil.which("rerun"):
        run = subprocess.run([sys.executable, "-m", "lerobot_doctor.cli", "check", str(out), "--fail-on", "fail"],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0 and "[FAIL]" not in run.stdout, run.stdout
        found = rerun_episodes(out, tmp_path / "video.rrd")
        for k, r in enumerate(recorded):
            assert found[f"episode_{k}"]["/observation.images.front"] >= len(r.times)


def test_a_demonstration_that_cannot_be_exported_is_skipped_with_its_name(session, tmp_path, monkeypatch, capsys):
    import recorder.datasets.episode_frames as frames

    real = frames.episode_frames

    def missing_channel(recorded):
        if recorded.path.name == "001.mcap":
            raise ValueError(f"{recorded.path}: /tool_pose/base is missing at 3 samples")
        return real(recorded)

    monkeypatch.setattr(frames, "episode_frames", missing_channel)
    out = tmp_path / "dataset"
    assert main(["export", str(session), "--format", "lerobot", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "001.mcap" in err and "skipped" in err
    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [e["klfd/source"] for e in episodes] == ["000.mcap", "002.mcap", "003.mcap"]


def test_a_lower_fps_keeps_every_kth_step_and_moves_keyframes_to_the_nearest(session, tmp_path, capsys):
    recorded = read_session(session)
    out = tmp_path / "60fps"
    assert main(["export", str(session), "--format", "lerobot", "--out", str(out), "--fps", "60"]) == 0
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["fps"] == 60
    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")
    episodes = np.array(data.column("episode_index").to_pylist())
    stamps = np.array(data.column("sample_time_ns").to_pylist())
    for k, r in enumerate(recorded):
        kept = stamps[episodes == k]
        assert np.array_equal(kept, np.rint(r.times[::4] * 1e9).astype(np.int64))
        assert np.abs(np.diff(kept) - 1e9 / 60).max() <= 1.0  # a uniform clock (to the recorded nanosecond)
    back = read_lerobot(out)
    keyframe = recorded[2].demonstration  # the keyframe demonstration: 3 marks, each moved by at most 2 samples
    assert back[2].demonstration.kind == "KD" and len(back[2].demonstration.t) == len(keyframe.t)
    assert np.abs(back[2].demonstration.t - keyframe.t).max() <= 2 / 240 + 1e-9
    _one_line_error(capsys, ["export", str(session), "--format", "lerobot", "--out", str(tmp_path / "x"),
                             "--fps", "50"], "--fps 50", "divisor", "240")
    assert not (tmp_path / "x").exists()
