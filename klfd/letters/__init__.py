"""The 2D letters domain of the paper (§5.1, §6.1.1, §6.2.1, §6.3).

A teacher draws the capital letters B, D, G, M, O and P with a mouse over a
light-grey template (strokes 38 pixels thick); a learned skill is scored by
how closely its reproduced path follows the letter's skeleton.

Notation, used throughout the sub-package:

- canvas: ``CANVAS_WIDTH x CANVAS_HEIGHT`` pixels. A point is ``(x, y)`` in
  pixels with ``x`` to the right and ``y`` *downwards* (screen and mouse
  convention); an image array is indexed ``[row, column] = [y, x]``.
- stroke: a straight line or an elliptical arc of the letter's centre line
  (:mod:`klfd.letters.geometry`); a letter is its strokes in drawing order.
- template: the strokes rendered 38 px thick (:func:`~klfd.letters.geometry.template_mask`).
- skeleton: the template thinned to one pixel (:mod:`klfd.letters.skeleton`).
- ground truth: the ordered skeleton path of the paper's depth-first
  traversal, shape (r, 2), the reference of the metric
  ``klfd.normalized_dtw_cost`` (resampling at 1 px, DTW, divided by length).
- demonstration: a ``klfd.Demonstration`` with state ``[x, y]`` in pixels and
  time in seconds; clicks are keyframes, drag samples trajectory segments.
  Sources: the simulated mouse teacher (:mod:`klfd.letters.mouse_teacher`), files
  saved by the browser page (:mod:`klfd.letters.demo_files`; the page itself
  is :mod:`workstation.letters.collect`), and LASA handwriting
  (:mod:`klfd.letters.lasa`).
- scoring: ``klfd.normalized_dtw_cost`` (:mod:`klfd.metrics`) of a path
  against the ground truth of :mod:`klfd.letters.skeleton`.

Modules: :mod:`.geometry` (letter designs, templates), :mod:`.skeleton`
(thinning, the depth-first ground-truth path), :mod:`.teacher` (the
simulated mouse teacher, §5.1.2), :mod:`.demo_files` (collected
demonstration files), :mod:`.lasa` (LASA handwriting shapes). The
experiment that learns and scores every letter, its tables, figures and
the collection page are the application's (:mod:`workstation.letters`).

The sub-package is pure (numpy, scipy, scikit-image): it never imports
pybullet, rerun or mcap.
"""

from __future__ import annotations

LETTERS = ("B", "D", "G", "M", "O", "P")
INPUT_TYPES = ("TD", "KD", "HD")
