"""The six letter templates: fixed centre-line geometry and its 38-px rendering (§5.1.1).

The paper gives the letters (B, D, G, M, O, P, "a variety of combinations of
straight and curved segments") and the stroke thickness (38 px on average)
but not their shapes. The shapes here are fixed designs, each a chain of
straight lines and elliptical arcs in drawing order, on a 320 x 320 canvas
(``x`` right, ``y`` down, pixels). All letters span ``y`` 50..270 on the
centre line (220 px tall, 258 px with the stroke):

====== ======================================================================
letter centre line, in drawing order (arc angles: degrees from +x towards +y,
       so an increasing angle turns clockwise on screen)
====== ======================================================================
P      stem (100,270)->(100,50); bar ->(165,50); arc centre (165,105) r 55,
       -90..90 deg; bar ->(100,160)
B      stem (100,270)->(100,50); bar ->(150,50); arc centre (150,102.5)
       r 52.5, -90..90; middle bar ->(100,155) and back ->(150,155); arc
       centre (150,212.5) r 57.5, -90..90; bottom bar ->(100,270)
D      stem (100,270)->(100,50); bar ->(130,50); arc centre (130,160),
       radii (90,110), -90..90; bar ->(100,270)
O      ellipse centre (160,160), radii (75,110), from the bottom (90 deg)
       clockwise once round (to 450 deg)
M      stem (80,270)->(80,50); diagonal ->(160,200); diagonal ->(240,50);
       stem ->(240,270)
G      arc centre (165,160), radii (85,110), from -40 deg (the top-right
       end) counter-clockwise to -340 deg (lower right, (244.9,197.6));
       line up to y = 160; bar ->(180,160)
====== ======================================================================

Drawing starts where the paper's demonstrator started (§5.1.2): the
bottom-left of the letter, except G, which starts at its topmost end. The
order of strokes follows the paper's depth-first traversal of the skeleton
(:mod:`klfd.letters.skeleton`), so O and D run clockwise and B returns to
the stem between its bowls.

Rendering: a pixel is on the template when its centre lies within 19 px
(half the 38-px thickness) of the centre line, so strokes have round ends
and round outer corners.

Per stroke the design also fixes how a hybrid demonstration (HD) gives it:
straight strokes by clicks, curved strokes by dragging (§5.1.2); for O
(all curved) and M (all straight) half of the letter each way, as the paper
says its demonstrator balanced them (§6.3).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

CANVAS_WIDTH = 320
CANVAS_HEIGHT = 320
STROKE_WIDTH = 38.0
"""Template stroke thickness in pixels (§5.1)."""
TEMPLATE_GREY = 211
"""Grey level (0-255) of the template on a white canvas ("light gray", §5.1)."""
ARC_CLICK_STEP_DEG = 45.0
"""Keyframe spacing along curves for clicked demonstrations: a click at
every stroke end and at least every 45 degrees of arc parameter angle."""
POLYLINE_STEP = 0.25
"""Spacing in pixels of the dense centre-line polylines."""


@dataclass(frozen=True)
class Line:
    """A straight stroke from ``start`` to ``end`` (pixels)."""

    start: tuple[float, float]
    end: tuple[float, float]

    curved = False

    def polyline(self, step: float = POLYLINE_STEP) -> np.ndarray:
        """Points from start to end at most ``step`` px apart, shape (m, 2)."""
        a, b = np.asarray(self.start, float), np.asarray(self.end, float)
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)

    def click_points(self) -> np.ndarray:
        """Points a clicking teacher marks after the start: the end, shape (1, 2)."""
        return np.asarray([self.end], float)


@dataclass(frozen=True)
class Arc:
    """An elliptical arc: ``center + (rx cos a, ry sin a)`` for the parameter
    angle ``a`` running linearly from ``start_deg`` to ``end_deg`` (degrees
    from +x towards +y; increasing is clockwise on screen)."""

    center: tuple[float, float]
    radii: tuple[float, float]
    start_deg: float
    end_deg: float

    curved = True

    def at(self, degrees) -> np.ndarray:
        """Points at parameter angles (degrees), shape (n, 2)."""
        a = np.radians(np.atleast_1d(np.asarray(degrees, float)))
        c, r = np.asarray(self.center, float), np.asarray(self.radii, float)
        return c + r * np.stack([np.cos(a), np.sin(a)], axis=1)

    @property
    def start(self) -> tuple[float, float]:
        return tuple(self.at(self.start_deg)[0])

    @property
    def end(self) -> tuple[float, float]:
        return tuple(self.at(self.end_deg)[0])

    def polyline(self, step: float = POLYLINE_STEP) -> np.ndarray:
        sweep = np.radians(abs(self.end_deg - self.start_deg))
        n = max(2, int(np.ceil(max(self.radii) * sweep / step)) + 1)
        return self.at(np.linspace(self.start_deg, self.end_deg, n))

    def click_points(self) -> np.ndarray:
        """Clicks after the start: every <= 45 degrees and the end, shape (q, 2)."""
        n = max(1, int(np.ceil(abs(self.end_deg - self.start_deg) / ARC_CLICK_STEP_DEG - 1e-9)))
        return self.at(np.linspace(self.start_deg, self.end_deg, n + 1)[1:])


Stroke = Line | Arc


@dataclass(frozen=True)
class LetterDesign:
    """One letter: its strokes in drawing order and how HD gives each.

    Attributes
    ----------
    name : str
        ``"B"``, ``"D"``, ``"G"``, ``"M"``, ``"O"`` or ``"P"``.
    strokes : tuple of Line | Arc
        Consecutive strokes share end points (checked).
    hybrid_drag : tuple of bool
        Per stroke: dragged (True) or clicked (False) in a hybrid demonstration.
    start_rule : str
        Where the ground-truth traversal starts (§5.1.1): ``"bottom-left"``
        (leftmost of the bottom-most skeleton pixels) or ``"topmost-end"``
        (the topmost end point, for G).
    """

    name: str
    strokes: tuple
    hybrid_drag: tuple
    start_rule: str = "bottom-left"

    def __post_init__(self) -> None:
        if len(self.hybrid_drag) != len(self.strokes):
            raise ValueError(f"letter {self.name}: hybrid_drag needs one entry per stroke")
        for i in range(1, len(self.strokes)):
            gap = np.linalg.norm(np.subtract(self.strokes[i].start, self.strokes[i - 1].end))
            if gap > 1e-6:
                raise ValueError(f"letter {self.name}: stroke {i} does not start where stroke {i - 1} ends")
        if self.start_rule not in ("bottom-left", "topmost-end"):
            raise ValueError(f"letter {self.name}: unknown start_rule {self.start_rule!r}")

    @property
    def start(self) -> np.ndarray:
        """The first point of the drawing, shape (2,), pixels."""
        return np.asarray(self.strokes[0].start, float)

    def centre_line(self, step: float = POLYLINE_STEP) -> np.ndarray:
        """The whole centre line in drawing order, shape (m, 2), pixels."""
        parts = [self.strokes[0].polyline(step)] + [s.polyline(step)[1:] for s in self.strokes[1:]]
        return np.concatenate(parts)


def _stem_bowl_bowl() -> tuple:
    return (
        Line((100, 270), (100, 50)),
        Line((100, 50), (150, 50)),
        Arc((150, 102.5), (52.5, 52.5), -90, 90),
        Line((150, 155), (100, 155)),
        Line((100, 155), (150, 155)),
        Arc((150, 212.5), (57.5, 57.5), -90, 90),
        Line((150, 270), (100, 270)),
    )


def _g() -> LetterDesign:
    # The bar leaves a short vertical stroke rather than the arc itself: a
    # corner of the arc and the bar thins into a spur that the traversal
    # would walk last (out along the bar and back), which no drawer does.
    arc = Arc((165, 160), (85, 110), -40, -340)
    x_end, y_end = arc.end
    return LetterDesign(
        "G",
        (arc, Line((x_end, y_end), (x_end, 160)), Line((x_end, 160), (180, 160))),
        (True, False, False),
        start_rule="topmost-end",
    )


DESIGNS: dict[str, LetterDesign] = {
    "P": LetterDesign(
        "P",
        (Line((100, 270), (100, 50)), Line((100, 50), (165, 50)),
         Arc((165, 105), (55, 55), -90, 90), Line((165, 160), (100, 160))),
        (False, False, True, False),
    ),
    "B": LetterDesign("B", _stem_bowl_bowl(), (False, False, True, False, False, True, False)),
    "D": LetterDesign(
        "D",
        (Line((100, 270), (100, 50)), Line((100, 50), (130, 50)),
         Arc((130, 160), (90, 110), -90, 90), Line((130, 270), (100, 270))),
        (False, False, True, False),
    ),
    "O": LetterDesign(
        "O",
        (Arc((160, 160), (75, 110), 90, 270), Arc((160, 160), (75, 110), 270, 450)),
        (True, False),
    ),
    "M": LetterDesign(
        "M",
        (Line((80, 270), (80, 50)), Line((80, 50), (160, 200)),
         Line((160, 200), (240, 50)), Line((240, 50), (240, 270))),
        (True, False, False, True),
    ),
    "G": _g(),
}


def design(letter: str) -> LetterDesign:
    """The fixed design of ``letter``; a ValueError names the known letters."""
    try:
        return DESIGNS[letter.upper()]
    except (KeyError, AttributeError):
        raise ValueError(f"unknown letter {letter!r}; expected one of {', '.join(sorted(DESIGNS))}") from None


def template_mask(letter: str) -> np.ndarray:
    """The template as a boolean image, shape (CANVAS_HEIGHT, CANVAS_WIDTH),
    indexed [y, x]: True within STROKE_WIDTH / 2 of the centre line.
    Computed once per letter; the array is read-only."""
    return _template_mask(design(letter).name)


@lru_cache(maxsize=None)
def _template_mask(letter: str) -> np.ndarray:
    from scipy.spatial import cKDTree

    tree = cKDTree(DESIGNS[letter].centre_line())
    ys, xs = np.mgrid[0:CANVAS_HEIGHT, 0:CANVAS_WIDTH]
    distance, _ = tree.query(np.stack([xs.ravel(), ys.ravel()], axis=1), distance_upper_bound=STROKE_WIDTH)
    mask = (distance <= STROKE_WIDTH / 2).reshape(CANVAS_HEIGHT, CANVAS_WIDTH)
    mask.flags.writeable = False
    return mask


def template_image(letter: str) -> np.ndarray:
    """The template as the teacher sees it: light grey on white, uint8 RGB,
    shape (CANVAS_HEIGHT, CANVAS_WIDTH, 3)."""
    image = np.full((CANVAS_HEIGHT, CANVAS_WIDTH, 3), 255, dtype=np.uint8)
    image[template_mask(letter)] = TEMPLATE_GREY
    return image
