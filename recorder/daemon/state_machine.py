"""What a teaching command may do in which state (paper §3: the teacher marks
start, keyframes and end; hybrid demonstrations mix trajectory segments and
keyframes).

::

             start --type T                 end / discard
    idle ─────────────────────► recording ────────────────► idle
                                 │  keyframe        (keyframe, hybrid)
                                 │  segment on/off  (hybrid)

Every method checks first and changes state only when the command is
accepted; a rejected command raises :class:`CommandRejected` with a one-line
reason and leaves everything as it was. Marks refer to *sample indices*: the
recorded physics steps of the demonstration, 0 being the state at ``start``.

Rules (decisions where the paper is silent):

- a keyframe marks the latest sample; two keyframes on one sample, a
  keyframe in a trajectory demonstration, or a keyframe inside an open
  segment are rejected;
- a segment covers the samples from its ``on`` to its ``off`` mark
  (inclusive); it needs at least one step between them;
- ``end`` needs content a learner can use (a ``klfd.Demonstration``): two
  samples for a trajectory demonstration, two keyframes for a keyframe one,
  two keyframe-or-segment samples for a hybrid one; an open segment is
  closed at ``end``;
- ``reset`` (a new goal location) only between demonstrations.
"""

from __future__ import annotations

from dataclasses import dataclass, field


class CommandRejected(Exception):
    """A command that is not allowed now; the message says why and what to do."""


@dataclass
class DemoProgress:
    """The demonstration being recorded."""

    index: int
    demo_type: str
    keyframes: list[int] = field(default_factory=list)
    segments: list[tuple[int, int]] = field(default_factory=list)
    open_segment: int | None = None

    @property
    def content_samples(self) -> int:
        """Samples a learner would use (keyframes plus segment samples), at
        the marks made so far."""
        in_segments = set()
        for on, off in self.segments:
            in_segments.update(range(on, off + 1))
        return len(in_segments | set(self.keyframes))


class TeachingStateMachine:
    """The demonstration state of one teaching daemon."""

    def __init__(self) -> None:
        self.demo: DemoProgress | None = None

    @property
    def state(self) -> str:
        return "idle" if self.demo is None else "recording"

    def _recording(self, cmd: str) -> DemoProgress:
        if self.demo is None:
            raise CommandRejected(f"{cmd}: no demonstration is being recorded; send 'start' first")
        return self.demo

    def require_idle(self, cmd: str) -> None:
        if self.demo is not None:
            raise CommandRejected(
                f"{cmd}: {self.demo.demo_type} demonstration {self.demo.index} is being recorded; "
                "send 'end' or 'discard' first"
            )

    def start(self, demo_type: str, index: int) -> DemoProgress:
        self.require_idle("start")
        self.demo = DemoProgress(index, demo_type)
        return self.demo

    def keyframe(self, sample: int) -> int:
        """Mark ``sample``; returns the keyframe count."""
        demo = self._recording("keyframe")
        if demo.demo_type == "trajectory":
            raise CommandRejected("keyframe: a trajectory demonstration has no keyframes; "
                                  "start a keyframe or hybrid demonstration")
        if demo.open_segment is not None:
            raise CommandRejected("keyframe: a trajectory segment is open; send 'segment off' first")
        if demo.keyframes and demo.keyframes[-1] == sample:
            raise CommandRejected("keyframe: no new sample since the last keyframe; move the arm first")
        demo.keyframes.append(sample)
        return len(demo.keyframes)

    def segment_on(self, sample: int) -> int:
        demo = self._recording("segment")
        if demo.demo_type != "hybrid":
            raise CommandRejected(f"segment: only hybrid demonstrations have segments (this one is {demo.demo_type})")
        if demo.open_segment is not None:
            raise CommandRejected("segment on: a segment is already open; send 'segment off' first")
        demo.open_segment = sample
        return len(demo.segments) + 1

    def segment_off(self, sample: int) -> int:
        demo = self._recording("segment")
        if demo.demo_type != "hybrid":
            raise CommandRejected(f"segment: only hybrid demonstrations have segments (this one is {demo.demo_type})")
        if demo.open_segment is None:
            raise CommandRejected("segment off: no segment is open; send 'segment on' first")
        if sample <= demo.open_segment:
            raise CommandRejected("segment off: the segment has no motion yet; move the arm first")
        demo.segments.append((demo.open_segment, sample))
        demo.open_segment = None
        return len(demo.segments)

    def check_end(self, sample: int) -> bool:
        """Raise if ``end`` is not allowed at ``sample``; returns whether an
        open segment must be closed first."""
        demo = self._recording("end")
        closes_segment = demo.open_segment is not None and sample > demo.open_segment
        if demo.demo_type == "trajectory":
            if sample < 1:
                raise CommandRejected("end: the trajectory has a single sample; move the arm first")
            return False
        if demo.demo_type == "keyframe" and len(demo.keyframes) < 2:
            raise CommandRejected(
                f"end: a keyframe demonstration needs at least 2 keyframes, it has {len(demo.keyframes)}; "
                "mark more or discard"
            )
        if demo.demo_type == "hybrid":
            pending = [(demo.open_segment, sample)] if closes_segment else []
            trial = DemoProgress(demo.index, demo.demo_type, demo.keyframes, demo.segments + pending)
            if trial.content_samples < 2:
                raise CommandRejected("end: the hybrid demonstration needs keyframes or a segment; "
                                      "mark more or discard")
        return closes_segment

    def end(self) -> DemoProgress:
        demo = self._recording("end")
        self.demo = None
        return demo

    def discard(self) -> DemoProgress:
        demo = self._recording("discard")
        self.demo = None
        return demo
