"""Gaussian smoothing specified by a cut-off frequency, and smoothed derivatives
(paper §4.1 and §5.2.2: "filtered using a Gaussian filter with the cut-off
frequency chosen as 2Hz").

The cut-off
-----------
A Gaussian kernel of standard deviation σ (seconds) has the frequency response
``H(f) = exp(-2 π² σ² f²)``. The cut-off ``f_c`` is taken as its −3 dB point,
``H(f_c) = 1/√2``, which gives

    σ = sqrt(ln 2) / (2 π f_c)  ≈  0.1325 / f_c  seconds.

At 2 Hz that is σ ≈ 66 ms, about 16 samples at 240 Hz. (The paper does not say
which point of the response it calls the cut-off; −3 dB is the usual one.)

Sampling
--------
The kernel is applied over the sample index with σ in samples =
σ / (median sample interval), so the filter is correct for any sample rate.
Sample times may be slightly irregular (recorded clocks jitter): smoothing on
the index with the median interval treats the signal as uniformly sampled at
that interval, and derivatives are then taken against the real times with
second-order finite differences (``numpy.gradient`` with the time vector),
so velocities and accelerations stay in units per second even when intervals
vary.

Edges
-----
Samples beyond the ends repeat the end sample (``edge_mode="nearest"``, as in
``scipy.ndimage``). This suits demonstrations that start and end at rest. The
other ``scipy.ndimage`` modes ("reflect", "mirror") can be chosen; a segment
much shorter than the kernel (a few σ) is flattened towards its mean either way.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import gaussian_filter1d

EDGE_MODES = ("nearest", "reflect", "mirror")

#: σ (seconds) = SIGMA_TIMES_CUTOFF / cut-off (Hz), the −3 dB relation.
SIGMA_TIMES_CUTOFF = math.sqrt(math.log(2.0)) / (2.0 * math.pi)


def sigma_seconds(cutoff_hz: float) -> float:
    """Standard deviation (s) of the Gaussian whose response is −3 dB at ``cutoff_hz``."""
    if not (cutoff_hz > 0 and math.isfinite(cutoff_hz)):
        raise ValueError(f"cutoff_hz: expected a positive finite frequency in Hz, got {cutoff_hz!r}")
    return SIGMA_TIMES_CUTOFF / cutoff_hz


def cutoff_hz_for_sigma(sigma_s: float) -> float:
    """Inverse of :func:`sigma_seconds`: the −3 dB frequency (Hz) of a Gaussian of σ seconds."""
    return SIGMA_TIMES_CUTOFF / sigma_s


def sigma_samples(t: np.ndarray, cutoff_hz: float) -> float:
    """σ in samples for times ``t`` (n,) seconds: σ seconds / median sample interval."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t: expected at least two sample times, got shape {t.shape}")
    step = float(np.median(np.diff(t)))
    if not step > 0:
        raise ValueError("t: sample times must increase")
    return sigma_seconds(cutoff_hz) / step


def _check(t, x) -> tuple[np.ndarray, np.ndarray, bool]:
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    one_d = x.ndim == 1
    if one_d:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise ValueError(f"x: expected shape (n,) or (n, d) with n = {t.shape[0]}, got {np.shape(x)}")
    return t, x, one_d


def gaussian_smooth(t, x, cutoff_hz: float = 2.0, edge_mode: str = "nearest") -> np.ndarray:
    """Low-pass ``x`` with a Gaussian whose −3 dB point is ``cutoff_hz``.

    Parameters
    ----------
    t : array-like, shape (n,)
        Sample times, seconds, increasing (n ≥ 2).
    x : array-like, shape (n,) or (n, d)
        Samples; each column is filtered independently.
    cutoff_hz : float
        Cut-off frequency in Hz (the paper uses 2 Hz).
    edge_mode : {"nearest", "reflect", "mirror"}
        How samples beyond the ends are filled (module docstring).

    Returns
    -------
    ndarray, same shape as ``x``.
    """
    if edge_mode not in EDGE_MODES:
        raise ValueError(f"edge_mode: expected one of {EDGE_MODES}, got {edge_mode!r}")
    t, x2, one_d = _check(t, x)
    sigma = sigma_samples(t, cutoff_hz)
    smoothed = gaussian_filter1d(x2, sigma, axis=0, mode=edge_mode, truncate=4.0)
    return smoothed[:, 0] if one_d else smoothed


def time_derivative(t, x) -> np.ndarray:
    """d x / d t by second-order central differences on possibly uneven times
    (one-sided at the ends). ``t`` (n,), ``x`` (n, ...) -> same shape as ``x``."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 2:
        return np.zeros_like(x)
    return np.gradient(x, t, axis=0, edge_order=1 if t.size < 3 else 2)


def smoothed_derivatives(t, x, cutoff_hz: float = 2.0, edge_mode: str = "nearest"):
    """Smoothed positions with their first and second time derivatives (§4.1).

    ``x_s = gaussian_smooth(t, x)``; ``v = d x_s / d t``; ``a = d v / d t``,
    the derivatives taken against the real sample times (module docstring).

    Parameters
    ----------
    t : array-like, shape (n,)
        Seconds, increasing, n ≥ 2.
    x : array-like, shape (n,) or (n, d)
    cutoff_hz, edge_mode : as for :func:`gaussian_smooth`.

    Returns
    -------
    x_s, v, a : ndarray, each the shape of ``x``; units of x, per s, per s².
    """
    t = np.asarray(t, dtype=float)
    x_s = gaussian_smooth(t, x, cutoff_hz, edge_mode)
    v = time_derivative(t, x_s)
    a = time_derivative(t, v)
    return x_s, v, a
