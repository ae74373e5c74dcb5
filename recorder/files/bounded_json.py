"""Read JSON whose nesting is bounded, so a hostile or damaged file is one
line naming it instead of a ``RecursionError`` deep in the decoder.

The project's JSON documents (the session manifest, the facts inside a
demonstration file) are at most a few levels deep; :data:`MAX_DEPTH` leaves
ample room. The depth is measured before decoding, over the text with its
strings blanked out (brackets inside strings do not count), so a document
200,000 levels deep costs one pass over its characters.
"""

from __future__ import annotations

import json
import re

MAX_DEPTH = 64
"""Deepest nesting of arrays and objects accepted (a manifest uses 4)."""

_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)
_BRACKET = re.compile(r"[\[\]{}]")


def nesting_depth(text: str) -> int:
    """Deepest nesting of ``[`` and ``{`` in JSON ``text`` (strings ignored);
    unbalanced closing brackets count as 0."""
    depth = deepest = 0
    for bracket in _BRACKET.findall(_STRING.sub('""', text)):
        if bracket in "[{":
            depth += 1
            deepest = max(deepest, depth)
        else:
            depth = max(0, depth - 1)
    return deepest


def loads_bounded(text: str, what: str, max_depth: int = MAX_DEPTH):
    """``json.loads(text)``, refusing a document nested deeper than
    ``max_depth``; raises ValueError naming ``what`` (a file, or a file and a
    field) in one line."""
    depth = nesting_depth(text)
    if depth > max_depth:
        raise ValueError(f"{what}: JSON nested {depth} levels deep, at most {max_depth} expected")
    try:
        return json.loads(text)
    except RecursionError:  # unreachable after the bound; kept so no decoder limit ever escapes
        raise ValueError(f"{what}: JSON nested too deeply") from None
