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


def test_a_scoop_and_pour_that_put_nothing_in_the_cup_says_where_the_beans_went():
    from workstation.station.replay import scoop_pour_outcome

    assert scoop_pour_outcome(3.5, 7.4, 0.0, 0.01, BEANS) == ""
    nothing = scoop_pour_outcome(0.0, 0.0, 0.0, 0.085, BEANS)
    assert nothing.startswith("nothing was scooped") and "50 mm above the highest bean" in nothing
    kept = scoop_pour_outcome(0.0, 7.4, 6.3, 0.01, BEANS)
    assert "scooped 7.4 g and still held 6.3 g" in kept and "did not pour them over the cup" in kept
    lost = scoop_pour_outcome(0.0, 7.4, 0.0, 0.01, BEANS)
    assert "scooped 7.4 g, but none landed in the cup" in lost
