"""The teaching state machine (recorder/daemon/state_machine.py): every command in
the wrong state is rejected with a reason and changes nothing."""

from __future__ import annotations

import copy

import pytest

from recorder.daemon.state_machine import CommandRejected, TeachingStateMachine


def _snapshot(machine: TeachingStateMachine):
    return machine.state, copy.deepcopy(machine.demo)


def _rejected(machine, call, *args, match: str):
    before = _snapshot(machine)
    with pytest.raises(CommandRejected, match=match):
        call(*args)
    after = _snapshot(machine)
    assert after[0] == before[0]
    assert (after[1] is None and before[1] is None) or vars(after[1]) == vars(before[1])


def test_commands_before_start_are_rejected():
    m = TeachingStateMachine()
    _rejected(m, m.keyframe, 0, match="send 'start' first")
    _rejected(m, m.check_end, 0, match="send 'start' first")
    _rejected(m, m.segment_on, 0, match="send 'start' first")
    _rejected(m, m.discard, match="no demonstration")
    assert m.state == "idle"


def test_start_during_a_demonstration_and_reset_are_rejected():
    m = TeachingStateMachine()
    m.start("keyframe", 4)
    _rejected(m, m.start, "trajectory", 5, match="demonstration 4 is being recorded")
    _rejected(m, m.require_idle, "reset", match="reset: keyframe demonstration 4")


def test_end_twice_is_rejected():
    m = TeachingStateMachine()
    m.start("trajectory", 0)
    assert m.check_end(10) is False
    m.end()
    _rejected(m, m.check_end, 11, match="no demonstration")


def test_keyframes_need_a_keyframe_or_hybrid_demonstration_and_a_new_sample():
    m = TeachingStateMachine()
    m.start("trajectory", 0)
    _rejected(m, m.keyframe, 3, match="trajectory demonstration has no keyframes")
    m.discard()
    m.start("keyframe", 1)
    assert m.keyframe(3) == 1
    _rejected(m, m.keyframe, 3, match="no new sample")
    assert m.keyframe(7) == 2


def test_segments_only_in_hybrid_demonstrations_and_properly_nested():
    m = TeachingStateMachine()
    m.start("keyframe", 0)
    _rejected(m, m.segment_on, 1, match="only hybrid")
    m.discard()
    m.start("hybrid", 1)
    _rejected(m, m.segment_off, 1, match="no segment is open")
    m.segment_on(2)
    _rejected(m, m.segment_on, 3, match="already open")
    _rejected(m, m.keyframe, 3, match="segment is open")
    _rejected(m, m.segment_off, 2, match="no motion")
    assert m.segment_off(9) == 1
    assert m.demo.segments == [(2, 9)]


def test_end_needs_usable_content():
    m = TeachingStateMachine()
    m.start("trajectory", 0)
    _rejected(m, m.check_end, 0, match="single sample")
    m.discard()
    m.start("keyframe", 1)
    m.keyframe(5)
    _rejected(m, m.check_end, 8, match="at least 2 keyframes, it has 1")
    m.keyframe(8)
    assert m.check_end(8) is False
    m.end()
    m.start("hybrid", 2)
    _rejected(m, m.check_end, 4, match="needs keyframes or a segment")


def test_end_closes_an_open_hybrid_segment():
    m = TeachingStateMachine()
    m.start("hybrid", 0)
    m.segment_on(1)
    assert m.check_end(6) is True
    m.segment_off(6)
    demo = m.end()
    assert demo.segments == [(1, 6)] and m.state == "idle"
