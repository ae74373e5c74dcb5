"""Learning a task-parameterised SPD (``klfd.task_spd``): the KLfD chain
once, then every cluster's statistics in every candidate frame.

1. The chain of ``klfd.learning`` (preprocessing, §4.1 conversion or the
   aligned learner, §4.2 alignment and clustering, §4.3 durations) runs on
   the demonstrations as given, in the robot base frame. Nothing in it
   depends on the frames, so the clusters (which keyframes of which
   demonstration belong together) and the durations are the same for
   every frame.
2. Each demonstration's keyframes are expressed in each frame
   (``klfd.frames``; the frame's pose at the keyframe's time, interpolated
   when the demonstration carries a pose per sample), and the statistics
   of ``klfd.spd.estimation`` (means, covariances, velocities,
   accelerations; Markley quaternion means, sign handling) are computed
   from the same cluster members, giving one SPD per frame. Their durations
   are the chain's (a frame does not change the timing), and so is their
   metadata. With ``keyframe_velocities``, each frame's keyframe clusters
   get velocities from that frame's means.

A frame whose pose is the identity in every demonstration (the robot base)
gets the chain's SPD itself (the same statistics, not recomputed): a skill
learned with the base as its only frame is today's model and file.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from klfd.frames import check_frames, check_state_layout, frame_poses_at, to_frame
from klfd.gaussian_product import CovarianceFloor
from klfd.learning import LearningConfig, LearningStages, learn_stages
from klfd.spd.estimation import cluster_statistics
from klfd.spd.model import SPD
from klfd.task_spd import TaskParameterisedSPD


@dataclass(eq=False)
class TaskLearningStages:
    """What :func:`learn_task_stages` computed.

    Attributes
    ----------
    stages : klfd.LearningStages
        The chain, in the base frame.
    model : klfd.task_spd.TaskParameterisedSPD
    frame_sequences : dict str -> list of FrameKeyframes
        Every demonstration's keyframes in each frame (the base frame's are
        the chain's klfd.KeyframeSequence).
    timings : dict
        The chain's stage seconds plus "frames" (expressing and statistics in
        every frame).
    """

    stages: LearningStages
    model: TaskParameterisedSPD
    frame_sequences: dict
    timings: dict


@dataclass(frozen=True, eq=False)
class FrameKeyframes:
    """One demonstration's keyframes expressed in one frame: times ``t``
    (k,) s, states ``x``, ``velocity``, ``acceleration`` (k, d) and
    ``from_trajectory`` (k,), as in its klfd.KeyframeSequence."""

    t: np.ndarray
    x: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    from_trajectory: np.ndarray

    @property
    def n_keyframes(self) -> int:
        return int(self.t.size)

    @property
    def n_dims(self) -> int:
        return int(self.x.shape[1])


def _is_identity(value) -> bool:
    """Is ``value`` a fixed pose equal to the identity (the base itself)?"""
    try:
        position, quaternion = value
    except (TypeError, ValueError):
        return False
    position, quaternion = np.asarray(position), np.asarray(quaternion)
    return (position.shape == (3,) and quaternion.shape == (4,) and bool(np.all(position == 0.0))
            and bool(np.all(quaternion[:3] == 0.0)) and float(quaternion[3]) == 1.0)


def _in_frame(sequence, demo, value, quaternion_start, source) -> FrameKeyframes:
    poses = frame_poses_at(value, demo.t, sequence.t, source)
    x, velocity, acceleration = to_frame(sequence.x, sequence.velocity, sequence.acceleration, poses, quaternion_start)
    return FrameKeyframes(t=sequence.t, x=x, velocity=velocity, acceleration=acceleration,
                          from_trajectory=sequence.from_trajectory)


def learn_task_stages(demos, frames, config: LearningConfig | None = None,
                      covariance_floor: CovarianceFloor | None = None, clock=time.perf_counter,
                      stages=None) -> TaskLearningStages:
    """Learn a task-parameterised SPD (module docstring).

    Parameters
    ----------
    demos : sequence of klfd.Demonstration
        Robot states in the base frame (``klfd.frames``: position in columns
        0:3, metres; the quaternion at ``config.quaternion_start``).
    frames : sequence of dict, one per demonstration
        Frame name -> ``(position, quaternion)`` of the frame in the base
        frame: a fixed pose ((3,), (4,)) or one per sample ((n, 3), (n, 4)
        or (4,)). Every demonstration names the same frames.
    config : klfd.LearningConfig, optional
    covariance_floor : klfd.gaussian_product.CovarianceFloor, optional
        Used when reproducing (stored in the model).
    stages : klfd.LearningStages, optional
        The chain's stages over exactly ``demos`` with ``config``, learned
        already (the teaching station's incremental learner,
        ``klfd.learning.learn_from_prepared``, gives ``learn_stages``'s);
        learned here when None.
    """
    config = LearningConfig() if config is None else config
    demos = list(demos)
    names = check_frames(frames, len(demos))
    if demos:
        check_state_layout(demos[0].n_dims, config.quaternion_start)
    if stages is None:
        stages = learn_stages(demos, config, clock=clock)
    elif len(stages.demonstrations) != len(demos):
        raise ValueError(f"stages: learned from {len(stages.demonstrations)} demonstrations, given {len(demos)}")
    started = clock()
    chain = stages.spd
    w = config.weight_vector(chain.n_dims)
    models: dict[str, SPD] = {}
    frame_sequences: dict[str, list] = {}
    for name in names:
        if all(_is_identity(poses[name]) for poses in frames):
            models[name], frame_sequences[name] = chain, list(stages.keyframe_sequences)  # the base itself
            continue
        sequences = [_in_frame(sequence, demo, poses[name], config.quaternion_start, f"frames[{index}][{name!r}]")
                     for index, (sequence, demo, poses) in enumerate(zip(stages.keyframe_sequences,
                                                                         stages.demonstrations, frames))]
        means, covariances, velocities, accelerations = cluster_statistics(
            sequences, stages.cluster_members, config.quaternion_start, config.covariance_regularization)
        spd = dataclasses.replace(chain, means=means, covariances=covariances, velocities=velocities,
                                  accelerations=accelerations)
        if config.keyframe_velocities:
            from klfd.keyframe_velocities import with_keyframe_velocities

            spd = with_keyframe_velocities(spd, sequences, stages.cluster_members, w)
        models[name] = spd
        frame_sequences[name] = sequences
    timings = dict(stages.timings)
    timings["frames"] = clock() - started
    metadata = {"config": config.to_dict(), "frames": list(names), "n_demonstrations": len(demos)}
    model = TaskParameterisedSPD(frame_names=names, frame_models=models,
                                 covariance_floor=CovarianceFloor() if covariance_floor is None else covariance_floor,
                                 metadata=metadata)
    return TaskLearningStages(stages=stages, model=model, frame_sequences=frame_sequences, timings=timings)


def learn_task_parameterised(demos, frames, config: LearningConfig | None = None, **overrides) -> TaskParameterisedSPD:
    """:func:`learn_task_stages`'s model; ``overrides`` change fields of ``config``."""
    config = LearningConfig() if config is None else config
    if overrides:
        config = config.replace(**overrides)
    return learn_task_stages(demos, frames, config).model
