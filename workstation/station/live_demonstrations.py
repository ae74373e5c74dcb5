"""The demonstrations of a teaching session kept in memory as they are
recorded, so relearning after each ``end`` reads no file.

:class:`LiveDemonstrations` is a daemon observer
(``recorder.daemon.TeachingDaemon.observers``). It sees the same samples the
demonstration file gets: the state at ``start`` is sample 0 and every
physics step after it the next one, so the event's ``sample_index`` marks
the same samples as in the file. At ``end`` it builds the demonstration
exactly as the session reader does from the file
(``recorder.files.session_reader.demonstration_from_marks``: tool pose in the goal
object's frame, seconds since ``start``) and hands a
:class:`LiveDemonstration` to ``on_demonstration``; a discarded or
interrupted demonstration is dropped.

A skill of several objects (``scoop_pour``) keeps each object's frame as the
demonstration's file records it (the ``object_frames`` fact), so the
demonstration is what ``workstation.learn_session.task_frames_of`` reads
from a recording: ``demonstration``, ``object_frame``, ``object_frames`` and
``path`` (the file it was recorded to).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from recorder.files.session_reader import demonstration_from_marks


@dataclass(frozen=True, eq=False)
class LiveDemonstration:
    """One finished demonstration. ``demonstration``: ``klfd.Demonstration``
    of tool poses (7,) in the object frame; ``path_base`` (n, 3): tool
    positions in the base frame (m) of every sample, for the view;
    ``grams_in_spoon`` / ``grams_in_cup`` at the end; ``object_frame``
    (position (3,), quaternion (4,)) when it was taught; ``object_frames``
    ({name: (position (3,), quaternion (4,))}, base frame) of a world of
    several objects, else None; ``path``: its file (``DIR/demos/NNN.mcap``),
    or None when the source gives none."""

    index: int
    demo_type: str
    demonstration: object
    path_base: np.ndarray
    grams_in_spoon: float
    grams_in_cup: float
    object_frame: tuple
    duration: float
    object_frames: dict | None = None
    path: Path | None = None


class LiveDemonstrations:
    """Daemon observer collecting each demonstration's samples.

    ``object_frame_source()``: the goal object's frame now;
    ``object_frames_source()``: every object's frames now (None for one
    object); ``path_source(index)``: demonstration ``index``'s file."""

    def __init__(self, on_demonstration, object_frame_source, object_frames_source=lambda: None,
                 path_source=lambda index: None) -> None:
        self.on_demonstration = on_demonstration
        self.object_frame_source = object_frame_source
        self.object_frames_source = object_frames_source
        self.path_source = path_source
        self._open: dict | None = None
        self.finished: list[LiveDemonstration] = []

    def __call__(self, state, event=None) -> None:
        if event is None:
            if self._open is not None:
                self._append(state)
            return
        name = event.get("event")
        if name == "start":
            self._open = {"index": int(event["demo_index"]), "type": str(event["demo_type"]), "t": [], "object": [],
                          "base": [], "keyframes": [], "segments": [], "segment_on": None}
            self._append(state)
        elif self._open is None:
            return
        elif name == "keyframe":
            self._open["keyframes"].append(int(event["sample_index"]))
        elif name == "segment_on":
            self._open["segment_on"] = int(event["sample_index"])
        elif name == "segment_off" and self._open["segment_on"] is not None:
            self._open["segments"].append((self._open["segment_on"], int(event["sample_index"])))
            self._open["segment_on"] = None
        elif name == "end":
            self._finish(state)
        elif name in ("discard", "interrupted"):
            self._open = None

    def _append(self, state) -> None:
        self._open["t"].append(float(state.t))
        self._open["object"].append(state.tool_pose_object)
        self._open["base"].append(state.tool_pose_base[:3])

    def _finish(self, state) -> None:
        demo, self._open = self._open, None
        times = np.asarray(demo["t"]) - demo["t"][0]
        demonstration = demonstration_from_marks(f"demonstration {demo['index']}", demo["type"], times,
                                                 np.asarray(demo["object"], dtype=float), demo["keyframes"],
                                                 demo["segments"])
        live = LiveDemonstration(
            index=demo["index"], demo_type=demo["type"], demonstration=demonstration,
            path_base=np.asarray(demo["base"], dtype=float), grams_in_spoon=float(state.grams_in_spoon),
            grams_in_cup=float(state.grams_in_cup), object_frame=self.object_frame_source(),
            duration=float(times[-1]), object_frames=self.object_frames_source(),
            path=self.path_source(demo["index"]),
        )
        self.finished.append(live)
        self.on_demonstration(live)
