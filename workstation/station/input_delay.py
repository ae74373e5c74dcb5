"""How long the page's pointer moves take to reach the station: each
``move`` message a pointer event sent carries the event's time
(``event_ms``: ``performance.timeOrigin + event.timeStamp``, milliseconds
since the Unix epoch, the browser's clock on this machine); the station
compares it with its own clock when the hand target has taken the move.

The delay covers the page's event handling (held back when the 3D view's
frame work occupies the page's thread), the WebSocket and the server's queue.
"""

from __future__ import annotations

import collections
import math
import threading
import time

#: Seconds of moves the summary covers.
WINDOW_S = 5.0
#: Moves whose delays are kept for a measurement over a longer time (about half an hour of dragging).
HISTORY = 100_000


class InputDelay:
    """The delays (ms) of the moves received in the last :data:`WINDOW_S` seconds."""

    def __init__(self, clock=time.time) -> None:
        self.clock = clock
        self._lock = threading.Lock()
        self._delays: collections.deque = collections.deque()  # (received s, delay ms)
        self.history: collections.deque = collections.deque(maxlen=HISTORY)  # delay ms of every move, newest last
        self.count = 0
        self.worst_ms = 0.0

    def record(self, event_ms) -> float | None:
        """Note one move sent at ``event_ms``; returns its delay (ms), None
        when the message carried no usable time."""
        if isinstance(event_ms, bool) or not isinstance(event_ms, (int, float)) or not math.isfinite(event_ms):
            return None
        now = self.clock()
        delay = max(0.0, 1000.0 * now - float(event_ms))
        with self._lock:
            self._delays.append((now, delay))
            while self._delays and now - self._delays[0][0] > WINDOW_S:
                self._delays.popleft()
            self.history.append(delay)
            self.count += 1
            self.worst_ms = max(self.worst_ms, delay)
        return delay

    def last(self, count: int) -> list[float]:
        """The delays (ms) of the last ``count`` moves (at most :data:`HISTORY` kept)."""
        with self._lock:
            return list(self.history)[-count:] if count > 0 else []

    def summary(self) -> dict:
        """``last_ms``, ``max_ms`` (over the window) and ``moves`` in it, for the page; None values without moves."""
        with self._lock:
            now = self.clock()
            recent = [delay for received, delay in self._delays if now - received <= WINDOW_S]
            return {"last_ms": round(self._delays[-1][1], 1) if recent else None,
                    "max_ms": round(max(recent), 1) if recent else None, "moves": len(recent)}
