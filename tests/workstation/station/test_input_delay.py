"""The station's measure of how long the page's moves take to arrive."""

import math

from workstation.station.input_delay import WINDOW_S, InputDelay


def test_delays_from_the_event_time_over_a_window_and_bad_times_ignored():
    now = [1000.0]
    delay = InputDelay(clock=lambda: now[0])
    assert delay.summary() == {"last_ms": None, "max_ms": None, "moves": 0}
    assert delay.record(1000.0 * 1000.0 - 40.0) == 40.0
    now[0] += 1.0
    assert delay.record(1000.0 * now[0] - 250.0) == 250.0
    for bad in (None, "12", math.nan, math.inf, True):
        assert delay.record(bad) is None
    assert delay.summary() == {"last_ms": 250.0, "max_ms": 250.0, "moves": 2}
    now[0] += WINDOW_S + 0.5
    assert delay.record(1000.0 * now[0] - 10.0) == 10.0
    assert delay.summary() == {"last_ms": 10.0, "max_ms": 10.0, "moves": 1}
    assert delay.last(5) == [40.0, 250.0, 10.0] and delay.count == 3 and delay.worst_ms == 250.0
