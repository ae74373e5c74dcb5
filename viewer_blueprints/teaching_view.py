"""Blueprint of the teaching recording (``teach.rrd``, entities in
:mod:`.teaching_recording`): the scene in 3D beside the teacher's force,
the beans, the joints, the demonstration state and the event log, on
``sim_time``. Collision meshes are left out (they z-fight with the visuals).
"""

from __future__ import annotations

import rerun.blueprint as rrb

#: Seconds of the past the live blueprint's plots show (up to the time cursor): a plot of the whole session
#: would draw ever more points each frame, and the live view's frames would grow slower as the session goes on.
LIVE_PLOT_WINDOW_S = 20.0


def teaching_blueprint(robot_name: str | None = None, follow_live: bool = False) -> rrb.Blueprint:
    """The ``teach.rbl`` blueprint. ``robot_name`` is the URDF's robot name
    (``RobotModel.name``), whose ``collision_geometries`` are hidden.
    ``follow_live``: the time panel follows the newest data (a live stream,
    also after the tab reloads) instead of starting at its beginning, and
    the plots show the last :data:`LIVE_PLOT_WINDOW_S` seconds."""
    window = None
    if follow_live:
        window = rrb.VisibleTimeRange("sim_time",
                                      start=rrb.TimeRangeBoundary.cursor_relative(seconds=-LIVE_PLOT_WINDOW_S),
                                      end=rrb.TimeRangeBoundary.cursor_relative())
    hidden = [f"- /{robot_name}/collision_geometries/**"] if robot_name else []
    scene = rrb.Spatial3DView(
        name="Teaching scene",
        origin="/",
        contents=["+ /**", *hidden, "- /plots/**", "- /events", "- /demo/**"],
        eye_controls=rrb.EyeControls3D(position=[1.6, -1.2, 1.0], look_target=[0.55, 0.0, 0.2], eye_up=[0, 0, 1]),
    )
    side = rrb.Vertical(
        rrb.TimeSeriesView(name="Teacher's hand force (N)", time_ranges=window, origin="/plots/hand_force"),
        rrb.TimeSeriesView(name="Beans (g)", time_ranges=window, origin="/plots/beans"),
        rrb.TimeSeriesView(name="Joint positions (rad)", time_ranges=window, origin="/plots/joints"),
        rrb.StateTimelineView(name="Demonstration state", origin="/demo"),
        rrb.TextLogView(name="Demonstration events", origin="/events"),
        row_shares=[2, 2, 2, 1, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(scene, side, column_shares=[3, 2]),
        rrb.TimePanel(timeline="sim_time", play_state="following" if follow_live else None),
        collapse_panels=True,
    )
