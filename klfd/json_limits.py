"""Reading a JSON file of the project within stated bounds.

Python's ``json`` parses nested arrays and objects recursively (a document
nested 200,000 deep raises ``RecursionError``), turns ``1e400`` into
infinity and accepts ``NaN`` and ``Infinity``. :func:`read_json` reads a file
the project wrote (a model, a manifest) and refuses, in one line that starts
with the file name:

- a file larger than ``max_bytes`` (default :data:`MAX_BYTES`);
- nesting deeper than ``max_depth`` (default :data:`MAX_DEPTH`), measured on
  the bytes before parsing (:func:`nesting_depth`, linear time, no recursion);
- a NaN, an infinity (also one that a too large literal such as ``1e400``
  becomes) or an integer outside the 64-bit range, naming the field
  (``means[3][2]``, ``metadata.learning.threshold``).

The error type is the caller's (``klfd.errors.ModelFormatError`` for models).
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np

MAX_DEPTH = 64
"""Deepest nesting of arrays and objects accepted. A model's deepest field is
a covariance array (K, d, d) inside the top-level object, 4 levels; its
metadata adds a few; 64 leaves room for any document the project writes."""
MAX_BYTES = 512 * 2**20
"""Largest file read (512 MiB). A GMM+GMR model of six demonstrations of a
minute at 100 Hz is about 5 MB; a manifest of a thousand demonstrations is
under 1 MB."""
INTEGER_LIMIT = 2**63
"""Integers are accepted in -2⁶³ < n < 2⁶³ (counts, indices, seeds, nanoseconds)."""

_OPEN, _CLOSE = (ord("["), ord("{")), (ord("]"), ord("}"))
_SUSPECT = re.compile(rb"NaN|Infinity|[eE]\+?0*[1-9][0-9]{2,}|[0-9]{19,}")
"""Text that can parse to a non-finite or out-of-range number (an exponent of
100 or more, 19 digits in a row, the NaN and Infinity literals); a document
without any is not walked (:func:`first_bad_number`)."""


def nesting_depth(data: bytes) -> int:
    """Deepest nesting of ``[`` and ``{`` outside strings in the UTF-8 JSON
    ``data`` (0 for a bare number or string); vectorised, no recursion.

    A quote preceded by an odd number of backslashes is escaped. Up to the
    first syntax error this agrees with any JSON parser, so a parser never
    nests deeper than the value returned here before it fails.
    """
    raw = np.frombuffer(data, dtype=np.uint8)
    quotes = np.flatnonzero(raw == ord('"'))
    backslashes = np.flatnonzero(raw == ord("\\"))
    if quotes.size and backslashes.size:
        # runs of consecutive backslashes: where each ends and how long it is
        breaks = np.flatnonzero(np.diff(backslashes) != 1)
        ends = backslashes[np.append(breaks, backslashes.size - 1)]
        starts = backslashes[np.insert(breaks + 1, 0, 0)]
        slot = np.searchsorted(ends, quotes - 1)
        slot_safe = np.minimum(slot, ends.size - 1)
        preceded = (slot < ends.size) & (ends[slot_safe] == quotes - 1)
        run = np.where(preceded, ends[slot_safe] - starts[slot_safe] + 1, 0)
        quotes = quotes[run % 2 == 0]
    brackets = np.flatnonzero(np.isin(raw, _OPEN + _CLOSE))
    if brackets.size == 0:
        return 0
    outside = np.searchsorted(quotes, brackets) % 2 == 0  # an even number of quotes before it
    brackets = brackets[outside]
    steps = np.where(np.isin(raw[brackets], _OPEN), 1, -1).astype(np.int64)
    return int(max(0, np.cumsum(steps).max())) if steps.size else 0


def _field_name(path: list) -> str:
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "(top level)"


def first_bad_number(document) -> tuple[str, object] | None:
    """(field, value) of the first NaN, infinity or out-of-range integer in
    ``document`` (parsed JSON), depth first; None if every number is fine.
    Iterative, so any depth is safe."""
    stack: list[tuple[list[str | int], object]] = [([], document)]
    while stack:
        path, value = stack.pop()
        if isinstance(value, bool) or value is None or isinstance(value, str):
            continue
        if isinstance(value, float):
            if not math.isfinite(value):
                return _field_name(path), value
        elif isinstance(value, int):
            if not -INTEGER_LIMIT < value < INTEGER_LIMIT:
                return _field_name(path), value
        elif isinstance(value, dict):
            stack.extend((path + [key], item) for key, item in reversed(list(value.items())))
        elif isinstance(value, list):
            if value and all(type(item) is float for item in value):  # the common case: a row of numbers
                if not all(map(math.isfinite, value)):
                    index = next(i for i, item in enumerate(value) if not math.isfinite(item))
                    return _field_name(path + [index]), value[index]
                continue
            stack.extend((path + [index], item) for index, item in reversed(list(enumerate(value))))
    return None


def parse_json(data: bytes, source: str, what: str, error: type[Exception],
               max_depth: int = MAX_DEPTH):
    """Parse the UTF-8 JSON ``data`` of ``source`` within the bounds of the
    module docstring; raises ``error`` with a message starting ``source: ``."""
    depth = nesting_depth(data)
    if depth > max_depth:
        raise error(f"{source}: JSON nested {depth} levels deep; a {what} has at most {max_depth}")
    try:
        document = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as problem:
        raise error(f"{source}: not a JSON {what} (not UTF-8 text: {problem.reason} at byte {problem.start})") from None
    except RecursionError:  # not reached after the depth check; a last guard
        raise error(f"{source}: JSON nested too deeply for a {what}") from None
    except ValueError as problem:  # JSONDecodeError, or an integer literal of thousands of digits
        raise error(f"{source}: not a JSON {what} ({problem})") from None
    bad = first_bad_number(document) if _SUSPECT.search(data) else None
    if bad is not None:
        field, value = bad
        kind = "integer outside ±2^63" if isinstance(value, int) else "NaN or infinite number"
        shown = value if isinstance(value, float) else f"{str(value)[:12]}... ({len(str(value))} digits)"
        raise error(f"{source}: field {field!r}: {kind} ({shown}); expected a finite number")
    return document


def read_json(path, what: str, error: type[Exception], max_depth: int = MAX_DEPTH,
              max_bytes: int = MAX_BYTES):
    """Read and parse the JSON file ``path`` (a ``what``, e.g. "SPD model")
    within the bounds of the module docstring; raises ``error`` naming the file."""
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            size = os.fstat(stream.fileno()).st_size
            if size > max_bytes:
                raise error(f"{path}: {size} bytes; a {what} file is at most {max_bytes} bytes")
            data = stream.read(max_bytes + 1)
    except OSError as problem:
        raise error(f"{path}: cannot read {what} ({problem.strerror or problem})") from None
    if len(data) > max_bytes:
        raise error(f"{path}: more than {max_bytes} bytes; a {what} file is at most {max_bytes} bytes")
    return parse_json(data, str(path), what, error, max_depth)
