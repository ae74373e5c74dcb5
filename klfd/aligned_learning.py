"""The ``aligned`` learner: keyframes chosen jointly across demonstrations
after a dense alignment (an alternative to the paper's §4.1-§4.2, giving the
same kind of SPD).

The paper converts each demonstration to keyframes on its own (§4.1), so
keyframes of different demonstrations fall at points that do not
correspond, and then clusters them (§4.2). Here correspondence comes first:

1. *Dense alignment.* Every prepared demonstration (smoothed, with
   velocities) is thinned to at most ``alignment_samples`` samples (every
   s-th sample, marked keyframes, first and last kept) and described by the
   features ``[w ⊙ x, alignment_velocity_weight · w ⊙ v]`` (the velocity
   term, in seconds, tells a stroke from its way back over the same pixels).
   DTW barycenter averaging (``klfd.dtw.barycenter``, ``barycenter_iterations``)
   gives an average of L points and each demonstration's warping path onto
   it. Where the demonstrations fall into clearly separate *modes* (groups
   taking different ways, ``klfd.modes``, ``mode_gap``), the average is
   taken over the followed mode only (the largest): the mean of corresponding
   samples of different ways lies between them, near none of them. The
   other demonstrations are aligned onto that average too (for their
   keyframes) but join no cluster.
2. *Corresponding times.* Each path becomes a strictly increasing clock
   τ_i(j) of demonstration i at every average point j
   (``klfd.dtw.correspondence``, ``correspondence_smoothing``); τ_i(0) and
   τ_i(L − 1) are its first and last sample. A hybrid demonstration's marked
   keyframes are *anchors*: the average point their sample meets reads
   their time exactly and is a keyframe of every demonstration.
3. *The aligned mean.* States, velocities and accelerations of every
   demonstration at τ_i(j) (linear interpolation; zero velocity and
   acceleration where the point is not inside one trajectory segment, §4.3);
   their mean over the followed demonstrations m(j), v(j), a(j) (the
   quaternion part renormalised), on their mean clock
   t(j) = mean_i (τ_i(j) − τ_i(0)).
4. *Joint keyframes.* §4.1's error-driven insertion (``klfd.conversion``),
   run once on the mean with ``threshold``, the anchors and both ends fixed:
   it picks average points where the quintic through the mean (with the
   mean velocities and accelerations and the mean durations) misses the
   mean by the most.
5. *Clusters.* Each chosen point j_k is one cluster holding exactly one
   keyframe per demonstration of the followed mode (all of them, when there
   is one mode), the demonstration at τ_i(j_k): clusters never join
   different phases, keep time order, and the first and last hold every
   such demonstration's first and last sample.
6. *Statistics* as for the paper (``klfd.spd.estimation``): means,
   covariances, mean velocities and accelerations of corresponding samples,
   durations the mean time between them. The SPD's reproduction is then the
   insertion's final reproduction, within ``threshold`` of the aligned mean.

Where demonstrations agree, the mean follows them tightly; where they
disagree, it is their average at corresponding phases rather than a mix of
neighbouring phases.

Keyframe-only input (no trajectory segment in any demonstration) has no
motion to align densely; ``klfd.learning`` learns it with the paper's chain.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from klfd.clustering.clustering import Cluster
from klfd.conversion import ConversionTrace, trajectory_to_keyframes
from klfd.demonstration import Demonstration
from klfd.dtw.alignment import AlignmentStep, MultiSequenceAlignment
from klfd.dtw.barycenter import Barycenter, dtw_barycenter
from klfd.dtw.correspondence import corresponding_times, interpolated, interpolation_weights
from klfd.dtw.distance import dtw, pairwise_dtw_costs
from klfd.keyframes import KeyframeSequence
from klfd.modes import demonstration_modes, followed_mode
from klfd.quaternion import normalize

MODE_SAMPLES = 60
"""Samples per demonstration in the DTW costs that find modes (positions
only; a mode is a way through the state space, coarse by nature)."""


@dataclass(frozen=True, eq=False)
class DenseAlignment:
    """What steps 1-4 of the module docstring computed.

    Attributes
    ----------
    barycenter : klfd.dtw.barycenter.Barycenter
        Of the thinned feature sequences of the followed mode; ``paths``,
        ``costs``, ``medoid`` and ``pairwise_cost`` index all N
        demonstrations (the others' paths and costs against the same
        average).
    sample_indices : list of ndarray of int, each (n'_i,)
        Which samples of demonstration i the features were taken from.
    times : ndarray, shape (N, L)
        τ_i(j), seconds in each demonstration's clock.
    mean_times : ndarray, shape (L,)
        t(j), seconds from 0.
    mean, mean_velocity, mean_acceleration : ndarray, shape (L, d)
    anchors : ndarray of int, shape (a,)
        Average points fixed by marked keyframes.
    modes : ndarray of int, shape (N,)
        Mode label of every demonstration (``klfd.modes``).
    followed : ndarray of int, shape (N',)
        The demonstrations of the followed mode, increasing.
    segment_owners : list of ndarray of int, each (n_i,)
        Per sample of demonstration i: its trajectory segment's number, −1
        outside segments.
    motion : tuple of ndarray
        Every demonstration at its corresponding times: states, velocities,
        accelerations (N, L, d) (zero velocity and acceleration outside
        trajectory segments) and whether inside one segment (N, L).
    keyframe_points : ndarray of int, shape (K,)
        The average points chosen as keyframes (step 4), increasing.
    trace : klfd.ConversionTrace
        Of the joint insertion, in average points.
    """

    barycenter: Barycenter
    sample_indices: list
    times: np.ndarray
    mean_times: np.ndarray
    mean: np.ndarray
    mean_velocity: np.ndarray
    mean_acceleration: np.ndarray
    anchors: np.ndarray
    keyframe_points: np.ndarray
    trace: ConversionTrace
    modes: np.ndarray
    followed: np.ndarray
    segment_owners: list
    motion: tuple


class AlignmentInputs:
    """What the dense alignment needs of each demonstration alone, kept
    between calls so a session that grows one demonstration at a time
    (live relearning) computes it for the new one only: the thinned sample
    indices, the features, the segment owners, the thinned mode paths and
    the DTW costs between pairs of them. The costs of a pair are those
    :func:`klfd.dtw.pairwise_dtw_costs` gives over all demonstrations, so
    the learned model is the same as without the cache.

    Entries are keyed by the prepared demonstration object (held, so its
    identity stays unique) and by the parameters they depend on
    (``alignment_samples``, ``alignment_velocity_weight``, the weights)."""

    def __init__(self) -> None:
        self._demos: dict[int, tuple] = {}  # id -> (demo, key, indices, features, owner, mode path)
        self._costs: dict[tuple, float] = {}  # (kind, id a, id b, key) -> cost

    def of(self, demo: Demonstration, config, w: np.ndarray) -> tuple:
        """(indices (n',), features (n', f), segment owners (n,), mode path (m, d)) of ``demo``."""
        key = _input_key(config, w)
        entry = self._demos.get(id(demo))
        if entry is None or entry[0] is not demo or entry[1] != key:
            indices = thinned_indices(demo, config.alignment_samples)
            entry = (demo, key, indices, _features(demo, indices, w, config.alignment_velocity_weight),
                     _segment_of_samples(demo), demo.x[thinned_indices(demo, MODE_SAMPLES)] * w)
            self._demos[id(demo)] = entry
        return entry[2:]

    def pairwise(self, kind: str, prepared: list[Demonstration], sequences: list[np.ndarray], key) -> np.ndarray:
        """DTW costs (N, N) between ``sequences`` (one per ``prepared``), as
        :func:`klfd.dtw.pairwise_dtw_costs` gives them, reusing known pairs."""
        count = len(sequences)
        matrix = np.zeros((count, count))
        for p in range(count):
            for q in range(p + 1, count):
                pair = (kind, id(prepared[p]), id(prepared[q]), key)
                if pair not in self._costs:
                    self._costs[pair] = float(pairwise_dtw_costs([sequences[p], sequences[q]])[0, 1])
                matrix[p, q] = matrix[q, p] = self._costs[pair]
        return matrix


def _input_key(config, w: np.ndarray) -> tuple:
    """The parameters a demonstration's own alignment inputs depend on."""
    return int(config.alignment_samples), float(config.alignment_velocity_weight), tuple(np.asarray(w, float).tolist())


def _segment_of_samples(demo: Demonstration) -> np.ndarray:
    """Per sample: the number of its trajectory segment (≥ 2 samples), −1 elsewhere."""
    from klfd.preprocessing import motion_segments

    owner = np.full(demo.n_samples, -1, dtype=np.int64)
    for number, (start, stop) in enumerate(motion_segments(demo)[0]):
        owner[start:stop] = number
    return owner


def thinned_indices(demo: Demonstration, max_samples: int) -> np.ndarray:
    """Every s-th sample (s the smallest stride leaving at most
    ``max_samples``), plus marked keyframes and the last sample; sorted (n',)."""
    stride = max(1, int(np.ceil(demo.n_samples / max_samples)))
    kept = np.arange(0, demo.n_samples, stride)
    return np.unique(np.concatenate((kept, demo.keyframe_indices, [demo.n_samples - 1])))


def _features(demo: Demonstration, indices: np.ndarray, w: np.ndarray, velocity_weight: float) -> np.ndarray:
    columns = [demo.x[indices] * w]
    if velocity_weight > 0:
        columns.append(velocity_weight * cast(np.ndarray, demo.velocity)[indices] * w)  # prepared: smoothed
    return np.ascontiguousarray(np.hstack(columns))


def _anchor_pins(demo: Demonstration, indices: np.ndarray, path: np.ndarray, taken: set) -> dict[int, float]:
    """Average point -> time of each marked keyframe of ``demo`` between its
    first and last sample: the median average point its sample is paired
    with. A mark whose point is not after the previous mark's (or is an end
    point of the average) is left out; the first and last sample are
    pinned to the ends anyway."""
    pins: dict[int, float] = {}
    if not demo.keyframe_indices.size:
        return pins
    position = {int(s): p for p, s in enumerate(indices)}
    last_point = int(path[-1, 0])
    previous = 0
    for sample in demo.keyframe_indices:
        if sample in (0, demo.n_samples - 1):
            continue
        paired = path[path[:, 1] == position[int(sample)], 0]
        point = int(paired[len(paired) // 2])
        if point <= previous or point >= last_point:
            continue
        pins[point] = float(demo.t[sample])
        taken.add(point)
        previous = point
    return pins


def _inside_segment(owner: np.ndarray, sample_times: np.ndarray, lo_time: np.ndarray,
                    hi_time: np.ndarray) -> np.ndarray:
    """For each time span [lo, hi]: do all samples from the one at or before
    lo to the one at or after hi belong to one trajectory segment? (Segments
    are contiguous runs, so the two end samples being in the same one says so.)"""
    n = len(sample_times)
    first = np.clip(np.searchsorted(sample_times, lo_time, side="right") - 1, 0, n - 1)
    last = np.clip(np.searchsorted(sample_times, hi_time, side="left"), 0, n - 1)
    return (owner[first] >= 0) & (owner[first] == owner[last])


def _motion_at(demo: Demonstration, owner: np.ndarray, tau: np.ndarray):
    """State, velocity, acceleration (m, d) of ``demo`` at times ``tau`` (m,),
    and whether each time is inside one trajectory segment (m,); zero
    velocity and acceleration where it is not."""
    weights = interpolation_weights(tau, demo.t)
    moving = _inside_segment(owner, demo.t, tau, tau)
    x, velocity, acceleration = (
        interpolated(cast(np.ndarray, rows), weights) for rows in (demo.x, demo.velocity, demo.acceleration)
    )
    return x, np.where(moving[:, None], velocity, 0.0), np.where(moving[:, None], acceleration, 0.0), moving


def _barycenter_of(features: list[np.ndarray], followed: np.ndarray, pairwise: np.ndarray,
                   iterations: int) -> Barycenter:
    """The barycenter of the ``followed`` demonstrations' features, with the
    paths and costs of every demonstration against it (the others aligned
    onto the same average) and indices over all demonstrations."""
    chosen = dtw_barycenter([features[i] for i in followed], iterations,
                            pairwise_cost=pairwise[np.ix_(followed, followed)])
    if len(followed) == len(features):
        return chosen
    paths, costs = [], []
    position = {int(i): k for k, i in enumerate(followed)}
    for i, feature in enumerate(features):
        if i in position:
            paths.append(chosen.paths[position[i]])
            costs.append(chosen.costs[position[i]])
        else:
            cost, path = dtw(chosen.average, feature)
            paths.append(path)
            costs.append(cost)
    return Barycenter(average=chosen.average, paths=paths, costs=np.array(costs), medoid=int(followed[chosen.medoid]),
                      pairwise_cost=pairwise, iterations=chosen.iterations)


def _modes_of(prepared: list[Demonstration], paths: list[np.ndarray], gap,
              pairwise_of) -> tuple[np.ndarray, np.ndarray]:
    """Mode labels (N,) and the followed demonstrations (``klfd.modes``),
    from DTW costs of weighted positions alone (``paths``), thinned to
    ``MODE_SAMPLES``: modes are different ways, not different speeds.
    ``pairwise_of(paths)``: their DTW costs (N, N)."""
    if gap is None or len(prepared) <= 2:
        everyone = np.arange(len(prepared))
        return np.zeros(len(prepared), dtype=np.int64), everyone
    pairwise = pairwise_of(paths)
    modes = demonstration_modes(pairwise, gap)
    return modes, followed_mode(pairwise, modes, paths)


def dense_alignment(prepared: list[Demonstration], config, w: np.ndarray,
                    inputs: AlignmentInputs | None = None) -> DenseAlignment:
    """Steps 1-4 of the module docstring for prepared demonstrations
    (``klfd.preprocessing.prepare_demonstrations``) and a LearningConfig;
    ``inputs`` keeps each demonstration's own part between calls
    (:class:`AlignmentInputs`; the result is the same without it)."""
    if inputs is None:
        inputs = AlignmentInputs()
    indices, features, owners, mode_paths = (list(part)
                                             for part in zip(*(inputs.of(demo, config, w) for demo in prepared)))
    pairwise = inputs.pairwise("features", prepared, features, _input_key(config, w))
    modes, followed = _modes_of(prepared, mode_paths, config.mode_gap,
                                lambda paths: inputs.pairwise("modes", prepared, paths, _input_key(config, w)))
    barycenter = _barycenter_of(features, followed, pairwise, config.barycenter_iterations)
    length = len(barycenter.average)
    taken: set = set()
    in_followed = np.isin(np.arange(len(prepared)), followed)
    pins = [_anchor_pins(demo, i, path, taken if member else set())
            for demo, i, path, member in zip(prepared, indices, barycenter.paths, in_followed)]
    times = np.stack([
        corresponding_times(path, demo.t[i], length, config.correspondence_smoothing, pinned)
        for demo, i, path, pinned in zip(prepared, indices, barycenter.paths, pins)
    ])
    motion = [_motion_at(demo, owner, tau) for demo, owner, tau in zip(prepared, owners, times)]
    states, velocities, accelerations, moving = (np.stack(part) for part in zip(*motion))
    mean = np.mean(states[followed], axis=0)
    q0 = config.quaternion_start
    if q0 is not None:
        mean[:, q0 : q0 + 4] = normalize(mean[:, q0 : q0 + 4])
    mean_velocity, mean_acceleration = np.mean(velocities[followed], axis=0), np.mean(accelerations[followed], axis=0)
    mean_times = np.mean((times - times[:, :1])[followed], axis=0)
    anchors = np.array(sorted(taken), dtype=np.int64)
    trace = trajectory_to_keyframes(mean_times, mean, mean_velocity, mean_acceleration, config.threshold, w,
                                    fixed=anchors)
    return DenseAlignment(
        barycenter=barycenter,
        sample_indices=indices,
        times=times,
        mean_times=mean_times,
        mean=mean,
        mean_velocity=mean_velocity,
        mean_acceleration=mean_acceleration,
        anchors=anchors,
        keyframe_points=trace.final_indices,
        trace=trace,
        modes=modes,
        followed=followed,
        segment_owners=owners,
        motion=(states, velocities, accelerations, moving),
    )


def _keyframe_sequence(dense: DenseAlignment, i: int, demo: Demonstration, quaternion_start) -> KeyframeSequence:
    """Demonstration ``i`` (``demo``) at its corresponding times of the
    chosen average points as keyframes."""
    points = dense.keyframe_points
    tau = dense.times[i, points]
    timed = _inside_segment(dense.segment_owners[i], demo.t, tau[:-1], tau[1:])
    x, velocity, acceleration, moving = (part[i, points] for part in dense.motion)
    if quaternion_start is not None:
        part = slice(quaternion_start, quaternion_start + 4)
        x[:, part] = normalize(x[:, part])
    nearest = np.clip(np.searchsorted(demo.t, tau), 0, demo.n_samples - 1)
    before = np.clip(nearest - 1, 0, demo.n_samples - 1)
    nearest = np.where(np.abs(demo.t[before] - tau) < np.abs(demo.t[nearest] - tau), before, nearest)
    return KeyframeSequence(t=tau, x=x, velocity=velocity, acceleration=acceleration, from_trajectory=moving,
                            timed_interval=timed, sample_index=nearest)


def _demo_trace(dense: DenseAlignment, sequence: KeyframeSequence) -> ConversionTrace:
    """The joint insertion as seen by one demonstration: its samples nearest
    to the initial and to each added average point."""
    position = {int(p): k for k, p in enumerate(dense.keyframe_points)}
    samples = sequence.sample_index
    return ConversionTrace(
        initial_indices=np.unique(samples[[position[int(p)] for p in dense.trace.initial_indices]]),
        added_indices=samples[[position[int(p)] for p in dense.trace.added_indices]],
        max_errors=dense.trace.max_errors,
        threshold=dense.trace.threshold,
    )


def _keyframe_alignment(dense: DenseAlignment, sequences: list[KeyframeSequence],
                        w: np.ndarray) -> MultiSequenceAlignment:
    """The correspondence of step 5 in the shape of §4.2's alignment: every
    demonstration's keyframe k on point k of the weighted mean keyframes;
    the medoid first, the others joining it (costs: dense DTW costs)."""
    centres = np.mean([sequences[i].x for i in dense.followed], axis=0) * w
    k = len(centres)
    identity = np.column_stack([np.arange(k), np.arange(k)]).astype(np.int64)
    medoid = dense.barycenter.medoid
    order = [medoid] + [i for i in range(len(sequences)) if i != medoid]
    steps = [
        AlignmentStep(joined=i, nearest=-1 if s == 0 else medoid,
                      cost=0.0 if s == 0 else float(dense.barycenter.pairwise_cost[i, medoid]),
                      average_cost=float(dense.barycenter.costs[i]), average=centres, path=identity,
                      pool=order[: s + 1])
        for s, i in enumerate(order)
    ]
    return MultiSequenceAlignment(pairwise_cost=dense.barycenter.pairwise_cost, order=order, steps=steps,
                                  average=centres, paths=[identity.copy() for _ in sequences])


@dataclass(frozen=True, eq=False)
class AlignedKeyframes:
    """Steps 1-5: per-demonstration keyframes and their clusters, in the
    shapes ``klfd.LearningStages`` holds."""

    dense: DenseAlignment
    sequences: list
    traces: list
    alignment: MultiSequenceAlignment
    clusters: list


def aligned_keyframes(prepared: list[Demonstration], config, w: np.ndarray,
                      inputs: AlignmentInputs | None = None) -> AlignedKeyframes:
    """Joint keyframes of prepared demonstrations (module docstring, steps
    1-5); ``inputs`` as for :func:`dense_alignment`."""
    dense = dense_alignment(prepared, config, w, inputs)
    points = dense.keyframe_points
    sequences = [_keyframe_sequence(dense, i, demo, config.quaternion_start) for i, demo in enumerate(prepared)]
    traces = [_demo_trace(dense, sequence) for sequence in sequences]
    followed = dense.followed
    clusters = [Cluster(members=np.column_stack([followed, np.full(len(followed), k)]).astype(np.int64),
                        average_position=float(k))
                for k in range(len(points))]
    return AlignedKeyframes(dense=dense, sequences=sequences, traces=traces,
                            alignment=_keyframe_alignment(dense, sequences, w), clusters=clusters)
