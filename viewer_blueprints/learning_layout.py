"""Where each learning quantity lives in a recording, and how it is coloured.

Every path hangs under one prefix ``P`` (``learn`` for a robot session,
``letters/B`` for a letter), so several skills can share one file. Timelines:
``time`` (seconds from the start of a demonstration or reproduction),
``iteration`` (conversion, §4.1), ``alignment_step`` (§4.2).

========================================  ==================  =====================================
entity                                    timeline            content
========================================  ==================  =====================================
``P/demos/path/demo_I``                   static              the demonstration as a 3D strip
``P/demos/marked/demo_I``                 static              its marked keyframes (KD, HD)
``P/demos/tool/demo_I``                   time                the moving state point
``P/state/DIM/demo_I``                    time                one state dimension (``Scalars``)
``P/state/DIM/klfd``, ``.../gmm_gmr``     time                the reproductions' dimension
``P/conversion/keyframes/demo_I``         iteration           keyframes chosen so far
``P/conversion/reproduction/demo_I``      iteration           spline through them
``P/conversion/error/demo_I``             iteration           weighted max error; ``.../threshold``
``P/alignment/sequences/demo_I``          static              keyframe sequence I
``P/alignment/average``                   alignment_step      the average as it grows
``P/alignment/joined``                    alignment_step      keyframes of the sequence that joined
``P/alignment/links``                     alignment_step      DTW pairs as segments
``P/alignment/cost``                      alignment_step      DTW cost of the join
``P/alignment/pairwise_cost``             static              (N, N) DTW costs (``Tensor``)
``P/clusters/members``                    static              keyframes coloured by cluster
``P/clusters/means``                      static              μ_k, labelled in order
``P/clusters/covariance``                 static              2σ ellipsoids of Σ_k (position)
``P/clusters/orientation``                static              orientation frames of μ_k
``P/clusters/order``                      static              μ_1 → μ_K
``P/reproduction/klfd/path``              static              SPD reproduction (§4.3)
``P/reproduction/gmm_gmr/path``           static              GMM+GMR reproduction (§6)
``P/reproduction/*/tool``                 time                the moving reproduced point
``P/reproduction/gmm_gmr/components``     static              GMM components (position block)
``P/log``                                 all three at 0      parameters and decisions (``TextLog``)
``P/key``                                 static              colour of every series (``TextDocument``)
========================================  ==================  =====================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TIMELINES = ("time", "iteration", "alignment_step")

#: Ten distinguishable colours (RGB), cycled over demonstrations.
PALETTE = np.array(
    [
        [31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
        [140, 86, 75], [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207],
    ],
    dtype=np.uint8,
)
#: Names of the :data:`PALETTE` colours, in order (for the colour key).
PALETTE_NAMES = ("blue", "orange", "green", "red", "purple", "brown", "pink", "grey", "olive", "cyan")
KLFD_COLOR = np.array([255, 255, 255], dtype=np.uint8)
GMM_COLOR = np.array([250, 200, 40], dtype=np.uint8)
AVERAGE_COLOR = np.array([255, 255, 255], dtype=np.uint8)


def demo_color(index: int) -> np.ndarray:
    """RGB colour (3,) uint8 of demonstration ``index``."""
    return PALETTE[index % len(PALETTE)]


def demo_color_name(index: int) -> str:
    """Name of :func:`demo_color` ``(index)``."""
    return PALETTE_NAMES[index % len(PALETTE_NAMES)]


def dimension_names(n_dims: int, quaternion_start: int | None = None) -> list[str]:
    """Names of the state dimensions: ``px py pz qx qy qz qw`` for robot
    states (position then quaternion at ``quaternion_start`` = 3), ``u v``
    for 2D letters, ``x0 x1 ...`` otherwise."""
    if n_dims == 2 and quaternion_start is None:
        return ["u", "v"]
    names = [f"x{k}" for k in range(n_dims)]
    for k, axis in enumerate("xyz"[: min(3, n_dims)]):
        names[k] = f"p{axis}"
    if quaternion_start is not None and quaternion_start + 4 <= n_dims:
        for k, axis in enumerate("xyzw"):
            names[quaternion_start + k] = f"q{axis}"
    return names


@dataclass(frozen=True)
class LearningPaths:
    """Entity paths of one skill's learning recording under ``prefix``."""

    prefix: str = "learn"

    def __post_init__(self) -> None:
        clean = "/" + self.prefix.strip("/")
        if clean == "/":
            raise ValueError("LearningPaths.prefix: expected a non-empty entity path such as 'learn'")
        object.__setattr__(self, "prefix", clean)

    def __call__(self, *parts) -> str:
        return "/".join([self.prefix, *map(str, parts)])

    @staticmethod
    def demo(index: int) -> str:
        return f"demo_{index}"

    @property
    def root(self) -> str:
        return self.prefix

    @property
    def log(self) -> str:
        return self("log")

    @property
    def key(self) -> str:
        return self("key")
