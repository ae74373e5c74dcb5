"""The simulated mouse teacher (§5.1.2): seeded, starting where the paper says, the three input types."""

import dataclasses

import numpy as np
import pytest

from klfd.letters import INPUT_TYPES, LETTERS
from klfd.letters.geometry import Arc, design
from klfd.letters.mouse_teacher import (
    MouseTeacherModel,
    _drift,
    _tremor,
    demonstrate,
    demonstration_seed,
    demonstrations,
    drawing_plan,
)
from klfd.letters.skeleton import ground_truth

MODEL = MouseTeacherModel()


@pytest.mark.parametrize("kind", INPUT_TYPES)
def test_same_seed_same_demonstration_other_seed_other(kind):
    a, b = demonstrate("B", kind, [3, 1]), demonstrate("B", kind, [3, 1])
    c = demonstrate("B", kind, [3, 2])
    assert np.array_equal(a.t, b.t) and np.array_equal(a.x, b.x) and np.array_equal(a.keyframe, b.keyframe)
    assert a.x.shape != c.x.shape or not np.array_equal(a.x, c.x)


def test_demonstration_seeds_are_distinct_per_letter_type_and_repetition():
    seeds = {tuple(demonstration_seed(0, letter, kind, i)) for letter in LETTERS for kind in INPUT_TYPES
             for i in range(4)}
    assert len(seeds) == 6 * 3 * 4


@pytest.mark.parametrize("letter", LETTERS)
@pytest.mark.parametrize("kind", INPUT_TYPES)
def test_every_demonstration_starts_at_the_papers_start_pixel(letter, kind):
    start = ground_truth(letter).start
    firsts = np.array([d.x[0] for d in demonstrations(letter, kind, 4, seed=0)])
    # the first press or click lands at the start pixel with the aiming error
    assert np.all(np.linalg.norm(firsts - start, axis=1) <= 4 * MODEL.aim_px + 1)


def test_plan_begins_at_the_start_pixel_and_reaches_the_letter_from_there():
    for letter in LETTERS:
        plan = drawing_plan(letter)
        # the start pixel itself, or the letter's centre line within a pixel of it
        assert np.linalg.norm(np.subtract(plan[0][0].start, ground_truth(letter).start)) <= 1.0
    # B and D: thinning rounds the bottom-left corner, so the teacher walks from the start pixel to the stem
    assert len(drawing_plan("D")) == len(design("D").strokes) + 1
    assert len(drawing_plan("P")) == len(design("P").strokes)


@pytest.mark.parametrize("letter", LETTERS)
def test_types_trajectory_is_one_drag_keyframe_only_clicks_hybrid_both(letter):
    td, kd, hd = (demonstrate(letter, kind, [0, 0]) for kind in INPUT_TYPES)
    assert td.kind == "TD" and len(td.trajectory_segments) == 1
    assert kd.kind == "KD"
    assert hd.kind == "HD"
    drags = sum(drag for _, drag in drawing_plan(letter))
    assert 1 <= len(hd.trajectory_segments) <= drags


def test_keyframe_demo_clicks_every_stroke_end_and_along_curves():
    plan = drawing_plan("P")
    expected = 1 + sum(len(stroke.click_points()) for stroke, _ in plan)
    demo = demonstrate("P", "KD", [0, 5])
    assert demo.n_samples == expected
    arc = next(stroke for stroke, _ in plan if isinstance(stroke, Arc))
    assert len(arc.click_points()) == 4  # P's bowl: 180 degrees in 45-degree steps


def test_hybrid_p_drags_the_bowl_and_clicks_the_straight_parts():
    demo = demonstrate("P", "HD", [0, 7])
    (start, stop), = demo.trajectory_segments
    bowl = demo.x[start:stop]
    assert bowl[:, 0].max() > 200  # the drag goes round the bowl (right of x = 200)
    clicks = demo.x[demo.keyframe]
    assert np.all(clicks[:, 0] < 120)  # stem bottom, stem top and the bowl's return to the stem


def test_pointer_positions_are_whole_pixels_and_drags_are_sampled_at_60_hz():
    demo = demonstrate("O", "TD", [1, 1])
    assert np.array_equal(demo.x, np.rint(demo.x))
    np.testing.assert_allclose(np.diff(demo.t), 1 / MODEL.sample_rate_hz)


def test_keyframe_clicks_are_spaced_by_dwell_and_fitts_time():
    demo = demonstrate("M", "KD", [2, 2])
    gaps = np.diff(demo.t)
    floor = MODEL.click_dwell_s + MODEL.fitts_a_s
    assert np.all(gaps > floor) and np.all(gaps < floor + MODEL.fitts_b_s_per_bit * 6)


def test_drag_speed_is_bell_shaped_within_a_movement():
    model = dataclasses.replace(MODEL, drift_px=0.0, tremor_px=0.0, aim_px=0.0)
    demo = demonstrate("O", "TD", [0, 0], model)  # O is one movement
    speed = np.linalg.norm(np.diff(demo.x, axis=0), axis=1) * model.sample_rate_hz
    moving = speed[: len(speed) - int(model.corner_pause_s * model.sample_rate_hz)]
    peak = int(np.argmax(np.convolve(moving, np.ones(5) / 5, mode="same")))
    assert 0.35 < peak / len(moving) < 0.65  # minimum jerk: fastest half way
    assert moving[:3].mean() < 0.2 * moving.max() and moving[-3:].mean() < 0.2 * moving.max()


def test_drift_and_tremor_have_the_stated_size():
    rng = np.random.default_rng(0)
    drift = np.concatenate([_drift(3000.0, MODEL, rng)[1][400:] for _ in range(50)])
    assert drift.std() == pytest.approx(MODEL.drift_px, rel=0.15)
    assert _drift(100.0, MODEL, rng)[1][0] == 0.0  # pinned at the movement's start
    tremor = _tremor(600, MODEL, rng)
    np.testing.assert_allclose(tremor.std(axis=0), MODEL.tremor_px, rtol=1e-6)
    spectrum = np.abs(np.fft.rfft(tremor[:, 0]))
    frequency = np.fft.rfftfreq(600, 1 / MODEL.sample_rate_hz)
    assert frequency[np.argmax(spectrum)] == pytest.approx(10.0, abs=2.0)


def test_a_perfect_hand_draws_the_centre_line():
    still = dataclasses.replace(MODEL, drift_px=0.0, tremor_px=0.0, aim_px=0.0)
    demo = demonstrate("M", "KD", [0, 0], still)
    np.testing.assert_allclose(demo.x[1:], [[80, 50], [160, 200], [240, 50], [240, 270]])


def test_model_parameters_are_validated():
    with pytest.raises(ValueError, match="drift_px"):
        MouseTeacherModel(drift_px=-1.0)
    with pytest.raises(ValueError, match="tremor_band_hz"):
        MouseTeacherModel(tremor_band_hz=(12.0, 8.0))
    with pytest.raises(ValueError, match="unknown demonstration type"):
        demonstrate("P", "XD", 0)
