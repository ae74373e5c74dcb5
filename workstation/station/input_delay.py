"""Two figures of how well the page keeps up, both measured by the station
over a sliding window (:class:`RecentFigures`):

- :class:`InputDelay`, how long the page's pointer moves take to reach the
  station: each ``move`` message a pointer event sent carries the event's
  time (``event_ms``: ``performance.timeOrigin + event.timeStamp``,
  milliseconds since the Unix epoch, the browser's clock on this machine);
  the station compares it with its own clock when the hand target has taken
  the move. The delay covers the page's event handling (held back when the
  page's thread is busy), the WebSocket and the server's queue.
- :class:`ViewLag`, how far the 3D view is behind the simulation: the page
  forwards the session time the embedded viewer shows (``view_time``
  messages, from ``workstation/view_time.js``, twice a second) and the
  station subtracts it from the session time of the newest step
  (``TeachingRecording.session_t``), in seconds. It covers everything
  between the simulation and the screen: the live recording's batching, the
  data server, the proxy, the viewer's ingestion and its time cursor.
"""

from __future__ import annotations

import collections
import math
import threading
import time

#: Seconds of figures the summary covers.
WINDOW_S = 5.0
#: Figures kept for a measurement over a longer time (about half an hour of dragging).
HISTORY = 100_000


def _finite_number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


class RecentFigures:
    """Figures received in the last :data:`WINDOW_S` seconds of ``clock``, and
    the last :data:`HISTORY` of them."""

    def __init__(self, clock=time.time) -> None:
        self.clock = clock
        self._lock = threading.Lock()
        self._recent: collections.deque = collections.deque()  # (received s, figure)
        self.history: collections.deque = collections.deque(maxlen=HISTORY)  # every figure, newest last
        self.count = 0
        self.worst = 0.0

    def add(self, figure: float, now: float | None = None) -> float:
        now = self.clock() if now is None else now
        with self._lock:
            self._recent.append((now, figure))
            while self._recent and now - self._recent[0][0] > WINDOW_S:
                self._recent.popleft()
            self.history.append(figure)
            self.count += 1
            self.worst = max(self.worst, figure)
        return figure

    def last(self, count: int) -> list[float]:
        """The last ``count`` figures (at most :data:`HISTORY` kept)."""
        with self._lock:
            return list(self.history)[-count:] if count > 0 else []

    def recent(self) -> list[float]:
        """The figures of the last :data:`WINDOW_S` seconds."""
        with self._lock:
            now = self.clock()
            return [figure for received, figure in self._recent if now - received <= WINDOW_S]


class InputDelay(RecentFigures):
    """The delays (ms) of the moves received in the last :data:`WINDOW_S` seconds."""

    @property
    def worst_ms(self) -> float:
        return self.worst

    def record(self, event_ms) -> float | None:
        """Note one move sent at ``event_ms``; returns its delay (ms), None
        when the message carried no usable time."""
        if not _finite_number(event_ms):
            return None
        now = self.clock()
        return self.add(max(0.0, 1000.0 * now - float(event_ms)), now)

    def summary(self) -> dict:
        """``last_ms``, ``max_ms`` (over the window) and ``moves`` in it, for the page; None values without moves."""
        recent = self.recent()
        return {"last_ms": round(recent[-1], 1) if recent else None,
                "max_ms": round(max(recent), 1) if recent else None, "moves": len(recent)}


class ViewLag(RecentFigures):
    """How far (s) the 3D view was behind the simulation in the last :data:`WINDOW_S` seconds."""

    def record(self, view_time_s, session_time_s: float) -> float | None:
        """Note that the view showed session time ``view_time_s`` when the
        simulation was at ``session_time_s``; returns the lag (s), None when
        ``view_time_s`` is no usable time."""
        if not _finite_number(view_time_s) or not _finite_number(session_time_s):
            return None
        return self.add(max(0.0, float(session_time_s) - float(view_time_s)))

    def summary(self) -> dict:
        """``last_s``, ``max_s`` (over the window) and ``reports`` in it, for the page; None values without any."""
        recent = self.recent()
        return {"last_s": round(recent[-1], 2) if recent else None,
                "max_s": round(max(recent), 2) if recent else None, "reports": len(recent)}
