"""Streams the page's hand target to the daemon at real-time pace, through
the daemon's own ``hand`` request (the API ``klfd demo hand`` uses), and
measures whether the simulation keeps up with the wall clock.

Every ``chunk_s`` (1/30 s) the driver sends one ``hand`` request whose single
waypoint is the current target: the daemon interpolates from its previous
target over the chunk and steps the physics at real-time pace. Between
moves the target stays put, so the hand holds the arm where it is.

Real-time factor (RTF) = simulated seconds advanced / wall seconds elapsed
over the last ``window_s`` (2 s), counting the time between requests too.
At real-time pace it is at most about 1; below :data:`BEHIND_RTF` the
simulation is falling behind the wall clock, and the page says so (time is
never stretched silently: the recorded times are the simulated ones).
While the driver is paused (a replay or a reset has the world) there is no
factor to give (None, not behind), and the window starts afresh when it
resumes, so neither a stale figure nor the pause itself is shown as speed.
"""

from __future__ import annotations

import collections
import json
import threading
import time
from contextlib import contextmanager

from recorder.daemon.protocol import parse_request

#: Below this real-time factor the page reports that the simulation falls behind.
BEHIND_RTF = 0.9


class HandDriver:
    """Background thread feeding ``target`` (a :class:`~.hand_target.HandTarget`)
    to ``daemon`` (``recorder.daemon.TeachingDaemon``)."""

    def __init__(self, daemon, target, chunk_s: float = 1.0 / 30.0, window_s: float = 2.0) -> None:
        self.daemon = daemon
        self.target = target
        self.chunk_s = float(chunk_s)
        self.window_s = float(window_s)
        self._samples: collections.deque = collections.deque()  # (wall time, simulated seconds advanced)
        self._samples_lock = threading.Lock()
        self._running = threading.Event()
        self._running.set()
        self._idle = threading.Event()
        self._stop = threading.Event()
        self.last_error: str | None = None
        self._thread = threading.Thread(target=self._loop, name="klfd-station-hand", daemon=True)

    def start(self) -> HandDriver:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._running.set()
        self._thread.join(timeout=5)

    @contextmanager
    def paused(self):
        """No hand request runs inside this block (world resets, replays)."""
        self._running.clear()
        self._idle.wait(timeout=5)
        try:
            yield
        finally:
            with self._samples_lock:
                self._samples.clear()
            self._running.set()

    def _loop(self) -> None:
        while not self._stop.is_set():
            if not self._running.is_set():
                self._idle.set()
                self._running.wait()
                continue
            self._idle.clear()
            if not self._running.is_set():
                continue
            pose = self.target.pose().tolist()
            request = parse_request(json.dumps({"cmd": "hand", "waypoints": [[self.chunk_s, *pose]]}))
            reply = self.daemon.handle(request)
            now = time.perf_counter()
            if reply.get("ok"):
                self.last_error = None
                self._record(now, reply["steps"] * self.daemon.world.time_step)
            else:
                self.last_error = reply.get("error")
                self._record(now, 0.0)
                if self.daemon.closed:
                    break
                time.sleep(self.chunk_s)
        self._idle.set()

    def _record(self, now: float, simulated: float) -> None:
        with self._samples_lock:
            self._samples.append((now, simulated))
            while self._samples and now - self._samples[0][0] > self.window_s:
                self._samples.popleft()

    def realtime_factor(self) -> float | None:
        """Simulated / wall seconds over the last window, None before 2 requests."""
        with self._samples_lock:
            if len(self._samples) < 2:
                return None
            wall = self._samples[-1][0] - self._samples[0][0]
            simulated = sum(s for _, s in list(self._samples)[1:])
        return simulated / wall if wall > 0 else None

    def speed(self) -> dict:
        """``{"realtime_factor": float | None, "behind": bool, "paused": bool}`` for the page."""
        if not self._running.is_set():
            return {"realtime_factor": None, "behind": False, "paused": True}
        rtf = self.realtime_factor()
        return {"realtime_factor": rtf, "behind": rtf is not None and rtf < BEHIND_RTF, "paused": False}
