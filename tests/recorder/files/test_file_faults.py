"""Damaged and wrong session files found by fault injection (issue 23):
recovered empty files, flipped bits, files shared or copied between
demonstrations and sessions, link loops, deep nesting, absurd numbers. Each
ends in one line naming the file (and field), nothing else is lost, and
``klfd inspect`` reports what ``klfd learn`` would refuse."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from klfd.errors import UserError
from recorder.files.manifest import SessionManifest
from recorder.files.mcap_writer import DemoWriter
from recorder.files.session_reader import DemoFileError, SkippedDemoWarning, read_demo_file, read_session
from tests.recorder.files.fault_files import (
    flip_bit,
    open_daemon,
    record_demo,
    record_session,
    with_facts,
    with_pose_value,
)
from workstation.cli.main import main


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return record_session(tmp_path_factory.mktemp("faults") / "session", demos=3)


@pytest.fixture(scope="module")
def other_session(tmp_path_factory):
    """A session recorded under other facts (its own name)."""
    return record_session(tmp_path_factory.mktemp("other") / "session", demos=2,
                          session={"skill": "place", "evaluation_goal": [0.6, 0.0], "name": "someone else's"})


@pytest.fixture
def session(recorded, tmp_path):
    target = tmp_path / "session"
    shutil.copytree(recorded, target)
    return target


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(map(str, argv)))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _edit(directory: Path, change) -> None:
    path = directory / "manifest.json"
    document = json.loads(path.read_text())
    change(document)
    path.write_text(json.dumps(document))


def _read_quietly(directory: Path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        demos = read_session(directory)
    return demos, [str(w.message) for w in caught]


def _start_entry(directory: Path, index: int) -> None:
    """The manifest entry a ``start`` writes before its first sample."""
    manifest = SessionManifest.load(directory)
    manifest.upsert(index, file=f"demos/{index:03d}.mcap", status="recording", usable=False,
                    demo_type="trajectory", start_time=1.0)
    manifest.save()


# --------------------------------------------------------- item 1 and 2: recovered files without samples
@pytest.mark.parametrize("content", ["empty", "header only", "no samples"])
def test_a_recovered_file_without_samples_is_an_unusable_entry_every_tool_accepts(session, capsys, content):
    """An empty ``.part`` (a full disk before the first flush), one torn after
    its header, and one killed 0-30 ms after ``start`` (latched messages,
    no joint states) used to give ``end_time: null``, refused by every tool,
    or made ``klfd inspect`` exit 1 for the whole session."""
    part = session / "demos" / "003.mcap.part"
    if content == "no samples":
        daemon = open_daemon(session)  # a writer as ``start`` opens it, killed before the first state
        world = daemon.world
        writer = DemoWriter(session / "demos" / "003.mcap", {"demo_index": 3}, world.description_urdf,
                            world.joint_names, world.base_link_name, world.object_frame, world.time)
        writer.abandon()
        daemon.close("test")
    else:
        data = (session / "demos" / "000.mcap").read_bytes()
        part.write_bytes(b"" if content == "empty" else data[:40])
    _start_entry(session, 3)
    before = {p.name: p.read_bytes() for p in (session / "demos").glob("00[0-2].mcap")}

    daemon = open_daemon(session)  # recovers the .part
    daemon.close("test")
    code, out, err = _run(capsys, "inspect", session)
    assert code == 0 and err == "", err
    assert "demos/003.mcap (not usable: no /joint_states messages)" in out
    entry = SessionManifest.load(session).entry(3)
    assert entry["status"] == "recovered" and entry["usable"] is False and entry["samples"] == 0
    assert "no joint states" in entry["reason"]
    assert ("end_time" not in entry) if content != "no samples" else isinstance(entry["end_time"], float)
    assert not part.exists() and (session / "demos" / "003.mcap").is_file()
    demos, skipped = _read_quietly(session)
    assert [d.index for d in demos] == [0, 1, 2] and skipped == []
    assert {p.name: p.read_bytes() for p in (session / "demos").glob("00[0-2].mcap")} == before
    daemon = open_daemon(session)  # the daemon accepts the session again and records on
    try:
        assert record_demo(daemon)["demo_index"] == 4
    finally:
        daemon.close("test")


def test_a_manifest_left_with_end_time_null_by_an_earlier_recovery_is_read(session, capsys):
    _edit(session, lambda d: d["demos"][0].update(status="recovered", usable=False, end_time=None))
    assert SessionManifest.load(session).entry(0)["end_time"] is None
    assert _run(capsys, "inspect", session)[0] == 0
    assert [d.index for d in _read_quietly(session)[0]] == [1, 2]


# ---------------------------------------------------------------------------- item 6: flipped bits
def _decoded(demo):
    return (demo.times, demo.tool_pose_object, demo.joint_positions, demo.tool_pose_base,
            [e["event"] for e in demo.events], demo.metadata, demo.attachments)


def _same(a, b) -> bool:
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(a, b))


def test_every_single_bit_flip_is_refused_naming_the_file_or_changes_nothing(recorded, tmp_path):
    """60 seeded flips over the whole file: before the CRC checks 14 of 60
    changed the decoded data silently (e.g. 1.95 mm on /tool_pose/object)."""
    source = recorded / "demos" / "001.mcap"
    data = source.read_bytes()
    reference = _decoded(read_demo_file(source))
    rng = np.random.default_rng(6)
    refused = 0
    for bit in rng.integers(0, len(data) * 8, size=60):
        path = tmp_path / "001.mcap"
        path.write_bytes(flip_bit(data, int(bit)))
        try:
            demo = read_demo_file(path)
        except DemoFileError as error:
            assert str(error).startswith(str(path)) and "\n" not in str(error)
            refused += 1
            continue
        assert _same(_decoded(demo), reference), f"bit {bit} changed the data silently"
    assert refused >= 55  # a flip in the footer's last bytes or the closing magic changes no data


def test_a_flipped_bit_is_reported_by_inspect_and_named_by_learn(session, capsys):
    path = session / "demos" / "001.mcap"
    data = path.read_bytes()
    path.write_bytes(flip_bit(data, 8 * (len(data) // 2)))
    code, out, err = _run(capsys, "inspect", session)
    assert code == 1 and _one_line(err).startswith(f"klfd inspect: {path}: ")
    assert "CRC" in err
    code, _, err = _run(capsys, "inspect", path)
    assert code == 2 and str(path) in _one_line(err) and "CRC" in err
    demos, skipped = _read_quietly(session)
    assert [d.index for d in demos] == [0, 2]
    assert len(skipped) == 1 and skipped[0].startswith(f"{path}: ") and "CRC" in skipped[0]


def test_the_writer_fills_the_data_section_crc_the_mcap_library_checks(recorded):
    from mcap.records import DataEnd
    from mcap.stream_reader import StreamReader

    path = recorded / "demos" / "000.mcap"
    with open(path, "rb") as stream:
        ends = [r for r in StreamReader(stream, validate_crcs=True).records if isinstance(r, DataEnd)]
    assert len(ends) == 1 and ends[0].data_section_crc != 0
    from mcap.stream_reader import CRCValidationError

    damaged = flip_bit(path.read_bytes(), 8 * 300)  # inside the header or schemas: outside every chunk
    with pytest.raises(CRCValidationError):
        list(StreamReader(__import__("io").BytesIO(damaged), validate_crcs=True).records)


# ------------------------------------------------------------- item 7: shared and copied files
def test_two_entries_naming_one_file_are_refused_naming_it(session, capsys):
    _edit(session, lambda d: d["demos"].__setitem__(1, {**d["demos"][1], "file": "demos/000.mcap"}))
    with pytest.raises(UserError, match=r"demos\[1\] field 'file': 'demos/000.mcap' is the file of demos\[0\]"):
        SessionManifest.load(session)
    code, _, err = _run(capsys, "inspect", session)
    assert code == 2 and "demos/000.mcap" in _one_line(err)
    code, _, err = _run(capsys, "learn", session, "--no-recording")
    assert code == 2 and "is the file of demos[0]" in _one_line(err)


def test_a_demo_that_is_a_link_to_another_demo_is_refused(session, capsys):
    link = session / "demos" / "001.mcap"
    link.unlink()
    link.symlink_to("000.mcap")
    with pytest.raises(UserError, match=r"demos\[1\] field 'file': 'demos/001.mcap' is the file of demos\[0\]"):
        SessionManifest.load(session)
    assert _run(capsys, "inspect", session)[0] == 2


@pytest.mark.parametrize("source", ["this session's 000.mcap", "another session's 001.mcap"])
def test_a_demo_copied_over_another_is_refused_by_its_own_facts(session, other_session, capsys, source):
    target = session / "demos" / "001.mcap"
    if source.startswith("this"):
        shutil.copy(session / "demos" / "000.mcap", target)
        expected = "says demonstration '0', the manifest lists it as 1"
    else:
        shutil.copy(other_session / "demos" / "001.mcap", target)
        expected = "session fact 'name'"
    demos, skipped = _read_quietly(session)
    assert [d.index for d in demos] == [0, 2]
    assert len(skipped) == 1 and skipped[0].startswith(f"{target}: ") and expected in skipped[0]
    code, out, err = _run(capsys, "inspect", session)
    assert code == 1 and _one_line(err).startswith(f"klfd inspect: {target}: ") and expected in err


def test_a_demo_recorded_at_another_goal_is_refused(session):
    target = session / "demos" / "001.mcap"
    with_facts(session / "demos" / "001.mcap", session / "x.mcap", goal_xy="[0.5, 0.1]")
    shutil.move(session / "x.mcap", target)
    with pytest.raises(DemoFileError, match="has goal_xy"):
        read_demo_file(target, 1, "complete", True, [0.62, -0.05])


# ------------------------------------------------------------------------- item 8: tracebacks and hangs
def test_a_demo_file_linked_to_itself_is_one_line(session, capsys):
    link = session / "demos" / "001.mcap"
    link.unlink()
    link.symlink_to("001.mcap")
    with pytest.raises(UserError, match="demos/001.mcap cannot be resolved"):
        SessionManifest.load(session)
    for command in (["inspect", session], ["learn", session, "--no-recording"]):
        code, _, err = _run(capsys, *command)
        assert code == 2 and "001.mcap cannot be resolved" in _one_line(err)


def test_a_manifest_nested_200000_deep_is_one_line_in_every_tool(session, capsys):
    path = session / "manifest.json"
    path.write_text("[" * 200_000 + "]" * 200_000)
    with pytest.raises(UserError, match="nested 200000 levels deep"):
        SessionManifest.load(session)
    for command in (["inspect", session], ["learn", session, "--no-recording"],
                    ["daemon", "--out", session, "--skill", "place", "--port", "0", "--no-rrd"]):
        code, _, err = _run(capsys, *command)
        assert code == 2 and f"{path}: JSON nested 200000 levels deep" in _one_line(err)
    deep_facts = {"demos": [], "format": "klfd.session_manifest", "version": 1,
                  "session": {"skill": "place", "teacher": json.loads("[" * 60 + "]" * 60)}}
    path.write_text(json.dumps(deep_facts))
    with pytest.raises(UserError, match="teacher"):  # within the bound: the field check names it
        SessionManifest.load(session)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["session"].update(time_step=1e-300), "session key 'time_step': expected seconds, 0.0001 <="),
        (lambda d: d["demos"][0].update(goal_xy=[1e308, 0]), "demos[0] field 'goal_xy': expected [x, y] in metres, "
                                                              "each within 2 m"),
        (lambda d: d["demos"][0].update(file="demos/0\u0000.mcap"), "demos[0] field 'file': expected a path of "
                                                                     "printable characters"),
        (lambda d: d["demos"][0].update(file="demos/\ud800.mcap"), "demos[0] field 'file'"),
    ],
)
def test_absurd_manifest_values_are_refused_naming_the_field(session, capsys, change, message):
    _edit(session, change)
    with pytest.raises(UserError) as error:
        SessionManifest.load(session)
    assert message in str(error.value) and str(session / "manifest.json") in str(error.value)
    for command in (["inspect", session], ["learn", session, "--no-recording"]):
        code, _, err = _run(capsys, *command)
        assert code == 2 and message in _one_line(err)


@pytest.mark.parametrize("value", [1e300, -1e300, 5.0])
def test_an_absurd_tool_pose_skips_the_demo_naming_the_file_and_learning_goes_on(session, capsys, value):
    """A tool pose of 1e300 aborted the whole ``klfd learn``."""
    target = session / "demos" / "002.mcap"
    with_pose_value(target, session / "x.mcap", value)
    shutil.move(session / "x.mcap", target)
    with pytest.raises(DemoFileError, match=r"002.mcap: /tool_pose/object sample 5: position within 4 m"):
        read_demo_file(target)
    code, _, err = _run(capsys, "inspect", session)
    assert code == 1 and _one_line(err).startswith(f"klfd inspect: {target}: /tool_pose/object sample 5")
    code, out, err = _run(capsys, "learn", session, "--no-recording")
    assert code == 0, err
    assert "demonstrations used: 2 (000.mcap TD, 001.mcap TD)" in out
    assert f"klfd learn: warning: {target}: /tool_pose/object sample 5" in _one_line(err)


def test_an_untouched_rewrite_reads_the_same(recorded, tmp_path):
    """The fault helpers' rewrite keeps the data (so the refusals above are the changes')."""
    from tests.recorder.files.fault_files import rewrite_mcap

    source = recorded / "demos" / "002.mcap"
    rewrite_mcap(source, tmp_path / "002.mcap")
    assert _same(_decoded(read_demo_file(tmp_path / "002.mcap")), _decoded(read_demo_file(source)))


# ------------------------------------------------------------------------- item 11: one-line warnings
def test_a_skipped_file_is_one_warning_line_naming_it(session, tmp_path):
    import subprocess
    import sys

    (session / "demos" / "001.mcap").write_bytes(b"\x89MCAP0\r\nnot a recording")
    script = ("import sys; from recorder.files.session_reader import read_session; "
              "print(len(read_session(sys.argv[1])))")
    done = subprocess.run([sys.executable, "-c", script, str(session)], capture_output=True, text=True, timeout=120,
                          env={**__import__("os").environ, "PYTHONPATH": str(Path(__file__).resolve().parents[3])})
    assert done.returncode == 0 and done.stdout.strip() == "2"
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"warning: {session / 'demos' / '001.mcap'}: unreadable MCAP")
    assert lines[0].endswith("; skipped")
    with pytest.warns(SkippedDemoWarning):
        read_session(session)


def test_inspect_of_a_model_nested_200000_deep_is_one_line(tmp_path, capsys):
    path = tmp_path / "klfd.spd.json"
    path.write_text("[" * 200_000 + "]" * 200_000)
    code, _, err = _run(capsys, "inspect", path)
    assert code == 2 and _one_line(err) == (f"klfd inspect: {path}: JSON nested 200000 levels deep; "
                                           "a model file has at most 64")
