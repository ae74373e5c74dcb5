"""What the station says of a scoop replay that moved no bean: whether the
tool reached the beans at all."""

import numpy as np

from workstation.station.replay import scoop_outcome

BEANS = np.array([[0.74, 0.0, 0.02], [0.75, 0.01, 0.035], [0.73, -0.01, 0.01]])


def test_a_scoop_that_moved_no_bean_says_whether_it_reached_them():
    assert scoop_outcome(1.4, 0.0, BEANS) == ""
    above = scoop_outcome(0.0, 0.085, BEANS)
    assert "no bean was reached" in above and "50 mm above the highest bean" in above
    among = scoop_outcome(0.0, 0.015, BEANS)
    assert "20 mm below the highest bean" in among and "no bean stayed in the spoon" in among
    assert "ran to its end" in above and "ran to its end" in among
    assert "no beans" in scoop_outcome(0.0, 0.015, np.zeros((0, 3)))
