"""Blueprint of the teaching recording (``teach.rrd``, entities in
:mod:`.teaching_recording`): the scene in 3D beside the teacher's force,
the beans, the joints, the demonstration state and the event log, on
``sim_time``. Collision meshes are left out (they z-fight with the visuals).
"""

from __future__ import annotations

import rerun.blueprint as rrb


def teaching_blueprint(robot_name: str | None = None, follow_live: bool = False) -> rrb.Blueprint:
    """The ``teach.rbl`` blueprint. ``robot_name`` is the URDF's robot name
    (``RobotModel.name``), whose ``collision_geometries`` are hidden.
    ``follow_live``: the time panel follows the newest data (a live stream,
    also after the tab reloads) instead of starting at its beginning."""
    hidden = [f"- /{robot_name}/collision_geometries/**"] if robot_name else []
    scene = rrb.Spatial3DView(
        name="Teaching scene",
        origin="/",
        contents=["+ /**", *hidden, "- /plots/**", "- /events", "- /demo/**"],
        eye_controls=rrb.EyeControls3D(position=[1.6, -1.2, 1.0], look_target=[0.55, 0.0, 0.2], eye_up=[0, 0, 1]),
    )
    side = rrb.Vertical(
        rrb.TimeSeriesView(name="Teacher's hand force (N)", origin="/plots/hand_force"),
        rrb.TimeSeriesView(name="Beans (g)", origin="/plots/beans"),
        rrb.TimeSeriesView(name="Joint positions (rad)", origin="/plots/joints"),
        rrb.StateTimelineView(name="Demonstration state", origin="/demo"),
        rrb.TextLogView(name="Demonstration events", origin="/events"),
        row_shares=[2, 2, 2, 1, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(scene, side, column_shares=[3, 2]),
        rrb.TimePanel(timeline="sim_time", play_state="following" if follow_live else None),
        collapse_panels=True,
    )
