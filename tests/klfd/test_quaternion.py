"""x-y-z-w unit quaternions: sign continuity, the Markley average, normalisation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from klfd.quaternion import (
    average,
    continuity_signs,
    exp_map,
    log_map,
    make_continuous,
    multiply,
    normalize,
    normalize_with_derivatives,
)


def _slow_rotation(n, seed=0):
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, n)
    vectors = (np.column_stack([0.8 * np.sin(3 * s), 0.5 * s, -0.6 * np.cos(2 * s)])
               + rng.normal(scale=0.01, size=(n, 3)))
    return Rotation.from_rotvec(vectors).as_quat()  # x-y-z-w


def test_a_sign_flip_in_the_middle_of_a_sequence_is_undone():
    q = _slow_rotation(200)
    flipped = q.copy()
    flipped[80:150] *= -1.0
    np.testing.assert_allclose(make_continuous(flipped), q if q[0] @ flipped[0] > 0 else -q)
    assert np.all(np.einsum("ij,ij->i", make_continuous(flipped)[1:], make_continuous(flipped)[:-1]) > 0)


def test_a_reference_puts_whole_sequences_on_one_hemisphere():
    q = _slow_rotation(100)
    signs = continuity_signs(-q, reference=q[0])
    np.testing.assert_array_equal(signs, -np.ones(100))
    np.testing.assert_array_equal(continuity_signs(q, reference=q[0]), np.ones(100))


def test_the_average_of_one_rotation_with_random_signs_is_that_rotation():
    q = _slow_rotation(1)[0]
    members = np.array([q, -q, q, -q, -q])
    mean = average(members)
    assert abs(mean @ q) == pytest.approx(1.0)
    assert mean @ q < 0  # the members' majority hemisphere (three of five are -q)


def test_the_average_is_not_component_wise():
    q = _slow_rotation(1)[0]
    assert np.allclose(np.mean([q, -q], axis=0), 0.0)  # the naive mean fails
    assert abs(average(np.array([q, -q])) @ q) == pytest.approx(1.0)


def test_symmetric_rotations_about_one_axis_average_to_the_middle():
    angles = np.radians([10.0, 50.0, 90.0])
    q = Rotation.from_rotvec(np.outer(angles, [0.0, 0.0, 1.0])).as_quat()
    np.testing.assert_allclose(average(q), Rotation.from_rotvec([0, 0, np.radians(50.0)]).as_quat(), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 12), st.integers(0, 10_000))
def test_the_weighted_average_matches_scipy_and_ignores_signs(m, seed):
    rng = np.random.default_rng(seed)
    centre = Rotation.random(random_state=seed)
    members = (centre * Rotation.from_rotvec(rng.normal(scale=0.4, size=(m, 3)))).as_quat()
    weights = rng.uniform(0.1, 2.0, m)
    signs = rng.choice([-1.0, 1.0], size=(m, 1))
    ours = average(members * signs, weights)
    theirs = Rotation.from_quat(members).mean(weights=weights).as_quat()
    assert abs(ours @ theirs) == pytest.approx(1.0, abs=1e-9)
    assert np.linalg.norm(ours) == pytest.approx(1.0)


def test_bad_weights_are_rejected():
    q = _slow_rotation(3)
    with pytest.raises(ValueError, match="weights"):
        average(q, [1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="weights"):
        average(q, [0.0, 0.0, 0.0])


def test_normalisation_rejects_a_zero_quaternion():
    np.testing.assert_allclose(normalize([[0.0, 0.0, 0.0, 2.0]]), [[0.0, 0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match="zero quaternion"):
        normalize(np.zeros(4))


def test_renormalised_derivatives_are_the_derivatives_of_the_renormalised_path():
    t = np.linspace(0.0, 1.0, 2001)
    h = t[1] - t[0]
    q = np.column_stack([0.3 * np.sin(2 * t), 0.2 + t**2, -0.4 * t, 1.0 + 0.5 * np.cos(3 * t)])
    dq = np.gradient(q, h, axis=0, edge_order=2)
    ddq = np.gradient(dq, h, axis=0, edge_order=2)
    n, dn, ddn = normalize_with_derivatives(q, dq, ddq)
    inner = slice(10, -10)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_allclose(dn[inner], np.gradient(n, h, axis=0)[inner], atol=1e-5)
    np.testing.assert_allclose(ddn[inner], np.gradient(np.gradient(n, h, axis=0), h, axis=0)[inner], atol=1e-3)


def test_product_matches_scipy_and_log_exp_are_inverse():
    p, q = Rotation.random(2, random_state=4).as_quat()
    composed = Rotation.from_quat(p) * Rotation.from_quat(q)
    np.testing.assert_allclose(Rotation.from_quat(multiply(p, q)).as_matrix(), composed.as_matrix(), atol=1e-12)
    vectors = np.array([[0.1, -0.2, 0.3], [0.0, 0.0, 0.0], [1.0, 2.0, -0.5]])
    back = log_map(exp_map(vectors, q), q)
    np.testing.assert_allclose(back, vectors, atol=1e-12)
    relative = Rotation.from_quat(q).inv() * Rotation.from_quat(p)
    np.testing.assert_allclose(log_map(p, q), relative.as_rotvec(), atol=1e-12)
