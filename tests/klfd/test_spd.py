"""The SPD model: reproduction by quintics through the cluster means (§4.3), and its file."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from klfd.errors import ModelFormatError
from klfd.spd.model import SPD


def _spd(K=4, d=3, seed=0, quaternion_start=None):
    rng = np.random.default_rng(seed)
    means = rng.normal(size=(K, d))
    if quaternion_start is not None:
        means[:, quaternion_start : quaternion_start + 4] = Rotation.from_rotvec(
            np.outer(np.linspace(0, 1.5, K), [0.2, 1.0, -0.3])
        ).as_quat()
    covariances = np.stack([np.eye(d) * (k + 1) * 1e-3 for k in range(K)])
    return SPD(
        means=means,
        covariances=covariances,
        velocities=rng.normal(scale=0.3, size=(K, d)),
        accelerations=rng.normal(scale=0.3, size=(K, d)),
        durations=rng.uniform(0.5, 2.0, K - 1),
        member_counts=np.arange(1, K + 1),
        quaternion_start=quaternion_start,
        metadata={"note": "test", "reproduction_rate_hz": 50.0},
    )


def test_reproduction_passes_through_the_means_with_their_velocities_at_the_knots():
    spd = _spd()
    x, v, a = spd.evaluate(spd.knot_times)
    np.testing.assert_allclose(x, spd.means, atol=1e-9)
    np.testing.assert_allclose(v, spd.velocities, atol=1e-9)
    np.testing.assert_allclose(a, spd.accelerations, atol=1e-8)
    trajectory = spd.reproduce(rate_hz=200.0)
    np.testing.assert_allclose(trajectory.x[0], spd.means[0])
    np.testing.assert_allclose(trajectory.x[-1], spd.means[-1], atol=1e-12)
    assert trajectory.t[0] == 0.0 and trajectory.t[-1] == pytest.approx(spd.duration)
    assert np.allclose(np.diff(trajectory.t)[:-1], 1 / 200.0)


def _jumps_across(evaluate, knot, h):
    """|f(knot + h) - f(knot - h)| of position, velocity, acceleration (largest component)."""
    x, v, a = evaluate(np.array([knot - h, knot + h]))
    return np.array([np.max(np.abs(part[1] - part[0])) for part in (x, v, a)])


def _shrinks_like_h(evaluate, knot):
    """Continuous quantities jump by O(h) across the knot: a tenth of h, a tenth of the jump."""
    coarse, fine = _jumps_across(evaluate, knot, 1e-3), _jumps_across(evaluate, knot, 1e-4)
    return fine < 0.15 * coarse + 1e-12


def test_reproduction_is_c2_at_the_keyframes_numerically():
    spd = _spd(K=5, seed=1)
    for knot in spd.knot_times[1:-1]:
        assert _shrinks_like_h(spd.evaluate, knot).all()
    # the reproduced velocities are the derivative of the reproduced positions, knots included
    trajectory = spd.reproduce(rate_hz=10_000.0)
    inner = slice(2, -2)
    np.testing.assert_allclose(np.gradient(trajectory.x, trajectory.t, axis=0)[inner], trajectory.velocity[inner],
                               atol=1e-4)


def test_the_continuity_check_catches_an_acceleration_jump():
    from klfd.quintic import evaluate_spline, quintic_coefficients

    spd = _spd(K=3, seed=1)
    m, v, a, T = spd.means, spd.velocities, spd.accelerations, spd.durations
    kinked = a.copy()
    kinked[1] += 1.0  # the second segment starts with another acceleration than the first ends with
    c = np.concatenate(
        [
            quintic_coefficients(m[:1], v[:1], a[:1], m[1:2], v[1:2], a[1:2], T[:1]),
            quintic_coefficients(m[1:2], v[1:2], kinked[1:2], m[2:], v[2:], a[2:], T[1:]),
        ]
    )
    knots = spd.knot_times
    shrinks = _shrinks_like_h(lambda t: evaluate_spline(knots, c, t), knots[1])
    np.testing.assert_array_equal(shrinks, [True, True, False])


def test_reproduced_quaternions_are_unit_and_their_derivatives_match():
    spd = _spd(K=4, d=7, seed=2, quaternion_start=3)
    trajectory = spd.reproduce(rate_hz=1000.0)
    q = trajectory.x[:, 3:7]
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    finite_difference = np.gradient(q, trajectory.t, axis=0)
    np.testing.assert_allclose(trajectory.velocity[5:-5, 3:7], finite_difference[5:-5], atol=2e-3)
    np.testing.assert_allclose(trajectory.x[-1], spd.means[-1], atol=1e-9)


def test_default_rate_comes_from_the_metadata():
    spd = _spd()
    trajectory = spd.reproduce()
    assert np.diff(trajectory.t)[0] == pytest.approx(1 / 50.0)


def test_a_one_cluster_spd_reproduces_a_single_pose():
    spd = SPD(np.ones((1, 2)), np.eye(2)[None], np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(0), [1])
    trajectory = spd.reproduce()
    np.testing.assert_array_equal(trajectory.x, [[1.0, 1.0]])


def test_save_and_load_round_trip(tmp_path):
    spd = _spd(K=3, d=7, quaternion_start=3)
    path = spd.save(tmp_path / "model" / "klfd.spd.json")
    assert [p.name for p in path.parent.iterdir()] == ["klfd.spd.json"]  # no temporary left behind
    loaded = SPD.load(path)
    for name in ("means", "covariances", "velocities", "accelerations", "durations", "member_counts"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(spd, name))
    assert loaded.quaternion_start == 3 and loaded.metadata == spd.metadata
    document = json.loads(path.read_text())
    assert document["format"] == "klfd.spd" and document["version"] == 1
    np.testing.assert_array_equal(loaded.reproduce().x, spd.reproduce().x)


def _write(tmp_path, document):
    path = tmp_path / "bad.json"
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    return path


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.update(version=2), "field 'version': unknown version 2"),
        (lambda d: d.update(format="klfd.gmm_gmr"), "field 'format'"),
        (lambda d: d.pop("durations"), "field 'durations' is missing"),
        (lambda d: d.update(means=[[1, 2], [3]]), "field 'means': expected a rectangular array"),
        (lambda d: d.update(velocities=[[0.0] * 7] * 2), r"field 'velocities': expected shape \(3, 7\)"),
        (lambda d: d.update(durations=[1.0, -1.0]), "field 'durations'"),
        (lambda d: d.update(member_counts=[1, 0, 2]), "field 'member_counts'"),
        (lambda d: d.update(quaternion_start="three"), "field 'quaternion_start'"),
        (lambda d: d.update(means="nope"), "field 'means'"),
        (lambda d: d.update(metadata=[1]), "field 'metadata'"),
    ],
)
def test_malformed_files_name_the_file_and_the_field(tmp_path, change, message):
    document = _spd(K=3, d=7, quaternion_start=3).to_json_dict()
    change(document)
    path = _write(tmp_path, document)
    with pytest.raises(ModelFormatError, match=message) as caught:
        SPD.load(path)
    assert str(path) in str(caught.value)


@pytest.mark.parametrize("text", ["", "{not json", "[1, 2]", '{"format": "klfd.spd"}'])
def test_files_that_are_not_models_are_rejected(tmp_path, text):
    path = _write(tmp_path, text)
    with pytest.raises(ModelFormatError, match=str(path)):
        SPD.load(path)


def test_a_missing_file_is_a_model_format_error(tmp_path):
    with pytest.raises(ModelFormatError, match="cannot read"):
        SPD.load(tmp_path / "absent.json")


def test_construction_validates_shapes_and_values():
    good = _spd(K=3)
    with pytest.raises(ValueError, match="SPD.durations"):
        SPD(good.means, good.covariances, good.velocities, good.accelerations, [1.0, 0.0], good.member_counts)
    with pytest.raises(ValueError, match="SPD.covariances"):
        SPD(good.means, good.covariances[:2], good.velocities, good.accelerations, good.durations, good.member_counts)
    with pytest.raises(ValueError, match="SPD.quaternion_start"):
        SPD(good.means, good.covariances, good.velocities, good.accelerations, good.durations, good.member_counts, 1)
    with pytest.raises(ValueError, match="rate_hz"):
        good.reproduce(rate_hz=0.0)
