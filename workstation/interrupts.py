"""Ctrl-C always stops ``klfd run``: the chain's own SIGINT handler.

Python turns SIGINT into ``KeyboardInterrupt`` wherever the main thread is
when the signal is handled, and three places lose it:

1. a process started with SIGINT ignored (a background job of a
   non-interactive shell, some CI runners) never gets the default handler,
   so Ctrl-C or ``kill -INT`` does nothing;
2. an exception raised inside a finaliser (``__del__``, run whenever the
   garbage collector frees a reference cycle, e.g. a Rerun
   ``RecordingStream`` of a finished stage) is printed as "Exception
   ignored" and dropped; the stage then runs on and returns 0;
3. code that catches ``KeyboardInterrupt`` (or ``BaseException``) and
   carries on.

:class:`ChainInterrupts` installs a handler for the chain's duration
(whatever the inherited disposition) that records every interrupt, raises
``KeyboardInterrupt`` as usual, but inside a finaliser delivers the signal
again a moment later instead (once the finaliser has returned, it raises
where it is not dropped). The chain asks :meth:`ChainInterrupts.check`
after every stage, so even a swallowed interrupt stops it at the next stage
boundary and the stage is not recorded as done.
"""

from __future__ import annotations

import signal
import threading
import time

REDELIVERY_SECONDS = 0.05
"""Period at which an interrupt that arrived inside a finaliser is delivered again until it raises."""


def _inside_finaliser(frame) -> bool:
    while frame is not None:
        if frame.f_code.co_name == "__del__":
            return True
        frame = frame.f_back
    return False


class ChainInterrupts:
    """``with ChainInterrupts() as interrupts: ... interrupts.check()``.

    Outside the main thread (where signal handlers cannot be set) it only
    offers :meth:`check`, which then never raises.
    """

    def __init__(self) -> None:
        self.received = threading.Event()
        self._raised = False
        self._previous = None
        self._installed = False
        self._lock = threading.RLock()
        self._redelivery: threading.Thread | None = None

    def __enter__(self) -> "ChainInterrupts":
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
            self._installed = True
        return self

    def __exit__(self, *exc) -> None:
        with self._lock:
            if self._installed:
                signal.signal(signal.SIGINT, self._previous)
                self._installed = False

    def _handle(self, signum, frame) -> None:
        with self._lock:
            self.received.set()
            if _inside_finaliser(frame):
                if self._redelivery is None or not self._redelivery.is_alive():
                    self._redelivery = threading.Thread(target=self._deliver_again, daemon=True,
                                                        name="klfd-interrupt-redelivery")
                    self._redelivery.start()
                return
            self._raised = True
        raise KeyboardInterrupt

    def _deliver_again(self) -> None:
        """Send SIGINT to the main thread itself (a signal the kernel hands to
        another thread would not wake it from a blocking call) every
        ``REDELIVERY_SECONDS`` until it raises: one that lands just before a
        blocking call starts is only handled when the call returns."""
        while True:
            time.sleep(REDELIVERY_SECONDS)
            with self._lock:
                if not self._installed or self._raised:
                    return
                signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if an interrupt arrived (even one
        that something swallowed)."""
        if self.received.is_set():
            raise KeyboardInterrupt
