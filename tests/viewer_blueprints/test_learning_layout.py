"""Entity layout of the learning recording (viewer_blueprints/learning_layout.py)."""

from __future__ import annotations

import pytest

from viewer_blueprints.learning_layout import PALETTE, LearningPaths, demo_color, dimension_names


def test_dimension_names_for_robot_letters_and_others():
    assert dimension_names(7, 3) == ["px", "py", "pz", "qx", "qy", "qz", "qw"]
    assert dimension_names(2) == ["u", "v"]
    assert dimension_names(4) == ["px", "py", "pz", "x3"]
    assert dimension_names(1) == ["px"]


def test_paths_hang_under_one_prefix():
    paths = LearningPaths("letters/B/")
    assert paths.root == "/letters/B"
    assert paths("state", "u", LearningPaths.demo(3)) == "/letters/B/state/u/demo_3"
    assert paths.log == "/letters/B/log"
    with pytest.raises(ValueError, match="prefix"):
        LearningPaths("/")


def test_demo_colours_cycle():
    assert (demo_color(0) == PALETTE[0]).all() and (demo_color(len(PALETTE)) == PALETTE[0]).all()
    assert not (demo_color(1) == demo_color(0)).all()
