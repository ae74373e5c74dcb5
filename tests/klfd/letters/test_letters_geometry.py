"""Letter designs and templates (§5.1.1): fixed strokes, 38 px thick, light grey."""

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

from klfd.letters import LETTERS
from klfd.letters.geometry import (
    CANVAS_HEIGHT,
    CANVAS_WIDTH,
    DESIGNS,
    STROKE_WIDTH,
    TEMPLATE_GREY,
    Arc,
    LetterDesign,
    Line,
    design,
    template_image,
    template_mask,
)


def test_the_six_letters_of_the_paper_are_designed():
    assert sorted(DESIGNS) == sorted(LETTERS) == ["B", "D", "G", "M", "O", "P"]


@pytest.mark.parametrize("letter", LETTERS)
def test_letters_mix_straight_and_curved_strokes_as_the_paper_chose_them(letter):
    kinds = {type(stroke) for stroke in design(letter).strokes}
    expected = {"O": {Arc}, "M": {Line}}.get(letter, {Line, Arc})
    assert kinds == expected


@pytest.mark.parametrize("letter", LETTERS)
def test_template_strokes_are_38_pixels_thick(letter):
    mask = template_mask(letter)
    inside = distance_transform_edt(mask)
    # On the centre line the distance to the background is half the thickness.
    centre = np.rint(design(letter).centre_line()).astype(int)
    half = inside[centre[:, 1], centre[:, 0]]
    assert np.median(half) == pytest.approx(STROKE_WIDTH / 2, abs=1.0)


@pytest.mark.parametrize("letter", LETTERS)
def test_average_thickness_along_the_skeleton_is_about_38_pixels(letter):
    from klfd.letters.skeleton import ground_truth

    truth = ground_truth(letter)
    thickness = 2 * distance_transform_edt(truth.mask)[truth.skeleton]
    # "an average thickness of 38 pixels" (§5.1.1); M's acute joins are wider
    assert thickness.mean() == pytest.approx(STROKE_WIDTH, abs=4.0)


def test_straight_stem_is_exactly_38_pixels_across():
    mask = template_mask("P")
    row = mask[230]  # the stem of P, below the bowl
    columns = np.flatnonzero(row)
    assert columns.max() - columns.min() + 1 == 39  # centre 100 +- 19, both ends included


@pytest.mark.parametrize("letter", LETTERS)
def test_template_fits_the_canvas_with_a_margin(letter):
    mask = template_mask(letter)
    assert mask.shape == (CANVAS_HEIGHT, CANVAS_WIDTH)
    assert not mask[:10].any() and not mask[-10:].any() and not mask[:, :10].any() and not mask[:, -10:].any()


def test_template_image_is_light_grey_on_white():
    image = template_image("O")
    assert image.shape == (CANVAS_HEIGHT, CANVAS_WIDTH, 3) and image.dtype == np.uint8
    assert set(np.unique(image)) == {TEMPLATE_GREY, 255}
    assert np.array_equal(image[..., 0] == TEMPLATE_GREY, template_mask("O"))


def test_template_mask_is_computed_once_and_read_only():
    assert template_mask("B") is template_mask("b")
    with pytest.raises(ValueError):
        template_mask("B")[0, 0] = True


def test_arc_clicks_are_at_most_45_degrees_apart_and_end_at_the_arc_end():
    arc = Arc((0, 0), (10, 10), 90, 450)
    clicks = arc.click_points()
    assert len(clicks) == 8
    np.testing.assert_allclose(clicks[-1], arc.at(450)[0], atol=1e-9)
    assert Line((0, 0), (5, 0)).click_points().tolist() == [[5.0, 0.0]]


def test_polylines_run_from_start_to_end_in_small_steps():
    for stroke in design("G").strokes:
        line = stroke.polyline()
        np.testing.assert_allclose(line[0], stroke.start, atol=1e-9)
        np.testing.assert_allclose(line[-1], stroke.end, atol=1e-9)
        assert np.linalg.norm(np.diff(line, axis=0), axis=1).max() <= 0.3


def test_a_design_whose_strokes_do_not_join_is_rejected():
    with pytest.raises(ValueError, match="stroke 1 does not start"):
        LetterDesign("X", (Line((0, 0), (1, 0)), Line((2, 0), (3, 0))), (False, False))
    with pytest.raises(ValueError, match="one entry per stroke"):
        LetterDesign("X", (Line((0, 0), (1, 0)),), (False, True))


def test_unknown_letter_names_the_known_ones():
    with pytest.raises(ValueError, match="unknown letter 'Q'; expected one of B, D, G, M, O, P"):
        design("Q")
