"""Learning an SPD from demonstrations: the whole KLfD chain (paper §4, Fig. 4).

    demonstrations ──► preprocess (quaternion sign continuity, Gaussian filter at cutoff_hz, derivatives)
                   ──► conversion (§4.1, trajectory segments → keyframes)
                   ──► alignment (§4.2, DTW multi-sequence alignment of weighted keyframe positions)
                   ──► clustering (§4.2, connected components, optional distance threshold;
                       or a §4.2.1 alternative, ``LearningConfig.clustering``)
                   ──► statistics (§4.2/§4.3, per-cluster μ_k, Σ_k, velocity, acceleration, durations) ──► SPD

``learn_stages`` returns every intermediate (for logging each stage) and the
seconds each stage took; ``learn`` returns the SPD only.

Alignment and clustering see the keyframe states multiplied by ``weights``,
so the DTW local cost is the same weighted Euclidean distance the conversion
uses. A single demonstration is its own average: each of its keyframes is
its own cluster.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from klfd.clustering.cluster_methods import CLUSTERINGS, check_clustering
from klfd.conversion import ConversionTrace, demonstration_to_keyframes
from klfd.covariance_reproduction import DEFAULT_JERK_WEIGHT as COVARIANCE_JERK_WEIGHT
from klfd.demonstration import Demonstration
from klfd.filtering import PAPER_CUTOFF_HZ
from klfd.keyframes import KeyframeSequence
from klfd.preprocessing import prepare_demonstrations
from klfd.spd.estimation import estimate_spd
from klfd.spd.model import DEFAULT_RATE_HZ, SPD

if TYPE_CHECKING:  # for the annotations only; learn_from_prepared imports them where it uses them
    from klfd.aligned_learning import DenseAlignment
    from klfd.clustering.clustering import Cluster
    from klfd.dtw.alignment import MultiSequenceAlignment


MODE_GAP = 5.2
"""Default ``LearningConfig.mode_gap``: chosen on half of LASA, checked on
the other half (``docs/learning-parameters.md``)."""

REPRODUCTIONS = ("quintic", "covariance")
"""``LearningConfig.reproduction``: quintics through the means (§4.3) or
covariance-aware (§4.3.1, ``klfd.covariance_reproduction``)."""

LEARNERS = ("paper", "aligned")
"""KLfD learners: the paper's §4.1-§4.3 chain, and joint keyframes after a
dense alignment (``klfd.aligned_learning``)."""


def _positive(name: str, value, allow_none: bool = False, allow_zero: bool = False):
    if value is None and allow_none:
        return None
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        expected = "a non-negative" if allow_zero else "a positive"
        raise ValueError(f"LearningConfig.{name}: expected {expected} finite number{' or None' if allow_none else ''}, "
                         f"got {value!r}")
    return float(value)


@dataclass(frozen=True)
class LearningConfig:
    """Parameters of learning (validated on creation; frozen, so a typo cannot
    add a field). Each field's metadata holds a one-line ``help``: the
    workstation's commands offer every field as an option from it
    (``workstation.config_options``), so a new field needs no other edit.

    Attributes
    ----------
    threshold : float
        §4.1 conversion error threshold in weighted state units (the paper:
        "determined empirically"). Default 0.01 suits metre-scale robot
        states; letters in pixels want a few pixels.
    weights : tuple of float (d,) or None
        Per-dimension factors of the Euclidean distance (conversion error,
        DTW cost, keyframe-speed distance); None = all ones.
    cutoff_hz : float or None
        Gaussian filter cut-off, Hz (§5.2.2: ``klfd.filtering.PAPER_CUTOFF_HZ``,
        2 Hz); None = no smoothing.
    keyframe_speed : float
        Weighted state units per second; duration of intervals no trajectory
        demonstrates (§4.3 "constant average velocity").
    min_keyframe_duration : float
        Seconds; lower bound of such durations (duplicated keyframes).
    cluster_distance_threshold : float or None
        §4.2.1 split of coarse clusters (weighted units); None = off.
        Works with ``clustering`` "connected" and "ordered-split".
    clustering : str
        How keyframes become clusters (``klfd.clustering.cluster_methods``):
        "connected" (default, the paper's §4.2 connected components),
        "ordered-split", "graph-cut", "median-count" or "max-count" (the
        §4.2.1 alternatives).
    quaternion_start : int or None
        Column of the x-y-z-w quaternion in the state (3 for
        [px, py, pz, qx, qy, qz, qw]); None when there is none.
    covariance_regularization : float
        Added to each Σ_k diagonal (state units squared), > 0.
    reproduction_rate_hz : float
        Default sample rate of ``SPD.reproduce``.
    learner : str
        "paper" (default here; the paper's chain, module docstring) or
        "aligned" (keyframes chosen jointly after a dense alignment,
        ``klfd.aligned_learning``; the domains' presets choose it).
    alignment_velocity_weight : float
        "aligned": seconds; weight of the velocity features of the dense
        alignment (0 = positions only).
    alignment_samples : int
        "aligned": at most this many samples per demonstration enter the
        dense alignment (thinned evenly; marked keyframes always).
    barycenter_iterations : int
        "aligned": DTW barycenter averaging updates (``klfd.dtw.barycenter``).
    correspondence_smoothing : float
        "aligned": σ, in average points, of the corresponding times
        (``klfd.dtw.correspondence``).
    mode_gap : float or None
        "aligned": demonstrations whose DTW costs to each other exceed this
        many times the median nearest-neighbour cost form separate modes,
        and only the largest mode is averaged (``klfd.modes``); None = one
        mode always.
    keyframe_velocities : bool
        Both learners: estimate velocities and accelerations at clusters
        whose members are all marked keyframes from the neighbouring
        clusters and the durations (``klfd.keyframe_velocities``) instead
        of §4.3's zeros.
    reproduction : str
        How ``SPD.reproduce`` makes the path: "quintic" (default, §4.3,
        through the means) or "covariance" (§4.3.1: jerk against
        precision-weighted deviation, ``klfd.covariance_reproduction``).
    covariance_jerk_weight : float
        "covariance": ρ, the dimensionless jerk weight
        (``klfd.covariance_reproduction``).

    The last two are left out of :meth:`to_dict` while they hold their
    defaults, so models learned with the defaults keep their files.
    """

    threshold: float = field(default=0.01, metadata={
        "help": "§4.1 conversion error threshold, weighted state units"})
    weights: tuple[float, ...] | None = field(default=None, metadata={
        "help": "per-dimension factors of the distance, comma-separated (d numbers), or none for all ones"})
    cutoff_hz: float | None = field(default=PAPER_CUTOFF_HZ, metadata={
        "help": "Gaussian filter cut-off, Hz, or none for no smoothing"})
    keyframe_speed: float = field(default=0.1, metadata={
        "help": "weighted state units per second between keyframes no trajectory times (§4.3)"})
    min_keyframe_duration: float = field(default=0.05, metadata={
        "help": "seconds, the shortest such interval"})
    cluster_distance_threshold: float | None = field(default=None, metadata={
        "help": "split clusters whose keyframes are farther apart, weighted units (§4.2.1), or none"})
    clustering: str = field(default="connected", metadata={
        "help": "how keyframes become clusters: connected (§4.2) or a §4.2.1 alternative", "choices": CLUSTERINGS})
    quaternion_start: int | None = field(default=None, metadata={
        "help": "column of the x-y-z-w quaternion in the state, or none"})
    covariance_regularization: float = field(default=1e-6, metadata={
        "help": "added to each cluster covariance's diagonal, state units squared"})
    reproduction_rate_hz: float = field(default=DEFAULT_RATE_HZ, metadata={
        "help": "sample rate of a reproduction, Hz"})
    learner: str = field(default="paper", metadata={
        "help": "paper (§4.1-§4.3 as published) or aligned (joint keyframes after a dense alignment)",
        "choices": LEARNERS})
    alignment_velocity_weight: float = field(default=0.2, metadata={
        "help": "aligned: seconds, weight of the velocity features of the dense alignment"})
    alignment_samples: int = field(default=200, metadata={
        "help": "aligned: at most this many samples per demonstration in the dense alignment"})
    barycenter_iterations: int = field(default=3, metadata={
        "help": "aligned: DTW barycenter averaging updates"})
    correspondence_smoothing: float = field(default=2.0, metadata={
        "help": "aligned: sigma of the corresponding times, in average points"})
    mode_gap: float | None = field(default=MODE_GAP, metadata={
        "help": "aligned: cost ratio that separates modes of demonstrations, or none for one mode"})
    keyframe_velocities: bool = field(default=False, metadata={
        "help": "estimate velocities at keyframe-only clusters instead of §4.3's zeros"})
    reproduction: str = field(default="quintic", metadata={
        "help": "how a reproduction is made: quintic (§4.3, through the means) or covariance (§4.3.1)",
        "choices": REPRODUCTIONS})
    covariance_jerk_weight: float = field(default=COVARIANCE_JERK_WEIGHT, metadata={
        "help": "covariance: rho, the dimensionless jerk weight"})

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("threshold", _positive("threshold", self.threshold))
        set_("cutoff_hz", _positive("cutoff_hz", self.cutoff_hz, allow_none=True))
        set_("keyframe_speed", _positive("keyframe_speed", self.keyframe_speed))
        set_("min_keyframe_duration", _positive("min_keyframe_duration", self.min_keyframe_duration))
        set_("cluster_distance_threshold",
             _positive("cluster_distance_threshold", self.cluster_distance_threshold, allow_none=True))
        check_clustering(self.clustering, self.cluster_distance_threshold, "LearningConfig.clustering")
        set_("covariance_regularization", _positive("covariance_regularization", self.covariance_regularization))
        set_("reproduction_rate_hz", _positive("reproduction_rate_hz", self.reproduction_rate_hz))
        if self.learner not in LEARNERS:
            raise ValueError(f"LearningConfig.learner: expected one of {', '.join(LEARNERS)}, got {self.learner!r}")
        set_("alignment_velocity_weight",
             _positive("alignment_velocity_weight", self.alignment_velocity_weight, allow_zero=True))
        set_("correspondence_smoothing",
             _positive("correspondence_smoothing", self.correspondence_smoothing, allow_zero=True))
        set_("mode_gap", _positive("mode_gap", self.mode_gap, allow_none=True))
        for name, lowest in (("alignment_samples", 2), ("barycenter_iterations", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lowest:
                raise ValueError(f"LearningConfig.{name}: expected an integer >= {lowest}, got {value!r}")
            set_(name, int(value))
        if not isinstance(self.keyframe_velocities, (bool, np.bool_)):
            raise ValueError("LearningConfig.keyframe_velocities: expected true or false, got "
                             f"{self.keyframe_velocities!r}")
        set_("keyframe_velocities", bool(self.keyframe_velocities))
        if self.reproduction not in REPRODUCTIONS:
            raise ValueError(f"LearningConfig.reproduction: expected one of {', '.join(REPRODUCTIONS)}, "
                             f"got {self.reproduction!r}")
        set_("covariance_jerk_weight", _positive("covariance_jerk_weight", self.covariance_jerk_weight))
        if self.weights is not None:
            try:
                weights = tuple(float(w) for w in np.asarray(self.weights, dtype=float).reshape(-1))
            except (TypeError, ValueError):
                raise ValueError(f"LearningConfig.weights: expected a list of numbers, got {self.weights!r}") from None
            if not weights or not all(math.isfinite(w) and w >= 0 for w in weights) or not any(weights):
                raise ValueError("LearningConfig.weights: expected non-negative finite numbers, not all zero, "
                                 f"got {weights}")
            set_("weights", weights)
        q0 = self.quaternion_start
        if q0 is not None:
            if isinstance(q0, bool) or not isinstance(q0, (int, np.integer)) or q0 < 0:
                raise ValueError("LearningConfig.quaternion_start: expected a non-negative integer or None, "
                                 f"got {q0!r}")
            set_("quaternion_start", int(q0))

    def replace(self, **overrides) -> LearningConfig:
        """A copy with some fields changed; an unknown name raises ValueError."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(f"LearningConfig: unknown field {unknown[0]!r} (known: {', '.join(sorted(known))})")
        return dataclasses.replace(self, **overrides)

    def to_dict(self) -> dict:
        values = dataclasses.asdict(self)
        values["weights"] = None if self.weights is None else list(self.weights)
        for name, default in (("reproduction", "quintic"), ("covariance_jerk_weight", COVARIANCE_JERK_WEIGHT)):
            if values[name] == default:
                del values[name]
        return values

    def check_dimensions(self, d: int) -> None:
        """Raise ValueError if the configuration does not fit d-dimensional states."""
        if self.weights is not None and len(self.weights) != d:
            raise ValueError(f"LearningConfig.weights: expected {d} weights for {d}-D states, got {len(self.weights)}")
        if self.quaternion_start is not None and self.quaternion_start + 4 > d:
            raise ValueError(f"LearningConfig.quaternion_start: {self.quaternion_start} + 4 exceeds the "
                             f"{d} state dimensions")

    def weight_vector(self, d: int) -> np.ndarray:
        return np.ones(d) if self.weights is None else np.asarray(self.weights, dtype=float)


@dataclass(eq=False)
class LearningStages:
    """Every intermediate of ``learn_stages``.

    Attributes
    ----------
    config : LearningConfig
    demonstrations : list of Demonstration
        As used: sign-continuous quaternions, smoothed, with velocity and acceleration.
    keyframe_sequences : list of KeyframeSequence
    conversion_traces : list of ConversionTrace
    alignment : klfd.MultiSequenceAlignment
        Of the weighted keyframe states.
    clusters : list of klfd.Cluster
    cluster_members : list of ndarray (M_k, 2)
        ``clusters[k].members`` as int64 arrays.
    spd : SPD
    timings : dict
        Stage name -> seconds ("preprocess", "conversion", "alignment",
        "clustering", "statistics").
    learner : str
        The learner that ran ("paper" or "aligned"; keyframe-only input is
        always learned by "paper").
    dense_alignment : klfd.aligned_learning.DenseAlignment or None
        "aligned": the dense alignment, corresponding times and aligned mean.
    """

    config: LearningConfig
    demonstrations: list[Demonstration]
    keyframe_sequences: list[KeyframeSequence]
    conversion_traces: list[ConversionTrace]
    alignment: MultiSequenceAlignment
    clusters: list[Cluster]
    cluster_members: list[np.ndarray]
    spd: SPD
    timings: dict[str, float] = field(default_factory=dict)
    learner: str = "paper"
    dense_alignment: DenseAlignment | None = None


def _check_demonstrations(demos) -> list[Demonstration]:
    demos = list(demos)
    if not demos:
        raise ValueError("demonstrations: expected at least one demonstration")
    for index, demo in enumerate(demos):
        if not isinstance(demo, Demonstration):
            raise ValueError(f"demonstrations[{index}]: expected a klfd.Demonstration, got {type(demo).__name__}")
        if demo.n_dims != demos[0].n_dims:
            raise ValueError(f"demonstrations[{index}]: {demo.n_dims}-D states, "
                             f"but demonstration 0 has {demos[0].n_dims}")
        if demo.kind == "HD" and demo.n_samples < 2:
            raise ValueError(f"demonstrations[{index}]: a hybrid demonstration needs at least two samples")
    return demos


def keyframe_phases(sequence: KeyframeSequence) -> np.ndarray:
    """Each keyframe's time as a fraction of the sequence's duration, shape
    (k,) in [0, 1] (zeros for a single keyframe); the order tie-break of
    split clusters (``klfd.cluster_keyframes``)."""
    span = float(sequence.t[-1] - sequence.t[0])
    return (sequence.t - sequence.t[0]) / span if span > 0 else np.zeros(sequence.n_keyframes)


def learn_stages(demos, config: LearningConfig | None = None, clock=time.perf_counter) -> LearningStages:
    """Run the KLfD chain (module docstring) and keep every stage.

    Parameters
    ----------
    demos : sequence of klfd.Demonstration, all of one dimension d
    config : LearningConfig, optional
    clock : callable returning seconds
        Timer for ``timings``; wall-clock by default (``time.thread_time``
        measures CPU time, steadier on a shared machine).

    Returns
    -------
    LearningStages
    """
    config = LearningConfig() if config is None else config
    demos = _check_demonstrations(demos)
    config.check_dimensions(demos[0].n_dims)
    timings: dict[str, float] = {}

    started = clock()
    prepared = prepare_demonstrations(demos, config.cutoff_hz, config.quaternion_start)
    timings["preprocess"] = clock() - started

    return learn_from_prepared(demos, prepared, config, clock=clock, timings=timings)


def convert_demonstration(demo, config: LearningConfig):
    """§4.1 for one prepared demonstration with ``config``'s threshold,
    weights, cut-off and quaternion column: ``(KeyframeSequence, ConversionTrace)``."""
    return demonstration_to_keyframes(demo, config.threshold, config.weight_vector(demo.n_dims), config.cutoff_hz,
                                      config.quaternion_start)


def learn_from_prepared(demos, prepared, config: LearningConfig, converted=None, clock=time.perf_counter,
                        timings: dict | None = None, alignment_inputs=None) -> LearningStages:
    """The part of :func:`learn_stages` after preprocessing: keyframes,
    alignment, clustering and statistics.

    ``demos`` are the demonstrations as given (for their kinds), ``prepared``
    the same after preprocessing (``klfd.preprocessing.prepare_demonstration``
    with the first demonstration's quaternion reference). ``converted``, if
    given, holds their ``(KeyframeSequence, ConversionTrace)`` pairs from
    :func:`convert_demonstration`; only the paper's chain uses them, so a
    session that grows one demonstration at a time converts only the new one
    (live relearning). The aligned learner chooses keyframes jointly over all
    demonstrations and ignores ``converted``; ``alignment_inputs``
    (``klfd.aligned_learning.AlignmentInputs``), if given, keeps each
    demonstration's own part of the dense alignment between calls (the
    same result, computed for a new demonstration only)."""
    from klfd.clustering.cluster_methods import cluster_with
    from klfd.dtw.alignment import align_sequences

    timings = {} if timings is None else timings
    w = config.weight_vector(prepared[0].n_dims)
    learner = config.learner
    if learner == "aligned" and all(demo.kind == "KD" for demo in prepared):
        learner = "paper"  # nothing to align densely (klfd.aligned_learning)
    dense = None
    if learner == "aligned":
        from klfd.aligned_learning import aligned_keyframes

        started = clock()
        joint = aligned_keyframes(prepared, config, w, alignment_inputs)
        timings["alignment"] = clock() - started
        dense, sequences, traces, alignment, clusters = (joint.dense, joint.sequences, joint.traces, joint.alignment,
                                                         joint.clusters)
    else:
        if converted is None:
            started = clock()
            converted = [convert_demonstration(demo, config) for demo in prepared]
            timings["conversion"] = clock() - started
        sequences = [sequence for sequence, _ in converted]
        traces = [trace for _, trace in converted]
        weighted = [sequence.x * w for sequence in sequences]
        started = clock()
        alignment = align_sequences(weighted)
        timings["alignment"] = clock() - started
        started = clock()
        clusters = cluster_with(
            config.clustering, alignment, weighted, config.cluster_distance_threshold,
            [keyframe_phases(s) for s in sequences]
        )
        timings["clustering"] = clock() - started
    members = [np.asarray(cluster.members, dtype=np.int64) for cluster in clusters]

    started = clock()
    metadata = {
        "config": config.to_dict(),
        "learner": learner,
        "n_demonstrations": len(demos),
        "demonstration_kinds": [demo.kind for demo in demos],
        "keyframes_per_demonstration": [sequence.n_keyframes for sequence in sequences],
        "reproduction_rate_hz": config.reproduction_rate_hz,
    }
    spd = estimate_spd(
        sequences,
        members,
        weights=w,
        quaternion_start=config.quaternion_start,
        covariance_regularization=config.covariance_regularization,
        keyframe_speed=config.keyframe_speed,
        min_keyframe_duration=config.min_keyframe_duration,
        metadata=metadata,
    )
    if config.keyframe_velocities:
        from klfd.keyframe_velocities import with_keyframe_velocities

        spd = with_keyframe_velocities(spd, sequences, members, w)
    timings["statistics"] = clock() - started
    return LearningStages(
        config=config,
        demonstrations=prepared,
        keyframe_sequences=sequences,
        conversion_traces=traces,
        alignment=alignment,
        clusters=clusters,
        cluster_members=members,
        spd=spd,
        timings=timings,
        learner=learner,
        dense_alignment=dense,
    )


def learn(demos, config: LearningConfig | None = None, **overrides) -> SPD:
    """Learn an SPD from demonstrations (§4). ``overrides`` change fields of
    ``config`` (default ``LearningConfig()``), e.g. ``learn(demos, threshold=2.0)``."""
    config = LearningConfig() if config is None else config
    if overrides:
        config = config.replace(**overrides)
    return learn_stages(demos, config).spd
