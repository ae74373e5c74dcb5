"""What the teaching station adds to the live teaching recording: each
demonstration's tool path and the relearned skill's reproductions, in 3D
beside the arm (base frame, metres), logged static so they stay in view
whatever the time cursor.

Entities: ``/world/demonstrations/NNN`` (``LineStrips3D``, grey-blue, one
per demonstration), ``/world/reproduction/klfd`` (orange, the SPD's
reproduction, §4.3) and ``/world/reproduction/gmm_gmr`` (green, the
baseline), replaced at every relearning; ``/world/replay`` the tool path of
the last replay on the arm. ``/demo/state`` starts at "idle" when the
station opens, so the demonstration state panel shows the station's state
before the first demonstration instead of an empty placeholder.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

DEMONSTRATION_COLOUR = [120, 140, 200]
KLFD_COLOUR = [255, 140, 0]
GMM_GMR_COLOUR = [40, 180, 90]


def log_idle_state(rec: rr.RecordingStream, t: float) -> None:
    """The demonstration state "idle" from session time ``t`` (s) on (the station logs it at 0)."""
    rec.send_columns("/demo/state", indexes=[rr.TimeColumn("sim_time", duration=[float(t)])],
                     columns=rr.StateChange.columns(state=["idle"]))


def log_demonstration_path(rec: rr.RecordingStream, index: int, positions) -> None:
    """Demonstration ``index``'s tool positions (n, 3), base frame."""
    rec.log(f"/world/demonstrations/{index:03d}",
            rr.LineStrips3D([np.asarray(positions, dtype=np.float32)], colors=[DEMONSTRATION_COLOUR], radii=[0.002]),
            static=True)


def log_reproduction(rec: rr.RecordingStream, method: str, positions) -> None:
    """A learned skill's reproduction (m, 3), base frame; ``method`` is
    "klfd" or "gmm_gmr". ``positions`` None clears it."""
    entity = f"/world/reproduction/{method}"
    if positions is None:
        rec.log(entity, rr.Clear(recursive=False), static=True)
        return
    colour = KLFD_COLOUR if method == "klfd" else GMM_GMR_COLOUR
    rec.log(entity, rr.LineStrips3D([np.asarray(positions, dtype=np.float32)], colors=[colour], radii=[0.004]),
            static=True)


def log_goal_object(rec: rr.RecordingStream, boxes) -> None:
    """The goal object (bowl, cup or target area) as boxes: a list of
    (centre (3,), half sizes (3,), quaternion (4,) x-y-z-w, RGBA (4,) 0-1),
    base frame (``TeachingWorld.goal_object_boxes``); logged again after a
    world reset moves it."""
    if not boxes:
        rec.log("/world/goal_object", rr.Clear(recursive=False), static=True)
        return
    centres, halves, quaternions, colours = (np.array([box[k] for box in boxes], dtype=np.float32) for k in range(4))
    rec.log("/world/goal_object", rr.Boxes3D(centers=centres, half_sizes=halves, quaternions=quaternions,
                                             colors=(255 * colours).astype(np.uint8), fill_mode="solid"), static=True)
