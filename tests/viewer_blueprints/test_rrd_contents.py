"""Reading recordings back (viewer_blueprints/rrd_contents.py): rows per
entity per timeline including rows logged at the same time, values in time
order, blueprint views, clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb

from viewer_blueprints.recording_files import finish, new_recording, partial_path
from viewer_blueprints.rrd_contents import STATIC, blueprint_timeline, blueprint_views, column_values, entity_rows


@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "r.rrd"
    rec = new_recording("learn")
    rec.save(str(partial_path(path)))
    rec.log("/static", rr.Points3D([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]), static=True)
    t = np.array([0.2, 0.1, 0.3, 0.1])  # out of order, with a repeated time
    rec.send_columns("/series", indexes=[rr.TimeColumn("time", duration=t)],
                     columns=rr.Scalars.columns(scalars=[2, 1, 3, 4]))
    rec.send_columns("/steps", indexes=[rr.TimeColumn("iteration", sequence=[0, 1, 2])],
                     columns=rr.TextLog.columns(text=["a", "b", "c"]))
    finish(rec, partial_path(path), path)
    return path


def test_rows_per_timeline_keep_rows_at_equal_times(recording):
    assert entity_rows(recording, "time") == {"/series": 4}
    assert entity_rows(recording, "iteration") == {"/steps": 3}
    assert entity_rows(recording, STATIC)["/static"] == 1
    assert set(entity_rows(recording)) >= {"/series", "/steps", "/static"}


def test_values_come_back_in_time_order(recording):
    times, values = column_values(recording, "/series", "Scalars:scalars", "time")
    np.testing.assert_allclose(times, [0.1, 0.1, 0.2, 0.3])
    assert [v[0] for v in values] == [1, 4, 2, 3]
    steps, texts = column_values(recording, "/steps", "TextLog:text", "iteration")
    assert steps.tolist() == [0, 1, 2] and texts == [["a"], ["b"], ["c"]]
    none, points = column_values(recording, "/static", "Points3D:positions")
    assert none is None and len(points[0]) == 2


def test_blueprint_views_and_errors(recording, tmp_path):
    bp = rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(name="scene", origin="/", contents=["+ /x/**", "- /y"]),
                                      rrb.TimeSeriesView(name="plot", origin="/series")),
                       rrb.TimePanel(timeline="time"))
    bp.save("klfd_learn", str(tmp_path / "r.rbl"))
    views = blueprint_views(tmp_path / "r.rbl")
    assert [(v["name"], v["kind"], v["origin"]) for v in views] == [("plot", "TimeSeries", "/series"),
                                                                    ("scene", "3D", "/")]
    assert views[1]["contents"] == ["+ /x/**", "- /y"]
    assert blueprint_timeline(tmp_path / "r.rbl") == "time"
    with pytest.raises(ValueError, match="holds no blueprint"):
        blueprint_views(recording)
