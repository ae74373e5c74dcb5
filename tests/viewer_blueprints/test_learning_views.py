"""Blueprints of the learning recording (viewer_blueprints/learning_views.py),
saved as .rbl files and read back: each holds the intended views, selects
its stage's timeline, hides collision meshes and carries the recording's
application id."""

from __future__ import annotations

import pytest

from viewer_blueprints.learning_layout import dimension_names
from viewer_blueprints.learning_views import VIEW_TIMELINES, learning_blueprints
from viewer_blueprints.recording_files import application_id, blueprint_path, save_blueprints
from viewer_blueprints.rrd_contents import blueprint_timeline, blueprint_views

DIMS = dimension_names(7, 3)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    rrd = tmp_path_factory.mktemp("bp") / "learn.rrd"
    default, views = learning_blueprints("learn", DIMS, robot_name="lbr_iiwa")
    paths = save_blueprints(rrd, application_id("learn"), default, views)
    return rrd, paths


def _by_name(path):
    return {view["name"]: view for view in blueprint_views(path)}


def test_one_blueprint_file_per_view_plus_the_default(saved):
    rrd, paths = saved
    assert [p.name for p in paths] == ["learn.rbl"] + [f"learn.{v}.rbl" for v in VIEW_TIMELINES]
    assert all(p.is_file() and p.stat().st_size > 0 for p in paths)
    assert not list(rrd.parent.glob("*.part"))


@pytest.mark.parametrize("view", list(VIEW_TIMELINES))
def test_each_view_selects_its_stage_timeline_and_matches_the_application(saved, view):
    rrd, _ = saved
    path = blueprint_path(rrd, view)
    assert blueprint_timeline(path) == VIEW_TIMELINES[view]
    assert {v["application_id"] for v in blueprint_views(path)} == {application_id("learn")}


def test_overview_shows_demonstrations_every_dimension_and_the_log(saved):
    views = _by_name(blueprint_path(saved[0], "overview"))
    assert views["Demonstrations"]["kind"] == "3D"
    contents = views["Demonstrations"]["contents"]
    assert "+ /learn/demos/**" in contents and "- /lbr_iiwa/collision_geometries/**" in contents
    assert "+ /lbr_iiwa/**" in contents
    for dim in DIMS:
        assert views[f"{dim} over time"]["kind"] == "TimeSeries"
        assert views[f"{dim} over time"]["origin"] == f"/learn/state/{dim}"
    assert views["Parameters and decisions"]["kind"] == "TextLog"
    assert views["Parameters and decisions"]["origin"] == "/learn/log"


def test_conversion_alignment_clusters_reproduction_views(saved):
    rrd = saved[0]
    conversion = _by_name(blueprint_path(rrd, "conversion"))
    assert conversion["Largest weighted error per iteration"]["origin"] == "/learn/conversion/error"
    assert "+ /learn/conversion/keyframes/**" in conversion["Conversion: keyframes and spline"]["contents"]
    alignment = _by_name(blueprint_path(rrd, "alignment"))
    assert alignment["Alignment: pool, newcomer, links, average"]["kind"] == "3D"
    assert alignment["Alignment steps"]["origin"] == "/learn/alignment/log"
    assert alignment["Pairwise DTW costs"]["kind"] == "Tensor"
    clusters = _by_name(blueprint_path(rrd, "clusters"))
    assert "+ /learn/clusters/**" in clusters["Clusters: means, covariances, orientations"]["contents"]
    reproduction = _by_name(blueprint_path(rrd, "reproduction"))
    scene = reproduction["Reproductions beside the demonstrations"]["contents"]
    assert "+ /learn/reproduction/**" in scene and "+ /learn/demos/path/**" in scene
    assert "- /lbr_iiwa/collision_geometries/**" in scene
    assert reproduction["qw over time"]["origin"] == "/learn/state/qw"


def test_default_blueprint_holds_every_view(saved):
    rrd = saved[0]
    default = {v["name"] for v in blueprint_views(blueprint_path(rrd))}
    for view in VIEW_TIMELINES:
        assert {v["name"] for v in blueprint_views(blueprint_path(rrd, view))} <= default
    assert blueprint_timeline(blueprint_path(rrd)) == "time"


def test_letters_blueprints_use_the_letter_prefix_and_no_robot(tmp_path):
    default, views = learning_blueprints("letters/B", dimension_names(2), robot_name=None)
    path = save_blueprints(tmp_path / "letters.rrd", application_id("letters"), default, views)[0]
    found = _by_name(path)
    assert found["u over time"]["origin"] == "/letters/B/state/u"
    assert not any("collision" in c for v in found.values() for c in v["contents"])
    assert {v["application_id"] for v in found.values()} == {"klfd_letters"}
