"""Demonstrations and reproductions as trajectories: in 3D and over time.

One trajectory (times (n,) seconds, states (n, d)) becomes, in columns:

- a static 3D strip (``LineStrips3D``) of its position (first three state
  coordinates; 2D letters embedded at z = 0), so it shows on every timeline;
- a point moving along it on the ``time`` timeline (``Points3D`` columns);
- one ``Scalars`` column per state dimension under ``P/state/DIM/NAME`` on
  the ``time`` timeline, so a plot of one dimension shows every
  demonstration and both reproductions together.

Times are shifted to start at 0 (seconds from the start of each
demonstration): demonstrations recorded minutes apart then overlay.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from viewer_blueprints.display_geometry import embed_3d
from viewer_blueprints.learning_layout import LearningPaths, demo_color


def log_trajectory(rec: rr.RecordingStream, paths: LearningPaths, group: str, name: str, t: np.ndarray, x: np.ndarray,
                   color, dimensions: list[str], radius: float, label: str | None = None) -> None:
    """Log one trajectory.

    Parameters
    ----------
    group : str
        ``"demos"`` (entities ``P/demos/path/NAME`` and ``P/demos/tool/NAME``)
        or ``"reproduction"`` (``P/reproduction/NAME/path`` and ``.../tool``).
    name : str
        ``demo_I``, ``klfd`` or ``gmm_gmr``; also the series name under
        ``P/state/DIM/``.
    t : ndarray, shape (n,)
        Seconds.
    x : ndarray, shape (n, d)
    color : RGB (3,)
    dimensions : list of str, length d
        Names of the state dimensions (``P/state/<name>/...``).
    radius : float
        Line radius in state units (the moving point is three times larger).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    t = t - t[0]
    points = embed_3d(x)
    if group == "demos":
        path_entity, tool_entity = paths("demos", "path", name), paths("demos", "tool", name)
    else:
        path_entity, tool_entity = paths("reproduction", name, "path"), paths("reproduction", name, "tool")
    rec.log(path_entity,
            rr.LineStrips3D([points], colors=[color], radii=[radius], labels=[label or name], show_labels=False),
            static=True)
    rec.log(tool_entity, rr.Points3D.from_fields(colors=[color], radii=[3 * radius]), static=True)
    index = [rr.TimeColumn("time", duration=t)]
    rec.send_columns(tool_entity, indexes=index, columns=rr.Points3D.columns(positions=points))
    for k, dim in enumerate(dimensions):
        entity = paths("state", dim, name)
        rec.log(entity, rr.SeriesLines(colors=[color], names=[label or name]), static=True)
        rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=x[:, k]))


def log_demonstrations(rec: rr.RecordingStream, paths: LearningPaths, demonstrations, dimensions: list[str],
                       radius: float) -> None:
    """Every demonstration (``klfd.Demonstration``, as used for learning) as
    a trajectory, plus its marked keyframes (KD and HD samples the teacher
    marked) as static points ``P/demos/marked/demo_I``."""
    for i, demo in enumerate(demonstrations):
        name = LearningPaths.demo(i)
        color = demo_color(i)
        log_trajectory(rec, paths, "demos", name, demo.t, demo.x, color, dimensions, radius,
                       label=f"demo {i} ({demo.kind})")
        marked = demo.keyframe_indices
        if marked.size:
            rec.log(paths("demos", "marked", name),
                    rr.Points3D(embed_3d(demo.x[marked]), colors=[color], radii=[4 * radius]), static=True)
