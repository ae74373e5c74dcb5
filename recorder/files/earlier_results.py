"""Earlier results of a session directory are kept, never overwritten.

Before ``klfd learn`` writes its models and ``learn.rrd``, ``klfd evaluate``
its metrics and ``evaluate.rrd``, or a daemon a new ``teach.rrd``, the files
of the same names that are already there are moved together into
``DIR/earlier/N/`` (N = 1, 2, ... the first number not used, the same
relative paths inside), so the newest results keep the names everything
else reads (``klfd inspect``, the report) and every earlier set stays whole
beside them. The command says where they went.
"""

from __future__ import annotations

from pathlib import Path

from recorder.files.session_directory import refuse_links_out

EARLIER = "earlier"


def keep_earlier(directory, names) -> Path | None:
    """Move the files ``names`` (paths relative to ``directory``; glob
    patterns allowed, e.g. ``learn.*.rbl``) that exist into a new
    ``directory/earlier/N/``; returns that folder, or None if none existed."""
    directory = Path(directory)
    refuse_links_out(directory, EARLIER)
    found = []
    for name in names:
        found += [p for p in sorted(directory.glob(name)) if p.is_file() or p.is_symlink()]
    if not found:
        return None
    number = 1
    while (directory / EARLIER / str(number)).exists():
        number += 1
    target = directory / EARLIER / str(number)
    target.mkdir(parents=True)
    for path in found:
        destination = target / path.relative_to(directory)
        destination.parent.mkdir(parents=True, exist_ok=True)
        path.rename(destination)
    return target


def describe_kept(directory, kept: Path | None) -> str | None:
    """``"kept the earlier results in DIR/earlier/N/ (a, b)"`` or None."""
    if kept is None:
        return None
    names = sorted(str(p.relative_to(kept)) for p in kept.rglob("*") if p.is_file())
    return f"kept the earlier {', '.join(names)} in {kept}/"
