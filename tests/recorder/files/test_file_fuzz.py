"""Seeded fuzzing of demonstration files and manifests (issue 23), in the
fast subset: 1,000 mutated demonstration files (bit flips, byte garbage,
truncations, schema swaps, wrong facts, absurd values) and 500 mutated
manifests, made from a small session the daemon records once for this
module. Every one ends in success or a one-line error naming the file;
none in another exception (a traceback), a hang, or a changed result:

- a demonstration file read successfully decodes exactly as the original
  (times, tool poses, joint states, events, metadata), and ``klfd
  inspect``'s check says "ok" exactly when the reader accepts it;
- a manifest is accepted or refused with one line naming it; an accepted
  one makes the reader return only demonstrations whose data and index are
  the originals', and the audit's lines name files;
- the recorded session itself is unchanged afterwards.

The counts per kind and outcome are printed (``pytest -s``)."""

from __future__ import annotations

import collections
import copy
import json
import shutil
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.records import Channel, Message, Metadata, Schema

from klfd.errors import UserError
from recorder.files.manifest import SessionManifest
from recorder.files.session_audit import NOTE, audit_session, check_demo_file
from recorder.files.session_reader import DemoFileError, UnusableDemonstration, read_demo_file, read_session
from tests.recorder.files.fault_files import channel_ids, flip_bit, record_session, rewrite_mcap
from workstation.cli.main import main

SEED = 23
DEMO_KINDS = {"bit flip": 350, "bit flips": 100, "byte garbage": 100, "truncation": 150, "schema swap": 100,
              "wrong facts": 100, "absurd values": 100}
"""Mutated demonstration files per kind (1,000 in all)."""
MANIFESTS = 500
SLOWEST_SECONDS = 5.0
"""No single input may take longer (a hang would; each takes milliseconds)."""


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return record_session(tmp_path_factory.mktemp("fuzz") / "session", demos=3)


def _snapshot(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def _decoded(demo) -> tuple:
    """What a reader of the demonstration gets: its data and the facts that
    change how it is used (type, goal, object frame, status)."""
    frame = demo.object_frame
    return (demo.index, demo.demo_type, demo.goal_xy, demo.status, demo.usable,
            None if frame is None else [list(frame[0]), list(frame[1])], demo.times, demo.tool_pose_object,
            demo.demonstration.x, demo.joint_positions, demo.joint_velocities, demo.tool_pose_base,
            demo.hand_wrench, [(e["event"], e["time_ns"]) for e in demo.events])


def _same(a: tuple, b: tuple) -> bool:
    return len(a) == len(b) and all(
        np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(a, b))


# ----------------------------------------------------------------------- demonstration files
def _rewritten(source: Path, target: Path, change) -> bytes:
    rewrite_mcap(source, target, change)
    return target.read_bytes()


def _schema_swap(rng, source: Path, target: Path) -> bytes:
    ids = channel_ids(source)
    topics = sorted(ids)
    choice = int(rng.integers(5))
    a, b = rng.choice(len(topics), size=2, replace=False)
    if choice == 0:  # two channels exchange topics
        swap = {topics[a]: topics[b], topics[b]: topics[a]}
        change = lambda r: Channel(id=r.id, schema_id=r.schema_id, topic=swap.get(r.topic, r.topic),  # noqa: E731
                                   message_encoding=r.message_encoding,
                                   metadata=r.metadata) if isinstance(r, Channel) else r
    elif choice == 1:  # a channel declares another channel's schema
        other = {}

        def change(r):
            if isinstance(r, Channel):
                other.setdefault(r.topic, r.schema_id)
                if r.topic == topics[a]:
                    return Channel(id=r.id, schema_id=(r.schema_id % 8) + 1, topic=r.topic,
                                   message_encoding=r.message_encoding, metadata=r.metadata)
            return r
    elif choice == 2:  # a schema renamed
        names = ["sensor_msgs/msg/JointState", "geometry_msgs/msg/PoseStamped", "std_msgs/msg/String", "x", ""]
        new = names[int(rng.integers(len(names)))]
        victim = int(rng.integers(1, 9))
        change = lambda r: Schema(id=r.id, name=new, encoding=r.encoding, data=r.data) \
            if isinstance(r, Schema) and r.id == victim else r  # noqa: E731
    elif choice == 3:  # a channel dropped (its messages go with it)
        change = lambda r: None if isinstance(r, Channel) and r.topic == topics[a] else r  # noqa: E731
    else:  # a channel's messages moved to another channel
        moved, into = ids[topics[a]], ids[topics[b]]
        change = lambda r: Message(channel_id=into, sequence=r.sequence, log_time=r.log_time,  # noqa: E731
                                   publish_time=r.publish_time, data=r.data) \
            if isinstance(r, Message) and r.channel_id == moved else r
    return _rewritten(source, target, change)


def _wrong_facts(rng, source: Path, target: Path) -> bytes:
    field = ["demo_index", "goal_xy", "session", "demo_type", "object_frame", None][int(rng.integers(6))]
    values = ["7", "-1", "x", "", "1e308", "[1e308, 0]", "[0.5, 0.1]", "[", "{}", "[[[]]]",
              "[" * 100_000 + "]" * 100_000, '{"skill": "pour"}', '{"name": "other"}', "keyframe", "\u0000",
              "null", "[0.62, -0.05, 1]", json.dumps([[0.0] * 3, [0.0] * 4])]
    value = values[int(rng.integers(len(values)))]

    def change(record):
        if isinstance(record, Metadata) and record.name == "klfd.demo":
            facts = dict(record.metadata)
            if field is None:
                return None
            facts[field] = value
            return Metadata(name=record.name, metadata=facts)
        return record

    return _rewritten(source, target, change)


def _absurd_values(rng, source: Path, target: Path) -> bytes:
    from recorder.files.cdr_reader import joint_state_offsets, stamped_offset

    ids = channel_ids(source)
    topic = ["/tool_pose/object", "/joint_states", "/joint_states velocity", "times"][int(rng.integers(4))]
    value = [float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 1e3, 1e154][int(rng.integers(7))]
    sample = int(rng.integers(25))
    component = int(rng.integers(7))
    seen = collections.Counter()

    def change(record):
        if not isinstance(record, Message):
            return record
        data = bytearray(record.data)
        log_time = record.log_time
        if topic == "times" and record.channel_id == ids["/tool_pose/object"]:
            if seen["t"] == max(1, sample):
                log_time = max(0, log_time - 10**7)  # a time repeated or out of order
            seen["t"] += 1
        elif topic == "/tool_pose/object" and record.channel_id == ids[topic]:
            if seen[topic] == sample:
                at = stamped_offset(record.data) + 8 * component
                data[at:at + 8] = np.float64(value).tobytes()
            seen[topic] += 1
        elif topic.startswith("/joint_states") and record.channel_id == ids["/joint_states"]:
            if seen[topic] == sample:
                n, offsets = joint_state_offsets(record.data)
                at = offsets["velocity" if "velocity" in topic else "position"] + 8 * (component % n)
                data[at:at + 8] = np.float64(value).tobytes()
            seen[topic] += 1
        return Message(channel_id=record.channel_id, sequence=record.sequence, log_time=log_time,
                       publish_time=record.publish_time, data=bytes(data))

    return _rewritten(source, target, change)


def _mutated_demo(kind: str, rng, data: bytes, source: Path, work: Path) -> bytes:
    if kind == "bit flip":
        return flip_bit(data, int(rng.integers(len(data) * 8)))
    if kind == "bit flips":
        for bit in rng.integers(len(data) * 8, size=int(rng.integers(2, 17))):
            data = flip_bit(data, int(bit))
        return data
    if kind == "byte garbage":
        at = int(rng.integers(len(data)))
        garbage = rng.integers(0, 256, size=int(rng.integers(1, 65)), dtype=np.uint8).tobytes()
        return (data[:at] + garbage + data[at + len(garbage):])[:len(data)]
    if kind == "truncation":
        return data[:int(rng.integers(len(data)))]
    return {"schema swap": _schema_swap, "wrong facts": _wrong_facts, "absurd values": _absurd_values}[kind](
        rng, source, work)


def test_mutated_demonstration_files_end_in_success_or_one_line_naming_the_file(recorded, tmp_path, capsys):
    before = _snapshot(recorded)
    manifest = SessionManifest.load(recorded)
    rng = np.random.default_rng(SEED)
    sources = [recorded / entry["file"] for entry in manifest.demos]
    references = [_decoded(read_demo_file(path, entry=entry, session=manifest.session, **_given(entry)))
                  for path, entry in zip(sources, manifest.demos)]
    outcomes = collections.Counter()
    slowest = 0.0
    path = tmp_path / "demos" / "mutated.mcap"
    path.parent.mkdir()
    work = tmp_path / "rewrite.mcap"
    for kind, count in DEMO_KINDS.items():
        for _ in range(count):
            k = int(rng.integers(len(sources)))
            entry = manifest.demos[k]
            path.write_bytes(_mutated_demo(kind, rng, sources[k].read_bytes(), sources[k], work))
            clock = time.perf_counter()
            try:
                demo = read_demo_file(path, entry=entry, session=manifest.session, **_given(entry))
                decoded = _decoded(demo)  # the lazily decoded channels too
            except DemoFileError as error:
                message = str(error)
                assert message.startswith(f"{path}: ") and "\n" not in message, message
                demo = None
                unusable = isinstance(error, UnusableDemonstration)
            verdict = check_demo_file(path, entry, manifest.session)
            slowest = max(slowest, time.perf_counter() - clock)
            assert "\n" not in verdict
            if demo is not None:
                assert _same(decoded, references[k]), f"{kind}: decoded data changed silently"
                assert verdict == "ok", (kind, verdict)
                outcomes[kind, "read unchanged"] += 1
            else:
                assert verdict != "ok" and verdict.startswith(NOTE) == unusable, (kind, verdict, message)
                outcomes[kind, "refused"] += 1
            if sum(outcomes.values()) % 50 == 0:  # the command itself, now and then
                code = main(["inspect", str(path)])
                err = capsys.readouterr().err
                assert code in (0, 2) and len(err.strip().splitlines()) <= 1 and "Traceback" not in err
                assert code == 0 or str(path) in err
    assert sum(outcomes.values()) == 1000
    assert slowest < SLOWEST_SECONDS
    for kind in ("bit flip", "bit flips", "byte garbage", "truncation"):
        assert outcomes[kind, "refused"] >= 0.9 * DEMO_KINDS[kind]  # damage is found, not decoded
    assert outcomes["absurd values", "read unchanged"] == 0  # every absurd value changes data: all refused
    assert _snapshot(recorded) == before
    with capsys.disabled():
        print(f"\ndemonstration files: {dict(sorted(outcomes.items()))}, slowest {slowest * 1e3:.0f} ms")


def _given(entry: dict) -> dict:
    return {"index": entry["index"], "status": entry["status"], "usable": entry["usable"], "goal_xy": entry["goal_xy"]}


# ------------------------------------------------------------------------------- manifests
HOSTILE = [None, True, -1, 0, 3, 2**70, 1e308, -1e308, 1e-300, float("nan"), "", "x", "x" * 20_000, [], {}, [1e308, 0],
           [0.62, -0.05], [0.5, 0.1], "demos/000.mcap", "demos/001.mcap", "../../../etc/passwd", "/etc/passwd.mcap",
           "demos/0\u0000.mcap", "demos/\ud800.mcap", "demos/missing.mcap", "complete", "recovered", "discarded",
           "trajectory", "keyframe", {"a": [1]}, [[0, 5]], ["start"], 0.004166666666666667, "place", "pour"]
ENTRY_FIELDS = ["index", "file", "status", "usable", "demo_type", "skill", "goal_xy", "seed", "start_time",
                "end_time", "duration", "samples", "keyframes", "segments", "keyframe_samples", "segment_samples",
                "events", "facts", "reason", "colour"]
SESSION_FIELDS = ["skill", "evaluation_goal", "time_step", "n_beans", "teaching_goals", "name", "teacher", "source",
                  "seed", "demo_types", "unknown"]


def _mutated_manifest(rng, document: dict, text: str) -> str:
    kind = int(rng.integers(10))
    if kind == 0:  # bytes of the text
        data = bytearray(text.encode())
        for at in rng.integers(len(data), size=int(rng.integers(1, 4))):
            data[int(at)] ^= 1 << int(rng.integers(8))
        return data.decode("utf-8", errors="replace")
    if kind == 1:
        return text[:int(rng.integers(len(text)))]
    if kind == 2:  # deep nesting somewhere
        depth = int(rng.choice([10, 63, 65, 1000, 200_000]))
        deep = "[" * depth + "]" * depth
        return text.replace('"reason": "', '"reason": ' + deep + ', "x": "', 1) if rng.integers(2) else deep
    document = copy.deepcopy(document)
    demos = document["demos"]
    k = int(rng.integers(len(demos)))
    if kind in (3, 4, 5):
        demos[k][ENTRY_FIELDS[int(rng.integers(len(ENTRY_FIELDS)))]] = HOSTILE[int(rng.integers(len(HOSTILE)))]
    elif kind == 6:
        demos[k].pop(ENTRY_FIELDS[int(rng.integers(len(ENTRY_FIELDS)))], None)
    elif kind == 7:
        demos.append(dict(demos[k], index=int(rng.integers(3, 9))) if rng.integers(2) else demos[k])
    elif kind == 8:
        document["session"][SESSION_FIELDS[int(rng.integers(len(SESSION_FIELDS)))]] = \
            HOSTILE[int(rng.integers(len(HOSTILE)))]
    else:
        top = ["format", "version", "session", "demos", "extra"][int(rng.integers(5))]
        document[top] = HOSTILE[int(rng.integers(len(HOSTILE)))]
    return json.dumps(document)


def test_mutated_manifests_end_in_success_or_one_line_naming_the_file(recorded, tmp_path, capsys):
    before = _snapshot(recorded)
    session = tmp_path / "session"
    shutil.copytree(recorded, session)
    (session / "demos" / "003.mcap").symlink_to("000.mcap")  # a link a mutated entry may name
    manifest_path = session / "manifest.json"
    text = manifest_path.read_text()
    document = json.loads(text)
    references = {d.path.name: _decoded(d) for d in read_session(session)}
    rng = np.random.default_rng(SEED)
    outcomes = collections.Counter()
    slowest = 0.0
    for number in range(MANIFESTS):
        manifest_path.write_text(_mutated_manifest(rng, document, text), errors="surrogatepass")
        clock = time.perf_counter()
        try:
            SessionManifest.load(session)
        except UserError as error:
            message = str(error)
            assert message.startswith(f"{manifest_path}: ") and "\n" not in message, message
            outcomes["refused"] += 1
            continue
        finally:
            slowest = max(slowest, time.perf_counter() - clock)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            demos = read_session(session)
        for warning in caught:
            line = str(warning.message)
            assert "\n" not in line and line.startswith(str(session / "demos")), line
        for demo in demos:  # only the recorded data, under its own index
            assert _same(_decoded(demo), references[demo.path.resolve().name]), demo
        audit = audit_session(session)
        assert all("\n" not in p and p.startswith(str(session)) for p in audit.problems), audit.problems
        slowest = max(slowest, time.perf_counter() - clock)
        outcomes["accepted, " + ("some skipped" if caught else "read")] += 1
        if number % 25 == 0:
            code = main(["inspect", str(session)])
            err = capsys.readouterr().err
            assert code in (0, 1) and "Traceback" not in err
            assert all(line.startswith(f"klfd inspect: {session}") for line in err.strip().splitlines())
    assert sum(outcomes.values()) == MANIFESTS
    assert outcomes["refused"] >= MANIFESTS // 4 and outcomes["accepted, read"] >= 10
    assert slowest < SLOWEST_SECONDS
    assert _snapshot(recorded) == before
    with capsys.disabled():
        print(f"\nmanifests: {dict(sorted(outcomes.items()))}, slowest {slowest * 1e3:.0f} ms")
