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
Sample times may be irregular (recorded clocks jitter). Smoothing over the
index averages neighbouring samples, so the smoothed point ``x̄_i`` belongs to
the equally smoothed time ``t̄_i`` rather than to ``t_i``. Hence the times are
smoothed with the same kernel, derivatives are taken against ``t̄`` with
second-order finite differences (``numpy.gradient``), and every value is
moved back to its own sample time by a second-order Taylor step,
``x(t_i) = x̄_i + v̄_i δ_i + ½ ā_i δ_i²`` with ``δ_i = t_i − t̄_i`` (and
``v(t_i) = v̄_i + ā_i δ_i``). On evenly spaced samples ``δ = 0`` away from the
ends and this is the plain Gaussian filter.

Edges
-----
Samples beyond the ends repeat the end sample (mode ``"nearest"`` of
``scipy.ndimage``). This flattens positions and times alike near the ends, so
the Taylor step above puts a straight line (constant velocity) back exactly,
up to the last sample, and a signal at rest stays at rest. (Mirroring modes
were rejected: they fold the times back on themselves, so on segments shorter
than the kernel the smoothed times collapse and derivatives blow up.) A
segment much shorter than the kernel (a few σ) keeps only its linear trend.
"""

from __future__ import annotations

import math

import numpy as np

#: σ (seconds) = SIGMA_TIMES_CUTOFF / cut-off (Hz), the −3 dB relation.
PAPER_CUTOFF_HZ = 2.0
"""The paper's cut-off (§5.2.2: "a Gaussian filter with the cut-off frequency
chosen as 2Hz"), Hz; the default of ``klfd.LearningConfig.cutoff_hz``."""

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
    step = _median(np.diff(t))
    if not step > 0:
        raise ValueError("t: sample times must increase")
    return sigma_seconds(cutoff_hz) / step


def _median(values: np.ndarray) -> float:
    """``float(np.median(values))`` of a 1-D float array, the same number, without
    the first ``np.median`` of a process importing ``numpy.ma`` (``docs/cold-start.md``)."""
    n = values.size
    middle = n // 2
    if n == 0 or np.isnan(values).any():
        return math.nan
    if n % 2:
        return float(np.partition(values, middle)[middle])
    part = np.partition(values, (middle - 1, middle))
    return float((part[middle - 1] + part[middle]) / 2.0)


def _check(t, x) -> tuple[np.ndarray, np.ndarray, bool]:
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    one_d = x.ndim == 1
    if one_d:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise ValueError(f"x: expected shape (n,) or (n, d) with n = {t.shape[0]}, got {np.shape(x)}")
    return t, x, one_d


def gaussian_filter_nearest(y: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian filter of the columns of ``y`` (n, m), σ in samples, kernel
    truncated at 4σ, ends extended with the end samples.

    The same filter as ``scipy.ndimage.gaussian_filter1d(y, sigma, axis=0,
    mode="nearest")``, in numpy alone (importing ``scipy.ndimage`` and
    ``scipy.signal`` cost a command about a CPU second: ``docs/cold-start.md``).
    It is computed by FFT convolution as ``scipy.signal.fftconvolve`` does,
    several times faster than direct correlation at the kernel widths used
    here (about 130 taps for 2 Hz at 240 Hz); tiny inputs are correlated
    directly as ``scipy.ndimage`` does. Both give scipy's numbers bit for bit
    (``tests/klfd/test_filtering.py``). Columns are centred first so rounding
    stays relative to their spread, not to their offset (clock times, pixel
    positions).
    """
    radius = int(4.0 * sigma + 0.5)
    centre = y.mean(axis=0)
    padded = np.pad(y - centre, ((radius, radius), (0, 0)), mode="edge")
    if y.shape[0] * radius < 4096:  # tiny inputs: direct correlation is cheaper
        return _correlate_symmetric(padded, sigma, radius) + centre
    offsets = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (offsets / sigma) ** 2)
    kernel /= kernel.sum()
    return _fft_convolve_valid(padded, kernel) + centre


def _correlate_symmetric(padded: np.ndarray, sigma: float, radius: int) -> np.ndarray:
    """``scipy.ndimage.gaussian_filter1d`` on the rows inside ``padded``
    (n + 2 radius, m), its kernel and its order of operations: the centre
    tap, then the pairs of taps from the outermost in. Returns (n, m)."""
    offsets = np.arange(-radius, radius + 1)
    weights = np.exp(-0.5 / (sigma * sigma) * offsets ** 2)
    weights = weights / weights.sum()
    n = padded.shape[0] - 2 * radius
    out = padded[radius:radius + n] * weights[radius]
    for j in range(radius, 0, -1):
        out += (padded[radius - j:radius - j + n] + padded[radius + j:radius + j + n]) * weights[radius + j]
    return out


def _fft_convolve_valid(padded: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """``scipy.signal.fftconvolve(padded, kernel[:, None], mode="valid", axes=0)``:
    ``padded`` (N, m) convolved along axis 0 with ``kernel`` (K,), K ≤ N,
    giving (N − K + 1, m)."""
    full = padded.shape[0] + kernel.size - 1
    length = _five_smooth_length(full)
    spectrum = np.fft.rfft(padded, length, axis=0) * np.fft.rfft(kernel, length)[:, None]
    start = kernel.size - 1
    return np.fft.irfft(spectrum, length, axis=0)[start:padded.shape[0]]


def _five_smooth_length(target: int) -> int:
    """The smallest n ≥ ``target`` whose prime factors are 2, 3 and 5 (a fast
    real FFT length, ``scipy.fft.next_fast_len(target, real=True)``)."""
    n = max(int(target), 1)
    while True:
        rest = n
        for prime in (2, 3, 5):
            while rest % prime == 0:
                rest //= prime
        if rest == 1:
            return n
        n += 1


def _smooth_in_time(t, x, cutoff_hz):
    """Smoothed values, velocities and accelerations at the sample times (module docstring)."""
    sigma = sigma_samples(t, cutoff_hz)
    elapsed = t - t[0]  # clock offsets (epoch times) would cost resolution
    both = gaussian_filter_nearest(np.column_stack([elapsed, x]), sigma)
    elapsed_bar, x_bar = both[:, 0], both[:, 1:]
    v_bar = time_derivative(elapsed_bar, x_bar)
    a_bar = time_derivative(elapsed_bar, v_bar)
    delta = (elapsed - elapsed_bar)[:, None]
    return x_bar + delta * (v_bar + 0.5 * delta * a_bar), v_bar + delta * a_bar, a_bar


def gaussian_smooth(t, x, cutoff_hz: float) -> np.ndarray:
    """Low-pass ``x`` with a Gaussian whose −3 dB point is ``cutoff_hz``.

    Parameters
    ----------
    t : array-like, shape (n,)
        Sample times, seconds, increasing (n ≥ 2).
    x : array-like, shape (n,) or (n, d)
        Samples; each column is filtered independently.
    cutoff_hz : float
        Cut-off frequency in Hz (the paper uses :data:`PAPER_CUTOFF_HZ`).

    Returns
    -------
    ndarray, same shape as ``x``: the smoothed signal at the times ``t``.
    """
    t, x2, one_d = _check(t, x)
    smoothed = _smooth_in_time(t, x2, cutoff_hz)[0]
    return smoothed[:, 0] if one_d else smoothed


def time_derivative(t, x) -> np.ndarray:
    """d x / d t by second-order central differences on possibly uneven times
    (one-sided at the ends). ``t`` (n,), ``x`` (n, ...) -> same shape as ``x``."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 2:
        return np.zeros_like(x)
    return np.gradient(x, t, axis=0, edge_order=1 if t.size < 3 else 2)


def smoothed_derivatives(t, x, cutoff_hz: float):
    """Smoothed positions with their first and second time derivatives (§4.1).

    Positions, times and their derivatives are smoothed and evaluated at the
    sample times as the module docstring describes; on even samples this is
    ``x_s = G * x``, ``v = d x_s/dt``, ``a = d v/dt``.

    Parameters
    ----------
    t : array-like, shape (n,)
        Seconds, increasing, n ≥ 2.
    x : array-like, shape (n,) or (n, d)
    cutoff_hz : as for :func:`gaussian_smooth`.

    Returns
    -------
    x_s, v, a : ndarray, each the shape of ``x``; units of x, per s, per s².
    """
    t, x2, one_d = _check(t, x)
    x_s, v, a = _smooth_in_time(t, x2, cutoff_hz)
    if one_d:
        return x_s[:, 0], v[:, 0], a[:, 0]
    return x_s, v, a
