"""Read the recorder's JSON (the session manifest, the facts inside a
demonstration file) with its nesting bounded, so a hostile or damaged file is
one line naming it instead of a ``RecursionError`` deep in the decoder.

The bound and the depth measure are the library's (``klfd.json_limits``:
:data:`~klfd.json_limits.MAX_DEPTH`, measured before decoding with strings
blanked out); here only the error is the recorder's (ValueError naming the
file, or the file and the field). Non-finite numbers are not refused here:
the manifest's own checks (``recorder.files.manifest_checks``) bound each
field.
"""

from __future__ import annotations

import json

from klfd.json_limits import MAX_DEPTH, nesting_depth


def loads_bounded(text: str, what: str, max_depth: int = MAX_DEPTH):
    """``json.loads(text)``, refusing a document nested deeper than
    ``max_depth``; raises ValueError naming ``what`` (a file, or a file and a
    field) in one line."""
    depth = nesting_depth(text.encode("utf-8", "surrogatepass"))
    if depth > max_depth:
        raise ValueError(f"{what}: JSON nested {depth} levels deep, at most {max_depth} expected")
    try:
        return json.loads(text)
    except RecursionError:  # unreachable after the bound; kept so no decoder limit ever escapes
        raise ValueError(f"{what}: JSON nested too deeply") from None
