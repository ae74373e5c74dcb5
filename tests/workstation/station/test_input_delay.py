"""The station's measures of how long the page's moves take to arrive and
how far the 3D view is behind the simulation."""

import math

from workstation.station.input_delay import WINDOW_S, InputDelay, ViewLag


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


def test_view_lag_is_the_simulation_time_minus_the_view_time_over_a_window():
    now = [50.0]
    lag = ViewLag(clock=lambda: now[0])
    assert lag.summary() == {"last_s": None, "max_s": None, "reports": 0}
    assert lag.record(10.0, 12.5) == 2.5
    now[0] += 1.0
    assert lag.record(11.0, 11.2) is not None and abs(lag.last(1)[0] - 0.2) < 1e-12
    assert lag.record(12.0, 11.0) == 0.0  # a view ahead of the step the station saw last: no lag
    for bad in (None, "3", math.nan, -math.inf, False):
        assert lag.record(bad, 12.0) is None
    assert lag.summary() == {"last_s": 0.0, "max_s": 2.5, "reports": 3}
    now[0] += WINDOW_S + 0.5
    assert lag.record(20.0, 21.0) == 1.0
    assert lag.summary() == {"last_s": 1.0, "max_s": 1.0, "reports": 1} and lag.count == 4 and lag.worst == 2.5
