"""The hand driver's real-time factor around a pause (a replay or a reset
holds the world): no stale figure while paused, and the pause itself is not
counted as the simulation falling behind afterwards."""

import time
from types import SimpleNamespace

import numpy as np

from workstation.station.hand_driver import HandDriver
from workstation.station.hand_target import HandTarget

TIME_STEP = 1.0 / 240.0


class TwiceRealTimeDaemon:
    """Answers each hand request of a chunk in half the chunk's wall time."""

    closed = False
    world = SimpleNamespace(time_step=TIME_STEP)

    def handle(self, request):
        time.sleep(1.0 / 60.0)
        return {"ok": True, "steps": 8}  # 8 steps of 1/240 s: the 1/30 s chunk


def test_no_factor_while_paused_and_the_pause_is_not_counted_after_it():
    target = HandTarget(np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0]))
    driver = HandDriver(TwiceRealTimeDaemon(), target).start()
    try:
        time.sleep(1.0)
        running = driver.speed()
        assert running["realtime_factor"] > 1.0 and not running["behind"] and not running["paused"], running
        with driver.paused():
            time.sleep(1.5)
            paused = driver.speed()
        assert paused == {"realtime_factor": None, "behind": False, "paused": True}
        time.sleep(0.5)
        after = driver.speed()
        assert after["realtime_factor"] is not None and after["realtime_factor"] > 1.0 and not after["behind"], after
    finally:
        driver.stop()
