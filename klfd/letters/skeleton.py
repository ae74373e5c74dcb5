"""The ground-truth path of a letter: thinning and the paper's depth-first traversal (§5.1.1).

The template is made binary and thinned to a one-pixel skeleton
(``skimage.morphology.thin``). A depth-first search then orders the skeleton
pixels into a path:

- it starts at the leftmost of the bottom-most skeleton pixels, or for G at
  the topmost end point (a pixel with exactly one 8-neighbour; ties go to
  the leftmost);
- it explores the 8 neighbours of a pixel clockwise on screen starting from
  the bottom-left one: bottom-left, left, top-left, top, top-right, right,
  bottom-right, bottom;
- a pixel is appended when it is first explored and again whenever
  backtracking returns to it, so a spur is walked out and back;
- it concludes when all skeleton pixels have been explored. The paper's
  wording ("concludes when all the skeletal pixels have been explored") is
  taken literally: the search stops at the moment the last pixel is
  explored, without retracing its way back to the start (for O that would
  double the letter).

Paths are returned as ``(x, y)`` pixel coordinates, shape (r, 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from klfd.letters.geometry import design, template_mask

CLOCKWISE_FROM_BOTTOM_LEFT = ((1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0))
"""Neighbour offsets (d_row, d_col), image rows pointing down: bottom-left,
left, top-left, top, top-right, right, bottom-right, bottom."""


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """A letter's template, skeleton and ground-truth path.

    Attributes
    ----------
    letter : str
    mask : ndarray of bool, shape (H, W)
        The binary template, indexed [y, x].
    skeleton : ndarray of bool, shape (H, W)
        The thinned template.
    path : ndarray of float, shape (r, 2)
        The depth-first traversal as (x, y) pixels; pixels revisited by
        backtracking appear again.
    """

    letter: str
    mask: np.ndarray
    skeleton: np.ndarray
    path: np.ndarray

    @property
    def start(self) -> np.ndarray:
        """(x, y) of the traversal's first pixel, shape (2,)."""
        return self.path[0]


def skeletonize_template(mask: np.ndarray) -> np.ndarray:
    """Morphological thinning of a binary image (H, W) to one-pixel lines."""
    from skimage.morphology import thin

    return thin(np.asarray(mask, dtype=bool))


def neighbour_counts(skeleton: np.ndarray) -> np.ndarray:
    """Number of 8-neighbours on the skeleton for every pixel, shape (H, W) int."""
    padded = np.pad(skeleton.astype(np.int16), 1)
    h, w = skeleton.shape
    total = sum(padded[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] for dr, dc in CLOCKWISE_FROM_BOTTOM_LEFT)
    return np.where(skeleton, total, 0)


def traversal_start(skeleton: np.ndarray, rule: str) -> tuple[int, int]:
    """The (row, col) where the traversal starts.

    ``rule`` is ``"bottom-left"`` (leftmost of the bottom-most pixels) or
    ``"topmost-end"`` (topmost end point, leftmost on ties).
    """
    if rule == "bottom-left":
        rows, cols = np.nonzero(skeleton)
        bottom = rows.max()
        return int(bottom), int(cols[rows == bottom].min())
    if rule == "topmost-end":
        rows, cols = np.nonzero(neighbour_counts(skeleton) == 1)
        if rows.size == 0:
            raise ValueError("skeleton has no end point to start a topmost-end traversal from")
        top = rows.min()
        return int(top), int(cols[rows == top].min())
    raise ValueError(f"unknown traversal start rule {rule!r}; expected 'bottom-left' or 'topmost-end'")


def depth_first_path(skeleton: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The paper's depth-first traversal from ``start`` (row, col).

    Returns the visited pixels in order as (x, y), shape (r, 2) int; r is at
    least the number of skeleton pixels reachable from ``start``.
    """
    skeleton = np.asarray(skeleton, dtype=bool)
    h, w = skeleton.shape
    if not skeleton[start]:
        raise ValueError(f"traversal start {start} is not a skeleton pixel")
    visited = np.zeros_like(skeleton)
    visited[start] = True
    from scipy import ndimage

    labels, _ = ndimage.label(skeleton, structure=np.ones((3, 3)))
    unexplored = int(np.count_nonzero(labels == labels[start])) - 1
    path = [start]
    stack: list[list] = [[start, 0]]  # pixel, index of the next neighbour to try
    while stack and unexplored:
        frame = stack[-1]
        (row, col), k = frame
        while k < 8:
            dr, dc = CLOCKWISE_FROM_BOTTOM_LEFT[k]
            k += 1
            r, c = row + dr, col + dc
            if 0 <= r < h and 0 <= c < w and skeleton[r, c] and not visited[r, c]:
                frame[1] = k
                visited[r, c] = True
                unexplored -= 1
                path.append((r, c))
                stack.append([(r, c), 0])
                break
        else:
            stack.pop()
            if stack and unexplored:
                path.append(stack[-1][0])
    rows_cols = np.asarray(path, dtype=np.int64)
    return rows_cols[:, ::-1].copy()


@lru_cache(maxsize=None)
def _ground_truth(letter: str) -> GroundTruth:
    spec = design(letter)
    mask = template_mask(spec.name)
    skeleton = skeletonize_template(mask)
    path = depth_first_path(skeleton, traversal_start(skeleton, spec.start_rule)).astype(float)
    for array in (skeleton, path):
        array.flags.writeable = False
    return GroundTruth(spec.name, mask, skeleton, path)


def ground_truth(letter: str) -> GroundTruth:
    """Template, skeleton and ground-truth path of ``letter`` (computed once,
    arrays read-only)."""
    return _ground_truth(design(letter).name)
