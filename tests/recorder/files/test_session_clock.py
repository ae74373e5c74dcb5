"""The files' clock (recorder/files/mcap_writer.py, recorder/daemon/daemon.py,
recorder/files/session_reader.py): every time on file is the session's
wall-clock start plus simulated time (log and publish times, header stamps,
``/clock``), the offset is in the facts record, and readers get the
simulated times back, the same as from a file without an offset."""

from __future__ import annotations

import time
from datetime import datetime, timezone

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from recorder.daemon.daemon import TeachingDaemon
from recorder.daemon.protocol import Request
from recorder.files.record_names import CLOCK_OFFSET_FACT, FACTS_METADATA
from recorder.files.session_reader import clock_offset_ns, read_demo_file
from recorder.world.world import WorldConfig

SCOOP = WorldConfig(skill="scoop", goal_xy=(0.74, -0.08), n_beans=12, settle_time=0.2)


def _record(directory, offset_ns=None):
    """One short trajectory demonstration; ``offset_ns`` replaces the daemon's clock offset."""
    daemon = TeachingDaemon(directory, SCOOP, pace="fast")
    try:
        if offset_ns is not None:
            daemon.clock_offset_ns = offset_ns
        assert daemon.handle(Request("start", {"type": "trajectory"}))["ok"]
        pose = daemon.world.state().tool_pose_base.tolist()
        up = [pose[0], pose[1], pose[2] + 0.03, *pose[3:]]
        assert daemon.handle(Request("hand", {"waypoints": [[0.2, *up], [0.4, *pose]]}))["ok"]
        assert daemon.handle(Request("end"))["ok"]
        return daemon.clock_offset_ns
    finally:
        daemon.close("test finished")


def _messages(path):
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        facts = next(dict(m.metadata) for m in reader.iter_metadata() if m.name == FACTS_METADATA)
        messages = [(c.topic, m.log_time, m.publish_time, d) for _, c, m, d in reader.iter_decoded_messages()]
    return facts, messages


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_every_time_on_file_is_the_session_wall_clock_plus_simulated_time(tmp_path):
    before = time.time_ns()
    offset = _record(tmp_path / "session")
    after = time.time_ns()
    assert before <= offset <= after
    facts, messages = _messages(tmp_path / "session" / "demos" / "000.mcap")
    assert int(facts[CLOCK_OFFSET_FACT]) == offset
    assert all(log == publish for _, log, publish, _ in messages)
    first = min(log for _, log, _, _ in messages)
    assert (datetime.fromtimestamp(first * 1e-9, timezone.utc).date()
            == datetime.fromtimestamp(before * 1e-9, timezone.utc).date())
    assert 0 <= first - offset < 60 * 1_000_000_000  # simulated seconds since the daemon started
    for topic, log, _, message in messages:
        if topic == "/joint_states":
            assert _ns(message.header.stamp) == log
    clock = [(log, _ns(message.clock)) for topic, log, _, message in messages if topic == "/clock"]
    tf = [log for topic, log, _, _ in messages if topic == "/tf"]
    assert clock and all(log == stamp for log, stamp in clock) and [log for log, _ in clock] == tf


def test_readers_subtract_the_offset_and_get_what_a_file_without_one_gives(tmp_path):
    _record(tmp_path / "offset", offset_ns=1_798_000_000_123_456_789)
    _record(tmp_path / "plain", offset_ns=0)
    shifted = read_demo_file(tmp_path / "offset" / "demos" / "000.mcap")
    plain = read_demo_file(tmp_path / "plain" / "demos" / "000.mcap")
    assert shifted.clock_offset_ns == 1_798_000_000_123_456_789 and plain.clock_offset_ns == 0
    assert shifted.times[0] == 0.0 and np.array_equal(shifted.times, plain.times)
    assert np.array_equal(shifted.tool_pose_object, plain.tool_pose_object)
    assert shifted.start_time == plain.start_time < 60
    assert [e["time_ns"] for e in shifted.events] == [e["time_ns"] for e in plain.events]
    assert [e["sample_index"] for e in shifted.events] == [e["sample_index"] for e in plain.events]
    assert np.array_equal(shifted.bean_times, plain.bean_times) and len(shifted.bean_times) > 0
    assert np.array_equal(shifted.joint_positions, plain.joint_positions)
    assert np.array_equal(shifted.demonstration.t, plain.demonstration.t)


def test_facts_without_an_offset_are_files_on_the_simulated_clock():
    assert clock_offset_ns({}) == 0 and clock_offset_ns({CLOCK_OFFSET_FACT: "17"}) == 17
