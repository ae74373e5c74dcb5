"""Trajectory → keyframe conversion step by step (§4.1) on the ``iteration``
timeline.

For each demonstration, at iteration k (0 = the initial keyframes: segment
end points and marked keyframes; k = one more keyframe each):

- ``P/conversion/keyframes/demo_I``: the keyframes chosen so far (Points3D);
- ``P/conversion/error/demo_I``: the largest weighted reproduction error
  (``ConversionTrace.max_errors``); ``P/conversion/error/threshold`` the
  threshold it must fall under;
- ``P/conversion/reproduction/demo_I``: the quintic reproduction through
  those keyframes (``klfd.conversion.reproduce_through``).

Display budget (a choice, visible as parameters): the reproduction is
regenerated at most ``max_reproductions`` times per demonstration, at evenly
spaced iterations including the first and the last (the viewer keeps showing
the latest one in between), and each strip keeps at most
``max_path_points`` samples. Keyframes and errors are logged at every
iteration.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from viewer_blueprints.display_geometry import embed_3d
from viewer_blueprints.learning_layout import LearningPaths, demo_color

DEFAULT_MAX_REPRODUCTIONS = 40
DEFAULT_MAX_PATH_POINTS = 400


def shown_iterations(n_iterations: int, max_reproductions: int) -> np.ndarray:
    """Iterations 0..n_iterations at which the reproduction is regenerated:
    all of them if few enough, else ``max_reproductions`` evenly spaced ones
    including both ends. Shape (m,), int, increasing."""
    if max_reproductions < 2:
        raise ValueError(f"max_reproductions: expected at least 2, got {max_reproductions}")
    if n_iterations + 1 <= max_reproductions:
        return np.arange(n_iterations + 1)
    return np.unique(np.round(np.linspace(0, n_iterations, max_reproductions)).astype(int))


def thin_path(points: np.ndarray, max_points: int) -> np.ndarray:
    """Every k-th row of ``points`` (n, 3), keeping the last, so at most
    ``max_points`` remain."""
    n = points.shape[0]
    if n <= max_points:
        return points
    stride = int(np.ceil((n - 1) / (max_points - 1)))
    keep = np.unique(np.append(np.arange(0, n, stride), n - 1))
    return points[keep]


def log_conversion(rec: rr.RecordingStream, paths: LearningPaths, demonstrations, traces, config, radius: float,
                   max_reproductions: int = DEFAULT_MAX_REPRODUCTIONS,
                   max_path_points: int = DEFAULT_MAX_PATH_POINTS) -> dict:
    """Log every demonstration's conversion trace.

    Parameters
    ----------
    demonstrations : list of klfd.Demonstration, as used for learning
    traces : list of klfd.conversion.ConversionTrace, one per demonstration
    config : klfd.LearningConfig (its ``cutoff_hz`` and ``quaternion_start``, as the conversion used them)

    Returns
    -------
    dict with per-demonstration ``iterations`` and ``reproductions`` counts.
    """
    from klfd.conversion import conversion_derivatives, reproduce_through

    counts = {"iterations": [], "reproductions": []}
    last_iteration = 0
    threshold = None
    for i, (demo, trace) in enumerate(zip(demonstrations, traces)):
        name = LearningPaths.demo(i)
        color = demo_color(i)
        n_iter = int(trace.n_iterations)
        last_iteration = max(last_iteration, n_iter)
        threshold = float(trace.threshold)
        steps = np.arange(n_iter + 1)
        keyframe_sets = [trace.indices_at(k) for k in steps]
        positions = embed_3d(np.concatenate([demo.x[index] for index in keyframe_sets]))
        lengths = [len(index) for index in keyframe_sets]
        iteration = [rr.TimeColumn("iteration", sequence=steps)]
        rec.log(paths("conversion", "keyframes", name), rr.Points3D.from_fields(colors=[color], radii=[3 * radius]),
                static=True)
        rec.send_columns(paths("conversion", "keyframes", name), indexes=iteration,
                         columns=rr.Points3D.columns(positions=positions).partition(lengths))
        rec.log(paths("conversion", "error", name), rr.SeriesLines(colors=[color], names=[f"demo {i}"]), static=True)
        rec.send_columns(paths("conversion", "error", name), indexes=iteration,
                         columns=rr.Scalars.columns(scalars=np.asarray(trace.max_errors, dtype=float)[: n_iter + 1]))

        shown = shown_iterations(n_iter, max_reproductions)
        velocity, acceleration = conversion_derivatives(demo, config.cutoff_hz, config.quaternion_start)
        strips = []
        for k in shown:
            reproduction = reproduce_through(demo, keyframe_sets[k], velocity, acceleration)
            strips.append(thin_path(embed_3d(reproduction.x), max_path_points))
        rec.log(paths("conversion", "reproduction", name), rr.LineStrips3D.from_fields(colors=[color], radii=[radius]),
                static=True)
        rec.send_columns(paths("conversion", "reproduction", name),
                         indexes=[rr.TimeColumn("iteration", sequence=shown)],
                         columns=rr.LineStrips3D.columns(strips=strips))
        counts["iterations"].append(n_iter)
        counts["reproductions"].append(len(shown))
    if threshold is not None:
        entity = paths("conversion", "error", "threshold")
        rec.log(entity, rr.SeriesLines(colors=[[200, 200, 200]], names=["threshold"]), static=True)
        rec.send_columns(entity, indexes=[rr.TimeColumn("iteration", sequence=[0, max(last_iteration, 1)])],
                         columns=rr.Scalars.columns(scalars=[threshold, threshold]))
    return counts
