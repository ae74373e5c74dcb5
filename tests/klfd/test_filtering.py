"""Gaussian smoothing by cut-off frequency and smoothed derivatives (§4.1, §5.2.2)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from klfd.filtering import (
    cutoff_hz_for_sigma,
    gaussian_smooth,
    sigma_samples,
    sigma_seconds,
    smoothed_derivatives,
)


def _amplitude_after_filter(frequency_hz, rate_hz, cutoff_hz=2.0, seconds=20.0):
    t = np.arange(int(seconds * rate_hz)) / rate_hz
    x = np.sin(2 * np.pi * frequency_hz * t)
    y = gaussian_smooth(t, x, cutoff_hz)
    middle = slice(len(t) // 4, 3 * len(t) // 4)
    return float(np.max(np.abs(y[middle])))


@pytest.mark.parametrize("rate_hz", [60.0, 240.0, 1000.0])
def test_response_at_the_cutoff_is_minus_3_db_at_any_sample_rate(rate_hz):
    assert _amplitude_after_filter(2.0, rate_hz) == pytest.approx(1 / math.sqrt(2), rel=0.01)


def test_sigma_of_2_hz_is_about_66_ms_and_16_samples_at_240_hz():
    assert sigma_seconds(2.0) == pytest.approx(math.sqrt(math.log(2)) / (4 * math.pi))
    assert sigma_seconds(2.0) == pytest.approx(0.0663, abs=1e-4)
    assert sigma_samples(np.arange(100) / 240.0, 2.0) == pytest.approx(15.9, abs=0.05)
    assert cutoff_hz_for_sigma(sigma_seconds(3.5)) == pytest.approx(3.5)


def test_low_frequencies_pass_and_high_frequencies_are_removed():
    assert _amplitude_after_filter(0.2, 240.0) > 0.99
    assert _amplitude_after_filter(10.0, 240.0) < 1e-3


def test_sigma_follows_the_median_interval_not_the_mean():
    t = np.concatenate([np.arange(100) / 100.0, [5.0]])  # one long gap
    assert sigma_samples(t, 2.0) == pytest.approx(sigma_seconds(2.0) * 100.0)


def test_derivatives_of_a_slow_sine_are_cosine_and_minus_sine_in_units_per_second():
    rate = 240.0
    t = np.arange(int(6 * rate)) / rate
    omega = 2 * np.pi * 0.3
    x = np.sin(omega * t)
    x_s, v, a = smoothed_derivatives(t, x, 2.0)
    inner = slice(200, -200)
    gain = math.exp(-2 * math.pi**2 * sigma_seconds(2.0) ** 2 * 0.3**2)
    assert np.max(np.abs(x_s[inner] - gain * x[inner])) < 1e-4
    assert np.max(np.abs(v[inner] - gain * omega * np.cos(omega * t[inner]))) < 1e-3
    assert np.max(np.abs(a[inner] + gain * omega**2 * np.sin(omega * t[inner]))) < 1e-2


def test_uneven_sample_times_give_the_same_derivatives_as_even_ones():
    rng = np.random.default_rng(3)
    rate = 240.0
    t = np.arange(int(6 * rate)) / rate
    jittered = t + rng.uniform(-0.2, 0.2, t.size) / rate
    omega = 2 * np.pi * 0.3
    _, v_even, a_even = smoothed_derivatives(t, np.sin(omega * t), 2.0)
    _, v_jit, a_jit = smoothed_derivatives(jittered, np.sin(omega * jittered), 2.0)
    inner = slice(200, -200)
    truth_v = omega * np.cos(omega * jittered[inner])
    assert np.max(np.abs(v_jit[inner] - truth_v)) < 0.02 * omega
    assert np.max(np.abs(v_even[inner] - omega * np.cos(omega * t[inner]))) < 0.01 * omega
    assert np.max(np.abs(a_jit[inner] + omega**2 * np.sin(omega * jittered[inner]))) < 0.2 * omega**2
    assert np.max(np.abs(a_even[inner] + omega**2 * np.sin(omega * t[inner]))) < 0.02 * omega**2


def test_noise_is_removed_from_derivatives():
    rng = np.random.default_rng(1)
    t = np.arange(2400) / 240.0
    x = 0.2 * t[:, None] * np.ones((1, 3)) + rng.normal(scale=1e-3, size=(2400, 3))
    _, v, a = smoothed_derivatives(t, x, 2.0)
    inner = slice(100, -100)
    assert np.max(np.abs(v[inner] - 0.2)) < 0.01
    assert np.max(np.abs(a[inner])) < 0.5


def test_nearest_edges_keep_a_signal_at_rest_at_rest():
    t = np.arange(500) / 240.0
    x = np.full((500, 2), 3.0)
    x_s, v, a = smoothed_derivatives(t, x, 2.0)
    np.testing.assert_allclose(x_s, 3.0)
    np.testing.assert_allclose(v, 0.0, atol=1e-9)
    np.testing.assert_allclose(a, 0.0, atol=1e-6)


def test_nearest_edges_keep_a_straight_line_straight_up_to_the_last_sample():
    t = np.arange(300) / 240.0
    x = np.column_stack([0.5 + 0.2 * t, -0.1 * t])
    x_s, v, a = smoothed_derivatives(t, x, 2.0)
    np.testing.assert_allclose(x_s, x, atol=1e-12)
    np.testing.assert_allclose(v, [[0.2, -0.1]] * 300, atol=1e-9)
    np.testing.assert_allclose(a, 0.0, atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 60), st.floats(0.5, 20.0))
def test_smoothing_is_linear_and_keeps_constants_on_uneven_times(n, cutoff):
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.5, 1.5, n)) / 100.0
    x, y = rng.normal(size=(2, n, 2))
    smooth = lambda signal: gaussian_smooth(t, signal, cutoff)  # noqa: E731
    assert smooth(x).shape == x.shape
    np.testing.assert_allclose(smooth(2.0 * x - y), 2.0 * smooth(x) - smooth(y), atol=1e-9)
    np.testing.assert_allclose(smooth(np.full((n, 2), 4.0)), 4.0, atol=1e-9)


def test_on_even_samples_the_interior_is_the_plain_gaussian_filter():
    from scipy.ndimage import gaussian_filter1d

    rng = np.random.default_rng(5)
    t = np.arange(1000) / 240.0
    x = rng.normal(size=(1000, 3))
    plain = gaussian_filter1d(x, sigma_samples(t, 2.0), axis=0, mode="nearest")
    np.testing.assert_allclose(gaussian_smooth(t, x, 2.0)[100:-100], plain[100:-100], atol=1e-9)


def test_one_dimensional_input_gives_one_dimensional_output():
    t = np.arange(50) / 100.0
    assert gaussian_smooth(t, np.sin(t), 2.0).shape == (50,)
    assert all(part.shape == (50,) for part in smoothed_derivatives(t, np.sin(t), 2.0))


@pytest.mark.parametrize("cutoff", [0.0, -1.0, math.inf, math.nan])
def test_a_cutoff_that_is_not_a_positive_frequency_is_rejected(cutoff):
    with pytest.raises(ValueError, match="cutoff_hz"):
        gaussian_smooth(np.arange(10) / 10.0, np.zeros(10), cutoff)


def test_mismatched_lengths_are_rejected():
    with pytest.raises(ValueError, match="x: expected shape"):
        gaussian_smooth(np.arange(10) / 10.0, np.zeros((9, 2)), 2.0)


@pytest.mark.parametrize("n, sigma", [(5, 16.0), (300, 2.0), (2400, 15.9)])
def test_the_fft_filter_is_scipy_s_nearest_gaussian_filter(n, sigma):
    from scipy.ndimage import gaussian_filter1d

    from klfd.filtering import gaussian_filter_nearest

    y = np.random.default_rng(n).normal(size=(n, 3)) + 100.0
    np.testing.assert_allclose(gaussian_filter_nearest(y, sigma), gaussian_filter1d(y, sigma, axis=0, mode="nearest"),
                               atol=1e-12)


@pytest.mark.parametrize("n, sigma", [(1, 2.0), (2, 0.3), (5, 16.0), (30, 3.3), (300, 2.0)])
def test_the_direct_filter_of_tiny_inputs_is_scipy_s_bit_for_bit(n, sigma):
    from scipy.ndimage import gaussian_filter1d

    from klfd.filtering import _correlate_symmetric

    y = np.random.default_rng(n).normal(size=(n, 4))
    radius = int(4.0 * sigma + 0.5)
    padded = np.pad(y, ((radius, radius), (0, 0)), mode="edge")
    assert np.array_equal(_correlate_symmetric(padded, sigma, radius),
                          gaussian_filter1d(y, sigma, axis=0, mode="nearest"))


def test_clock_offsets_do_not_spoil_derivatives():
    t = np.arange(2400) / 240.0
    x = np.column_stack([np.sin(t), 500.0 + 0.1 * t])
    _, v_plain, a_plain = smoothed_derivatives(t, x, 2.0)
    _, v_epoch, a_epoch = smoothed_derivatives(t + 1.7e9, x, 2.0)
    np.testing.assert_allclose(v_epoch, v_plain, atol=1e-4)
    np.testing.assert_allclose(a_epoch, a_plain, atol=1e-2)


def test_the_fft_length_is_scipy_s_fast_real_length():
    from scipy.fft import next_fast_len

    from klfd.filtering import _five_smooth_length

    assert [_five_smooth_length(n) for n in range(1, 3000)] == [next_fast_len(n, real=True) for n in range(1, 3000)]


def test_the_fft_convolution_is_scipy_s_bit_for_bit():
    from scipy.signal import fftconvolve

    from klfd.filtering import _fft_convolve_valid

    rng = np.random.default_rng(3)
    padded, kernel = rng.normal(size=(2131, 4)), rng.uniform(size=129)
    assert np.array_equal(_fft_convolve_valid(padded, kernel),
                          fftconvolve(padded, kernel[:, None], mode="valid", axes=0))


def test_the_median_sample_interval_is_numpy_s_median():
    from klfd.filtering import _median

    rng = np.random.default_rng(8)
    for n in range(1, 60):
        values = rng.normal(size=n) * 10.0 ** rng.uniform(-6, 3)
        assert _median(values) == float(np.median(values))
    assert math.isnan(_median(np.array([1.0, np.nan, 2.0])))
