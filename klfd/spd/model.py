"""Sequential Pose Distributions (SPD), the learned skill model (paper §4.2),
and its reproduction by quintic splines (§4.3).

An SPD has K clusters in order. Cluster k has the pose mean μ_k and
covariance Σ_k of its member keyframes, their mean velocity and acceleration,
and the duration from cluster k to k+1. Reproduction fits one quintic per
interval from (μ_k, v_k, a_k) to (μ_{k+1}, v_{k+1}, a_{k+1}) over the
duration, so the result is C² at the keyframes and C^∞ between them. The
quaternion part of robot states (``quaternion_start``) is splined on its
components and renormalised, with its derivatives (``klfd.quaternion``).

File format: JSON ``{"format": "klfd.spd", "version": 1, "means": [[...]],
"covariances": ..., "velocities": ..., "accelerations": ..., "durations": ...,
"member_counts": ..., "quaternion_start": int|null, "metadata": {...}}``,
numbers as lists, loadable without pickle.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from klfd.atomic_files import write_text
from klfd.errors import ModelFormatError
from klfd.json_limits import read_json
from klfd.model_bounds import (
    MAX_MAGNITUDE,
    MAX_SKILL_SECONDS,
    MIN_INTERVAL_SECONDS,
    check_magnitudes,
    check_unit_quaternions,
)
from klfd.quaternion import normalize_with_derivatives
from klfd.quintic import evaluate_quintic, evaluate_spline, quintic_coefficients
from klfd.trajectory import Trajectory
from klfd.versioned_documents import check_header

FORMAT = "klfd.spd"
VERSION = 1
DEFAULT_RATE_HZ = 100.0
MAX_SAMPLES = 10_000_000
"""Most samples :meth:`SPD.reproduce` makes (about 28 hours at 100 Hz)."""


def _json_value(value):
    """numpy scalars and arrays in metadata, as plain JSON values."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"SPD.metadata: {type(value).__name__} is not JSON-serialisable")


@dataclass(frozen=True, eq=False)
class SPD:
    """A learned skill (§4.2).

    Attributes
    ----------
    means : ndarray, shape (K, d)
        μ_k; the quaternion part (if any) is unit and sign-continuous along k.
    covariances : ndarray, shape (K, d, d)
        Σ_k, symmetric positive definite (regularised).
    velocities, accelerations : ndarray, shape (K, d)
        Mean velocity (per s) and acceleration (per s²) at each cluster.
    durations : ndarray, shape (K-1,)
        Seconds from cluster k to k+1, each > 0.
    member_counts : ndarray of int, shape (K,)
        Keyframes in each cluster.
    quaternion_start : int or None
        Column where an x-y-z-w unit quaternion starts in the state.
    metadata : dict
        JSON-serialisable facts (learning configuration, demonstrations used).
    """

    means: np.ndarray
    covariances: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    durations: np.ndarray
    member_counts: np.ndarray
    quaternion_start: int | None = None
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        means = np.asarray(self.means, dtype=float)
        if means.ndim != 2 or means.shape[0] < 1 or means.shape[1] < 1:
            raise ValueError(f"SPD.means: expected shape (K, d) with K, d >= 1, got {means.shape}")
        K, d = means.shape
        expected = {
            "means": (means, (K, d)),
            "covariances": (self.covariances, (K, d, d)),
            "velocities": (self.velocities, (K, d)),
            "accelerations": (self.accelerations, (K, d)),
            "durations": (self.durations, (K - 1,)),
        }
        for name, (value, shape) in expected.items():
            array = np.asarray(value, dtype=float)
            if array.shape != shape:
                raise ValueError(f"SPD.{name}: expected shape {shape}, got {array.shape}")
            if not np.all(np.isfinite(array)):
                raise ValueError(f"SPD.{name}: NaN or infinite value")
            object.__setattr__(self, name, array)
        if np.any(self.durations <= 0):
            raise ValueError(f"SPD.durations: interval {int(np.argmax(self.durations <= 0))} is not > 0 seconds")
        counts = np.asarray(self.member_counts)
        if counts.shape != (K,) or np.any(counts < 1) or np.any(counts != np.round(counts)):
            raise ValueError(f"SPD.member_counts: expected {K} positive integers, got {counts.tolist()}")
        object.__setattr__(self, "member_counts", counts.astype(np.int64))
        q0 = self.quaternion_start
        if q0 is not None:
            if int(q0) != q0 or not 0 <= int(q0) <= d - 4:
                raise ValueError(f"SPD.quaternion_start: expected an integer in 0..{d - 4} or None, got {q0!r}")
            object.__setattr__(self, "quaternion_start", int(q0))
        if not isinstance(self.metadata, dict):
            raise ValueError("SPD.metadata: expected a dict")

    @property
    def n_clusters(self) -> int:
        return int(self.means.shape[0])

    @property
    def n_dims(self) -> int:
        return int(self.means.shape[1])

    @property
    def knot_times(self) -> np.ndarray:
        """Reproduction time (s) at each cluster mean, shape (K,), starting at 0."""
        return np.concatenate(([0.0], np.cumsum(self.durations)))

    @property
    def duration(self) -> float:
        return float(np.sum(self.durations))

    def coefficients(self) -> np.ndarray:
        """Quintic coefficients of the K-1 intervals, shape (K-1, 6, d) (``klfd.quintic``)."""
        m, v, a = self.means, self.velocities, self.accelerations
        return quintic_coefficients(m[:-1], v[:-1], a[:-1], m[1:], v[1:], a[1:], self.durations)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at reproduction times ``t`` (n,) s,
        each (n, d), before quaternion renormalisation."""
        t = np.asarray(t, dtype=float)
        if self.n_clusters == 1:
            shape = (t.size, self.n_dims)
            return np.broadcast_to(self.means[0], shape).copy(), np.zeros(shape), np.zeros(shape)
        return evaluate_spline(self.knot_times, self.coefficients(), t)

    def reproduce(self, rate_hz: float | None = None, method: str | None = None) -> Trajectory:
        """The skill as a trajectory of quintics through the cluster means (§4.3),
        or covariance-aware (§4.3.1, ``klfd.covariance_reproduction``).

        Parameters
        ----------
        rate_hz : float, optional
            Samples per second; default the rate stored in ``metadata``
            (``reproduction_rate_hz``) or 100 Hz. The last sample is the last
            cluster mean exactly ("quintic").
        method : {"quintic", "covariance"}, optional
            Default: the learning configuration's ``reproduction`` in
            ``metadata``, else "quintic". "covariance" reproduces through the
            knot states that minimise jerk plus precision-weighted deviation
            (``LearningConfig.covariance_jerk_weight``).

        Returns
        -------
        klfd.Trajectory with t (n,) from 0 s, x, velocity, acceleration (n, d);
        quaternion components renormalised (with their derivatives).
        """
        config = self.metadata.get("config", {}) if isinstance(self.metadata.get("config"), dict) else {}
        method = config.get("reproduction", "quintic") if method is None else method
        if method == "covariance":
            from klfd.covariance_reproduction import DEFAULT_JERK_WEIGHT, covariance_aware_spd

            rho = float(config.get("covariance_jerk_weight", DEFAULT_JERK_WEIGHT))
            return covariance_aware_spd(self, rho).reproduce(rate_hz, method="quintic")
        if method != "quintic":
            raise ValueError(f"SPD.reproduce: method: expected 'quintic' or 'covariance', got {method!r}")
        if rate_hz is None:
            rate_hz = float(self.metadata.get("reproduction_rate_hz", DEFAULT_RATE_HZ))
        if not (rate_hz > 0 and np.isfinite(rate_hz)):
            raise ValueError(f"rate_hz: expected a positive number of samples per second, got {rate_hz!r}")
        total = self.duration
        if total * rate_hz > MAX_SAMPLES:
            raise ValueError(f"rate_hz: {rate_hz:g} samples per second over {total:g} s is more than "
                             f"{MAX_SAMPLES} samples")
        step = 1.0 / rate_hz
        t = np.arange(0.0, total, step)
        if t.size == 0 or total - t[-1] > 1e-9 * max(1.0, total):
            t = np.append(t, total)
        x, v, a = self.evaluate(t)
        if self.n_clusters > 1:
            last = self.n_clusters - 2
            end = evaluate_quintic(self.coefficients()[last:], np.zeros(1, dtype=np.intp), self.durations[-1:])
            x[-1], v[-1], a[-1] = end[0][0], end[1][0], end[2][0]
        q0 = self.quaternion_start
        if q0 is not None:
            part = slice(q0, q0 + 4)
            x[:, part], v[:, part], a[:, part] = normalize_with_derivatives(x[:, part], v[:, part], a[:, part])
        return Trajectory(t=t, x=x, velocity=v, acceleration=a)

    # ------------------------------------------------------------------ files

    def to_json_dict(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "n_dims": self.n_dims,
            "quaternion_start": self.quaternion_start,
            "means": self.means.tolist(),
            "covariances": self.covariances.tolist(),
            "velocities": self.velocities.tolist(),
            "accelerations": self.accelerations.tolist(),
            "durations": self.durations.tolist(),
            "member_counts": self.member_counts.tolist(),
            "metadata": self.metadata,
        }

    def save(self, path) -> Path:
        """Write the model as JSON to ``path`` (temporary file, then rename)."""
        path = Path(path)
        text = json.dumps(self.to_json_dict(), allow_nan=False, indent=1, default=_json_value)
        return write_text(path, text + "\n")

    @classmethod
    def load(cls, path) -> SPD:
        """Read a model written by :meth:`save`.

        Raises
        ------
        klfd.errors.ModelFormatError
            Unreadable or malformed file, wrong format, unknown version, or a
            field of the wrong shape; the message names the file and field.
        """
        path = Path(path)
        document = read_json(path, "SPD model", ModelFormatError)
        return cls.from_json_dict(document, source=str(path))

    @classmethod
    def from_json_dict(cls, document, source: str = "SPD model") -> SPD:
        check_header(document, source, FORMAT, VERSION)
        fields = {}
        for name in ("means", "covariances", "velocities", "accelerations", "durations", "member_counts"):
            if name not in document:
                raise ModelFormatError(f"{source}: field {name!r} is missing")
            try:
                fields[name] = np.array(document[name], dtype=float)
            except (TypeError, ValueError):
                raise ModelFormatError(f"{source}: field {name!r}: expected a rectangular array of numbers") from None
        means = fields["means"]
        if means.ndim != 2 or means.shape[0] < 1:
            raise ModelFormatError(f"{source}: field 'means': expected a non-empty K×d array, got shape {means.shape}")
        K, d = means.shape
        if document.get("n_dims", d) != d:
            raise ModelFormatError(f"{source}: field 'n_dims': says {document.get('n_dims')!r} but "
                                   f"'means' has {d} columns")
        shapes = {"covariances": (K, d, d), "velocities": (K, d), "accelerations": (K, d), "durations": (K - 1,),
                  "member_counts": (K,)}
        for name, shape in shapes.items():
            if name == "durations" and K == 1 and fields[name].size == 0:
                fields[name] = np.zeros(0)
            if fields[name].shape != shape:
                raise ModelFormatError(f"{source}: field {name!r}: expected shape {shape}, got {fields[name].shape}")
        metadata = document.get("metadata", {})
        if not isinstance(metadata, dict):
            raise ModelFormatError(f"{source}: field 'metadata': expected an object")
        q0 = document.get("quaternion_start")
        if q0 is not None and not isinstance(q0, int):
            raise ModelFormatError(f"{source}: field 'quaternion_start': expected an integer or null, got {q0!r}")
        _check_bounds(fields, q0, source)
        try:
            return cls(quaternion_start=q0, metadata=metadata, **fields)
        except ValueError as error:
            field_name = str(error).split(":")[0].removeprefix("SPD.")
            raise ModelFormatError(f"{source}: field {field_name!r}: {str(error).split(': ', 1)[-1]}") from None


def _check_bounds(fields: dict, quaternion_start, source: str) -> None:
    """The physical bounds of a model file (``klfd.model_bounds``), each
    failure a ModelFormatError naming ``source`` and the field."""
    check_magnitudes(source, fields, {"means": MAX_MAGNITUDE, "velocities": MAX_MAGNITUDE,
                                      "accelerations": MAX_MAGNITUDE, "covariances": MAX_MAGNITUDE**2})
    durations = fields["durations"]
    if durations.size and np.all(np.isfinite(durations)):
        if np.any(durations < MIN_INTERVAL_SECONDS):
            index = int(np.argmax(durations < MIN_INTERVAL_SECONDS))
            raise ModelFormatError(f"{source}: field 'durations': interval {index} is {durations[index]:g} s, "
                                   f"expected at least {MIN_INTERVAL_SECONDS:g} s")
        if durations.sum() > MAX_SKILL_SECONDS:
            raise ModelFormatError(f"{source}: field 'durations': {durations.sum():g} s in all, "
                                   f"expected at most {MAX_SKILL_SECONDS:g} s")
    if isinstance(quaternion_start, int) and 0 <= quaternion_start <= fields["means"].shape[1] - 4:
        check_unit_quaternions(source, "means", fields["means"][:, quaternion_start:quaternion_start + 4],
                               quaternion_start)
