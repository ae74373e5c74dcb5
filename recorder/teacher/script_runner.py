"""Run a ``TeacherScript`` directly against a ``TeachingWorld`` (no daemon):
for tests, tuning and benchmarks.

Semantics, the same a daemon streaming the script should follow: at every
physics step the hand pulls towards the latest action whose time has come
(zero-order hold, the world estimates the target's velocity itself);
an action's events happen when its time comes, before that step
(``release`` calls ``world.release_block()``; the others are only recorded).
After the script the hand keeps holding its last target for ``tail`` s.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from recorder.teacher.virtual_teacher import TeacherScript
from recorder.world.world import TeachingWorld
from recorder.world.world_state import WorldState


@dataclass(frozen=True)
class ScriptRun:
    """What happened. Sampled every ``record_every`` steps: ``t (m,)`` s,
    ``q (m, 7)``, ``tool_pose_base``/``tool_pose_object (m, 7)``,
    ``hand_target (m, 7)``, ``beans_in_spoon``/``beans_in_cup (m,)``.
    ``events``: ``(world time, name)`` as they happened. ``final``: the
    state after the tail. ``steps``: physics steps (``simulated_seconds``),
    ``wall_seconds`` the time they took, including the state recording."""

    t: np.ndarray
    q: np.ndarray
    tool_pose_base: np.ndarray
    tool_pose_object: np.ndarray
    hand_target: np.ndarray
    beans_in_spoon: np.ndarray
    beans_in_cup: np.ndarray
    events: list[tuple[float, str]]
    final: WorldState
    steps: int
    simulated_seconds: float
    wall_seconds: float

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.simulated_seconds / max(self.wall_seconds, 1e-12)


def run_script(world: TeachingWorld, script: TeacherScript, record_every: int = 4, tail: float = 0.3,
               on_event=None) -> ScriptRun:
    """Play ``script`` from the world's current time (usually 0, after reset).

    record_every: steps between recorded states (each costs a bean count).
    on_event(name, world): optional callback after the world acted on an
    event. Returns a ``ScriptRun``."""
    times = script.t.tolist()
    targets = [(tuple(p), tuple(q)) for p, q in zip(script.position.tolist(), script.quaternion.tolist())]
    pending: dict[int, list[str]] = {}
    sample_index = {t: k for k, t in enumerate(times)}
    for t, name in script.events:
        pending.setdefault(sample_index[t], []).append(name)
    t0 = world.time
    dt = world.time_step
    n_steps = int(math.ceil((script.duration + tail) / dt - 1e-9))
    record: list[WorldState] = []
    events: list[tuple[float, str]] = []
    k = -1
    n = len(times)
    started = time.perf_counter()
    for step in range(n_steps):
        now = world.time - t0 + 1e-9
        while k + 1 < n and times[k + 1] <= now:
            k += 1
            for name in pending.get(k, ()):
                if name == "release":
                    world.release_block()
                events.append((world.time, name))
                if on_event is not None:
                    on_event(name, world)
        world.step(hand_target=targets[max(k, 0)])
        if step % record_every == 0:
            record.append(world.state())
    wall = time.perf_counter() - started
    final = world.state()
    record.append(final)

    def col(name):
        return np.array([getattr(s, name) for s in record])

    return ScriptRun(
        t=col("t"), q=col("q"), tool_pose_base=col("tool_pose_base"), tool_pose_object=col("tool_pose_object"),
        hand_target=np.array([s.hand_target if s.hand_target is not None else np.full(7, np.nan) for s in record]),
        beans_in_spoon=col("beans_in_spoon"), beans_in_cup=col("beans_in_cup"), events=events, final=final,
        steps=n_steps, simulated_seconds=n_steps * dt, wall_seconds=wall,
    )
