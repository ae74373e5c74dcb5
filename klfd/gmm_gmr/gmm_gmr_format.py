"""Options and model file of the GMM+GMR baseline (``klfd.GMMGMR``).

The options are checked in one place, for the constructor and for files.
The file is versioned JSON, ``{"format": "klfd.gmm_gmr", "version": 1, ...}``:
:meth:`klfd.GMMGMR.save` writes it; :func:`read_document` checks it field
by field, so a bad file fails with a message that names the file and the
field. Fields of version 1 (arrays as nested lists, time first):

- ``options``: the constructor options (``DEFAULT_OPTIONS`` keys);
- ``priors`` (K,), ``means`` (K, 1+d), ``covariances`` (K, 1+d, 1+d),
  symmetric positive definite;
- ``aligned_times`` (m,), ``aligned_states`` (N, m, d), ``reference_index``;
- ``log_likelihoods`` (n_iter+1,), ``n_iter``, ``converged``.
"""

from __future__ import annotations

import numpy as np

from klfd.errors import ModelFormatError
from klfd.gmm_gmr.gaussian_mixture import INITIALISATIONS
from klfd.model_bounds import (
    MAX_MAGNITUDE,
    MAX_SKILL_SECONDS,
    MIN_MIXTURE_QUATERNION_NORM,
    check_magnitudes,
    check_unit_quaternions,
)
from klfd.versioned_documents import check_header

FORMAT = "klfd.gmm_gmr"
VERSION = 1
GMR_COVARIANCES = ("mixture", "calinon2007")
DEFAULT_OPTIONS = {
    "n_components": 10,
    "seed": 0,
    "reg_covar": 1e-6,
    "max_iter": 200,
    "tol": 1e-4,
    "init": "kmeans",
    "quaternion_start": None,
    "gmr_covariance": "mixture",
}


def checked_options(options: dict) -> dict:
    """Validated copy of the options; ValueError names the bad one."""
    unknown = sorted(set(options) - set(DEFAULT_OPTIONS))
    if unknown:
        raise ValueError(f"GMMGMR: unknown option {unknown[0]!r}; expected one of {sorted(DEFAULT_OPTIONS)}")
    merged = {**DEFAULT_OPTIONS, **options}

    def integer(name: str, low: int) -> None:
        value = merged[name]
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"GMMGMR: option {name!r} must be an integer >= {low}, got {value!r}")
        merged[name] = int(value)

    def number(name: str) -> None:
        value = merged[name]
        if (isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer))
                or not np.isfinite(value) or value < 0):
            raise ValueError(f"GMMGMR: option {name!r} must be a finite number >= 0, got {value!r}")
        merged[name] = float(value)

    integer("n_components", 1)
    integer("seed", 0)
    integer("max_iter", 0)
    number("reg_covar")
    number("tol")
    if merged["quaternion_start"] is not None:
        integer("quaternion_start", 0)
    for name, choices in (("init", INITIALISATIONS), ("gmr_covariance", GMR_COVARIANCES)):
        if merged[name] not in choices:
            raise ValueError(f"GMMGMR: option {name!r} must be one of {choices}, got {merged[name]!r}")
    return merged


FIELDS = (
    "format",
    "version",
    "options",
    "reference_index",
    "aligned_times",
    "aligned_states",
    "priors",
    "means",
    "covariances",
    "log_likelihoods",
    "n_iter",
    "converged",
)


def _array(document: dict, name: str, ndim: int, source: str) -> np.ndarray:
    try:
        array = np.array(document[name], dtype=float)
    except (TypeError, ValueError):
        raise ModelFormatError(f"{source}: field {name!r}: expected a {ndim}-D array of numbers") from None
    if array.ndim != ndim or 0 in array.shape:
        raise ModelFormatError(f"{source}: field {name!r}: expected a non-empty {ndim}-D array, "
                               f"got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ModelFormatError(f"{source}: field {name!r}: contains NaN or infinite values")
    return array


def _expect_shape(name: str, array: np.ndarray, shape: tuple, source: str) -> None:
    if array.shape != shape:
        raise ModelFormatError(f"{source}: field {name!r}: expected shape {shape}, got {array.shape}")


def _integer(document: dict, name: str, low: int, high: int | None, source: str) -> int:
    value = document[name]
    if isinstance(value, bool) or not isinstance(value, int) or value < low or (high is not None and value > high):
        bound = f"in {low}..{high}" if high is not None else f">= {low}"
        raise ModelFormatError(f"{source}: field {name!r}: expected an integer {bound}, got {value!r}")
    return value


def read_document(document, source: str) -> tuple[dict, dict]:
    """Check a parsed model document and return ``(options, fitted)``.

    ``fitted`` holds the arrays and counters under the names of the fields;
    ``source`` (the file name) starts every error message.
    """
    check_header(document, source, FORMAT, VERSION)
    missing = [name for name in FIELDS if name not in document]
    if missing:
        raise ModelFormatError(f"{source}: field {missing[0]!r} is missing")
    unknown = sorted(set(document) - set(FIELDS))
    if unknown:
        raise ModelFormatError(f"{source}: field {unknown[0]!r} is not part of version {VERSION}")
    if not isinstance(document["options"], dict):
        raise ModelFormatError(f"{source}: field 'options': expected an object")
    try:
        options = checked_options(document["options"])
    except ValueError as error:
        raise ModelFormatError(f"{source}: field 'options': {error}") from None

    priors = _array(document, "priors", 1, source)
    means = _array(document, "means", 2, source)
    covariances = _array(document, "covariances", 3, source)
    times = _array(document, "aligned_times", 1, source)
    states = _array(document, "aligned_states", 3, source)
    log_likelihoods = _array(document, "log_likelihoods", 1, source)
    K = options["n_components"]
    n_demos, m, d = states.shape
    _expect_shape("priors", priors, (K,), source)
    _expect_shape("means", means, (K, 1 + d), source)
    _expect_shape("covariances", covariances, (K, 1 + d, 1 + d), source)
    _expect_shape("aligned_times", times, (m,), source)
    if np.any(priors < 0) or abs(priors.sum() - 1.0) > 1e-6:
        raise ModelFormatError(f"{source}: field 'priors': expected non-negative weights summing to 1")
    if not np.allclose(covariances, np.swapaxes(covariances, 1, 2), rtol=1e-9, atol=1e-12):
        raise ModelFormatError(f"{source}: field 'covariances': expected symmetric matrices")
    try:
        np.linalg.cholesky(covariances)
    except np.linalg.LinAlgError:
        raise ModelFormatError(f"{source}: field 'covariances': expected positive definite matrices") from None
    if np.any(np.diff(times) <= 0):
        raise ModelFormatError(f"{source}: field 'aligned_times': expected increasing times")
    if times[0] < 0 or times[-1] > MAX_SKILL_SECONDS:
        raise ModelFormatError(f"{source}: field 'aligned_times': from {times[0]:g} to {times[-1]:g} s, expected "
                               f"times in 0..{MAX_SKILL_SECONDS:g} s")
    check_magnitudes(source, {"means": means[:, 1:], "aligned_states": states, "covariances": covariances},
                     {"means": MAX_MAGNITUDE, "aligned_states": MAX_MAGNITUDE, "covariances": MAX_MAGNITUDE**2})
    start = options["quaternion_start"]
    if start is not None and start + 4 > d:
        raise ModelFormatError(f"{source}: field 'options': quaternion_start = {start} needs 4 of the d = "
                               f"{d} state components")
    if start is not None:
        check_unit_quaternions(source, "means", means[:, 1 + start:5 + start], 1 + start,
                               minimum=MIN_MIXTURE_QUATERNION_NORM)
    n_iter = _integer(document, "n_iter", 0, None, source)
    _expect_shape("log_likelihoods", log_likelihoods, (n_iter + 1,), source)
    if not isinstance(document["converged"], bool):
        raise ModelFormatError(f"{source}: field 'converged': expected true or false, got {document['converged']!r}")
    fitted = {
        "aligned_times": times,
        "aligned_states": states,
        "reference_index": _integer(document, "reference_index", 0, n_demos - 1, source),
        "priors": priors,
        "means": means,
        "covariances": covariances,
        "log_likelihoods": log_likelihoods,
        "n_iter": n_iter,
        "converged": document["converged"],
    }
    return options, fitted
