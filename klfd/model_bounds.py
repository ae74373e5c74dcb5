"""Physical bounds of a model file (SPD, GMM+GMR), stated once.

A model file is checked against them when it is loaded, so a hand-edited,
damaged or hostile file is refused in one line naming the file and the field
instead of asking reproduction for 12.5 GiB (``durations`` of 1e5 s),
overflowing its quintics (values of 1e300) or dividing by a zero quaternion.
"""

from __future__ import annotations

import numpy as np

from klfd.errors import ModelFormatError

MAX_SKILL_SECONDS = 3600.0
"""Longest reproduction a model file may ask for (an hour; a taught skill
lasts seconds to minutes, and one teaching request at most 600 s)."""
MIN_INTERVAL_SECONDS = 1e-6
"""Shortest interval between SPD clusters (a microsecond: far below any
recording's sample period; keeps the quintic's 1/T⁵ finite)."""
MAX_MAGNITUDE = 1e6
"""Largest |value| of a state, velocity or acceleration component (a million
units: 1000 km in metres, a million pixels, per s, per s²); covariances up to
its square. Keeps reproduction finite over :data:`MAX_SKILL_SECONDS`."""
UNIT_TOLERANCE = 1e-3
"""How far from 1 the norm of an SPD mean's quaternion part may be (the
Markley average is unit; a file rounded to 4 digits stays within 1e-3)."""
MIN_MIXTURE_QUATERNION_NORM = 0.5
"""Smallest norm of a GMM component mean's quaternion part: a mean of unit
quaternions on one hemisphere (the fit makes them sign-continuous) is near
1; a zero one cannot be renormalised."""


def check_magnitudes(source: str, fields: dict, limits: dict) -> None:
    """Refuse a field of ``fields`` (name -> array) with a finite |value|
    above its limit in ``limits`` (name -> bound)."""
    for name, limit in limits.items():
        array = np.asarray(fields[name], dtype=float)
        largest = np.max(np.abs(array), initial=0.0, where=np.isfinite(array))
        if largest > limit:
            raise ModelFormatError(f"{source}: field {name!r}: a value of {largest:.3g}, expected |value| <= {limit:g}")


def check_unit_quaternions(source: str, name: str, quaternions: np.ndarray, column: int,
                           tolerance: float = UNIT_TOLERANCE, minimum: float | None = None) -> None:
    """Refuse rows of ``quaternions`` (n, 4) x-y-z-w whose norm is not within
    ``tolerance`` of 1 (or, with ``minimum``, below it); ``column`` is where
    they start in the field's rows, for the message."""
    norms = np.linalg.norm(np.asarray(quaternions, dtype=float), axis=1)
    wrong = ~(norms >= minimum) if minimum is not None else ~(np.abs(norms - 1.0) <= tolerance)
    if np.any(wrong):
        row = int(np.argmax(wrong))
        expected = f"at least {minimum:g}" if minimum is not None else "1 (a unit quaternion)"
        raise ModelFormatError(f"{source}: field {name!r}: row {row}'s quaternion (columns {column}..{column + 3}) "
                               f"has norm {norms[row]:.3g}, expected {expected}")
