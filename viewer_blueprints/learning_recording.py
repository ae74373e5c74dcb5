"""Every stage of learning one skill, logged to a recording (paper §4, §6).

:func:`log_learning` takes what ``klfd.learn_stages`` returns (and the
GMM+GMR baseline, when there is one) and logs, under one prefix ``P`` (entity
table in :mod:`.learning_layout`):

- the demonstrations as used (smoothed, object frame): 3D paths and every
  state dimension over ``time`` (:mod:`.log_trajectories`);
- the conversion of each one on ``iteration`` (:mod:`.log_conversion`);
- the alignment on ``alignment_step`` (:mod:`.log_alignment`);
- clusters, SPD means, covariance ellipsoids, orientation frames
  (:mod:`.log_clusters`);
- the KLfD (SPD) and GMM+GMR reproductions beside the demonstrations, over
  ``time`` and in 3D, and the GMM components;
- parameters and decisions as a ``TextLog`` at ``P/log``, at 0 on all three
  timelines so it reads the same whichever is selected, and the colour of
  every plotted series as a ``TextDocument`` at ``P/key``;
- optionally the robot (URDF static, replaying one demonstration's joint
  positions on ``time``) with ``P`` placed at that demonstration's object
  frame, so object-frame data sit where the robot worked.

Everything is logged as columns; a six-demonstration session takes well
under a second (``tests/viewer_blueprints/test_learning_recording.py`` measures it).

Letters (d = 2) use the same entities, embedded at z = 0, with image view
coordinates (x right, y down) at the root so letters read upright.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import rerun as rr

from viewer_blueprints.learning_layout import (
    GMM_COLOR,
    KLFD_COLOR,
    TIMELINES,
    LearningPaths,
    demo_color_name,
    dimension_names,
)
from viewer_blueprints.log_alignment import log_alignment
from viewer_blueprints.log_clusters import log_clusters, log_gmm_components
from viewer_blueprints.log_conversion import DEFAULT_MAX_REPRODUCTIONS, log_conversion
from viewer_blueprints.log_trajectories import log_demonstrations, log_trajectory
from viewer_blueprints.robot_model import RobotModel


@dataclass
class RobotContext:
    """The robot shown with a robot skill.

    Attributes
    ----------
    urdf_path : path
    t : ndarray (n,), seconds; q : ndarray (n, n_joints), radians
        A demonstration's joint positions, replayed on ``time``.
    object_frame : (position (3,), quaternion xyzw (4,)) or None
        That demonstration's object frame in the base frame.
    joint_names : list of str or None
    """

    urdf_path: object
    t: np.ndarray
    q: np.ndarray
    object_frame: tuple | None = None
    joint_names: list | None = None


def line_radius(demonstrations) -> float:
    """Line radius in state units: 0.4 % of the diagonal of the box around
    every demonstrated position (≈ 2 mm for a 0.5 m robot workspace, ≈ 1.5
    px for a 350 px letter)."""
    from viewer_blueprints.display_geometry import embed_3d

    points = np.concatenate([embed_3d(demo.x) for demo in demonstrations])
    diagonal = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    return 0.004 * diagonal if diagonal > 0 else 0.01


def log_text_rows(rec: rr.RecordingStream, entity: str, lines: list[str], level: str = "INFO") -> None:
    """Rows of text at 0 on every learning timeline (one row per line)."""
    if not lines:
        return
    n = len(lines)
    indexes = [rr.TimeColumn(name, duration=np.zeros(n)) if name == "time"
               else rr.TimeColumn(name, sequence=np.zeros(n, dtype=np.int64))
               for name in TIMELINES]
    rec.send_columns(entity, indexes=indexes, columns=rr.TextLog.columns(text=lines, level=[level] * n))


def describe(stages, gmm=None, gmm_skipped: str | None = None) -> list[str]:
    """Parameters and decisions of one learning run, one line each."""
    config = stages.config
    lines = [f"KLfD learner: {getattr(stages, 'learner', config.learner)}",
             "KLfD parameters: " + ", ".join(f"{k}={v}" for k, v in config.to_dict().items())]
    for i, (demo, sequence, trace) in enumerate(zip(stages.demonstrations, stages.keyframe_sequences,
                                                    stages.conversion_traces)):
        lines.append(f"demo {i}: {demo.kind}, {demo.n_samples} samples over {demo.duration:.2f} s, "
                     f"{len(trace.initial_indices)} initial keyframes + {trace.n_iterations} added = "
                     f"{sequence.n_keyframes} keyframes (final max error {float(trace.max_errors[-1]):.4g} "
                     f"≤ threshold {trace.threshold:g})")
    spd = stages.spd
    lines.append(f"alignment order {list(stages.alignment.order)}; average of "
                 f"{len(stages.alignment.average)} keyframes")
    lines.append(f"SPD: {spd.means.shape[0]} clusters, members {list(map(int, spd.member_counts))}, "
                 f"durations {np.round(spd.durations, 3).tolist()} s, total {float(np.sum(spd.durations)):.2f} s")
    lines.append("stage seconds: " + ", ".join(f"{k} {v:.3f}" for k, v in stages.timings.items()))
    if gmm is not None:
        lines.append(f"GMM+GMR: {len(gmm.priors)} components ({gmm!r}), reference demo {gmm.reference_index}, "
                     f"{gmm.n_iter} EM iterations, converged {gmm.converged}, log-likelihood {gmm.log_likelihood:.4g}")
    elif gmm_skipped:
        lines.append(f"GMM+GMR skipped: {gmm_skipped}")
    return lines


def log_robot(rec: rr.RecordingStream, prefix: str, robot: RobotContext) -> None:
    """The robot (URDF, static) replaying ``robot``'s joint positions on
    ``time``, and prefix ``P`` placed at its object frame (module docstring);
    needs nothing learned, so it can be logged before learning ends."""
    model = RobotModel(robot.urdf_path, robot.joint_names)
    model.log_static(rec)
    model.log_joint_positions(rec, rr.TimeColumn("time", duration=np.asarray(robot.t) - robot.t[0]), robot.q)
    if robot.object_frame is not None:
        position, quaternion = robot.object_frame
        rec.log(LearningPaths(prefix).root, rr.Transform3D(translation=np.asarray(position, float),
                                                           quaternion=np.asarray(quaternion, float)), static=True)


def log_learning(rec: rr.RecordingStream, stages, gmm=None, prefix: str = "learn", *, robot: RobotContext | None = None,
                 notes=(), gmm_skipped: str | None = None, dimensions: list[str] | None = None,
                 max_reproductions: int = DEFAULT_MAX_REPRODUCTIONS) -> dict:
    """Log every learning stage of one skill: :func:`log_stages`, then
    :func:`log_baseline_and_decisions` (callers that learn the baseline after
    the stages call the two as the results come).

    Parameters
    ----------
    rec : rerun.RecordingStream
    stages : klfd.LearningStages
    gmm : klfd.GMMGMR, optional
        The fitted baseline (reproduction, components).
    prefix : str
        Entity prefix ``P`` (``"learn"``, ``"letters/B"``).
    robot : RobotContext, optional
        Logged with :func:`log_robot` (callers that log it earlier pass None).
    notes : sequence of str
        Extra decision lines for ``P/log`` (e.g. skipped files, parameter
        choices of the caller).
    gmm_skipped : str, optional
        Why there is no GMM+GMR (logged as a decision).
    dimensions : list of str, optional
        State dimension names (default :func:`.learning_layout.dimension_names`).
    max_reproductions : int
        Conversion reproductions regenerated per demonstration.

    Returns
    -------
    dict: ``seconds`` spent logging, ``radius``, ``dimensions``, per-stage counts.
    """
    clock = time.perf_counter()
    info = log_stages(rec, stages, prefix, robot=robot, dimensions=dimensions, max_reproductions=max_reproductions)
    log_baseline_and_decisions(rec, stages, info, gmm, notes=notes, gmm_skipped=gmm_skipped)
    info["seconds"] = time.perf_counter() - clock
    return info


def log_stages(rec: rr.RecordingStream, stages, prefix: str = "learn", *, robot: RobotContext | None = None,
               dimensions: list[str] | None = None, max_reproductions: int = DEFAULT_MAX_REPRODUCTIONS) -> dict:
    """The KLfD part of :func:`log_learning` (same parameters): demonstrations,
    conversion, alignment, clusters and the SPD's reproduction. Returns the
    ``info`` :func:`log_baseline_and_decisions` takes."""
    paths = LearningPaths(prefix)
    config = stages.config
    demos = stages.demonstrations
    d = demos[0].n_dims
    dimensions = dimensions or dimension_names(d, config.quaternion_start)
    radius = line_radius(demos)
    rec.log("/", rr.ViewCoordinates.RDF if d == 2 else rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if robot is not None:
        log_robot(rec, prefix, robot)

    log_demonstrations(rec, paths, demos, dimensions, radius)
    conversion = log_conversion(rec, paths, demos, stages.conversion_traces, config, radius, max_reproductions)
    steps = log_alignment(rec, paths, stages.keyframe_sequences, stages.alignment, radius, weights=config.weights)
    log_clusters(rec, paths, stages.clusters, stages.keyframe_sequences, stages.spd, radius,
                 axis_length=None if d == 2 else 10 * radius)

    klfd = stages.spd.reproduce()
    log_trajectory(rec, paths, "reproduction", "klfd", klfd.t, klfd.x, KLFD_COLOR, dimensions, 1.5 * radius,
                   label="KLfD (SPD)")
    return {
        "prefix": prefix,
        "radius": radius,
        "dimensions": dimensions,
        "conversion": conversion,
        "alignment_steps": steps,
        "clusters": int(stages.spd.means.shape[0]),
    }


def log_baseline_and_decisions(rec: rr.RecordingStream, stages, info: dict, gmm=None, *, notes=(),
                               gmm_skipped: str | None = None) -> None:
    """The rest of :func:`log_learning` for ``stages`` logged by :func:`log_stages`
    (its ``info``): the GMM+GMR reproduction and components, then the
    parameter and decision log (sets ``info["log_lines"]``)."""
    paths = LearningPaths(info["prefix"])
    radius = info["radius"]
    if gmm is not None:
        baseline = gmm.reproduce()
        log_trajectory(rec, paths, "reproduction", "gmm_gmr", baseline.t, baseline.x, GMM_COLOR, info["dimensions"],
                       1.5 * radius, label="GMM+GMR")
        log_gmm_components(rec, paths, gmm, radius)

    lines = describe(stages, gmm, gmm_skipped) + list(notes)
    log_text_rows(rec, paths.log, lines)
    info["log_lines"] = len(lines)
    rec.log(paths.key, rr.TextDocument(colour_key(stages.demonstrations, gmm is not None), media_type="text/markdown"),
            static=True)


def colour_key(demonstrations, with_gmm: bool) -> str:
    """Markdown naming the colour of every series in the plots: each
    demonstration, the KLfD reproduction and, ``with_gmm``, GMM+GMR."""
    lines = [f"- demo {i} ({demo.kind}): {demo_color_name(i)}" for i, demo in enumerate(demonstrations)]
    lines.append("- KLfD (SPD): white")
    if with_gmm:
        lines.append("- GMM+GMR: yellow")
    return "\n".join(lines)
