"""Checks of every field of a session manifest as it is read
(``recorder.files.manifest.SessionManifest.load``).

A manifest is written by the daemon, but a person may edit it (to mark an
interrupted demonstration usable) and a file may be damaged, so nothing in
it is trusted: each problem is one line naming the file, the entry and the
field, e.g. ``DIR/manifest.json: demos[2] field 'goal_xy': expected [x, y]
in metres, got 'x'``.

- ``session``: the session facts, checked with the same table as session
  files (``recorder.teacher.session_config``), plus ``source`` (the session file);
- ``demos[i]``: every field the daemon and the recovery write (see
  :data:`ENTRY_CHECKS`); unknown fields are rejected; indices are unique;
- ``file`` must name a ``.mcap`` file inside the session directory: a
  relative path of printable characters (no NUL) without ``..`` that does
  not lead out through a symbolic link (``../../../etc/passwd`` is refused)
  and resolves (a link to itself is refused); no two entries may name the
  same file, also not through a symbolic link to another demonstration;
- ``goal_xy`` lies within the session files' goal bound (2 m).
"""

from __future__ import annotations

import math
from pathlib import Path, PurePosixPath

from klfd.errors import UserError

DEMO_TYPES = ("trajectory", "keyframe", "hybrid")


def _integer(v, low: int = 0) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= low


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _text(v) -> bool:
    return isinstance(v, str) and len(v) <= 10_000


def _goal(v) -> bool:
    from recorder.teacher.session_config import _goal as session_goal

    return session_goal(v)


def _path_text(v) -> bool:
    """A file name a manifest may hold: printable text (no NUL or other
    control character, no lone surrogate) of at most 1,000 characters."""
    if not isinstance(v, str) or len(v) > 1000 or not v.isprintable():
        return False
    try:
        v.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _end_time(v) -> bool:
    return v is None or _finite(v)


def _integers(v) -> bool:
    return isinstance(v, list) and all(_integer(x) for x in v)


def _pairs(v) -> bool:
    return isinstance(v, list) and all(isinstance(p, list) and len(p) == 2 and _integers(p) for p in v)


def _facts(v) -> bool:
    return isinstance(v, dict) and all(isinstance(k, str) and isinstance(x, (str, int, float)) for k, x in v.items())


def _object_poses(v) -> bool:
    return isinstance(v, dict) and bool(v) and all(
        isinstance(name, str) and isinstance(pose, list) and len(pose) == 3 and all(_finite(x) for x in pose)
        and abs(pose[0]) <= 2.0 and abs(pose[1]) <= 2.0 for name, pose in v.items())


def entry_checks(statuses) -> dict:
    """``{field: (check, expected)}`` of a manifest entry."""
    return {
        "index": (_integer, "an integer >= 0"),
        "file": (_path_text, "a path of printable characters inside the session directory"),
        "status": (lambda v: v in statuses, "one of " + ", ".join(statuses)),
        "usable": (lambda v: isinstance(v, bool), "true or false"),
        "demo_type": (lambda v: v in DEMO_TYPES, "one of " + ", ".join(DEMO_TYPES)),
        "skill": (_text, "a skill name"),
        "goal_xy": (_goal, "[x, y] in metres, each within 2 m"),
        "seed": (_integer, "an integer >= 0"),
        "start_time": (_finite, "seconds"),
        "end_time": (_end_time, "seconds (null: nothing was recorded)"),
        "duration": (_finite, "seconds"),
        "started_at": (_text, "a date and time"),
        "facts": (_facts, "an object of names and strings or numbers"),
        "samples": (_integer, "an integer >= 0"),
        "keyframes": (_integer, "an integer >= 0"),
        "segments": (_integer, "an integer >= 0"),
        "keyframe_samples": (_integers, "a list of sample indices"),
        "segment_samples": (_pairs, "a list of [on, off] sample indices"),
        "events": (lambda v: isinstance(v, list) and all(_text(x) for x in v), "a list of event names"),
        "reason": (_text, "a string"),
        "recovery": (_text, "a string"),
        "note": (_text, "a string"),
        "object_poses": (_object_poses, "{object name: [x m, y m, yaw rad]}, x and y within 2 m"),
    }


def check_file_field(directory: Path, value: str, where: str) -> None:
    """Raise UserError unless ``value`` names a ``.mcap`` file inside ``directory``."""
    relative = PurePosixPath(value)
    if relative.is_absolute() or ".." in relative.parts or not relative.parts or relative.suffix != ".mcap":
        raise UserError(f"{where} field 'file': expected a relative path to a .mcap file inside the session "
                        f"directory, got {value!r}"[:300])
    target = resolved_file(directory, value, where)
    root = Path(directory).resolve()
    if root != target and root not in target.parents:
        raise UserError(f"{where} field 'file': {value!r} leads out of the session directory (to {target})"[:300])


def resolved_file(directory: Path, value: str, where: str) -> Path:
    """The real path of the entry file ``value``; raises UserError naming it
    when it cannot be resolved (a symbolic link loop, e.g. to itself)."""
    try:
        return (Path(directory) / value).resolve()
    except (RuntimeError, OSError, ValueError) as error:  # Python 3.11 raises RuntimeError on a loop
        raise UserError(f"{where} field 'file': {Path(directory) / value} cannot be resolved "
                        f"({str(error)[:100] or type(error).__name__})"[:300]) from None


def check_entries(path: Path, demos, statuses) -> None:
    """Check every entry of ``demos`` (the manifest's list); raises UserError."""
    if not isinstance(demos, list):
        raise UserError(f"{path}: 'demos' must be a list of objects with an 'index'")
    checks = entry_checks(statuses)
    seen = set()
    for number, entry in enumerate(demos):
        where = f"{path}: demos[{number}]"
        if not isinstance(entry, dict) or "index" not in entry:
            raise UserError(f"{where}: expected an object with an 'index'")
        for name, value in entry.items():
            if name not in checks:
                raise UserError(f"{where}: unknown field {name!r} (expected one of: {', '.join(checks)})"[:400])
            check, expected = checks[name]
            if not check(value):
                raise UserError(f"{where} field {name!r}: expected {expected}, got {value!r}"[:300])
        if entry["index"] in seen:
            raise UserError(f"{where} field 'index': {entry['index']} appears twice")
        seen.add(entry["index"])
        if "file" in entry:
            check_file_field(path.parent, entry["file"], where)
    check_distinct_files(path, demos)


def check_distinct_files(path: Path, demos: list) -> None:
    """Refuse two entries that name one file (by name, or through a symbolic
    link to another demonstration's file): it would be learned twice."""
    named: dict[Path, int] = {}
    for number, entry in enumerate(demos):
        value = entry.get("file", f"demos/{entry['index']:03d}.mcap")
        target = resolved_file(path.parent, value, f"{path}: demos[{number}]")
        if target in named:
            first = named[target]
            raise UserError(f"{path}: demos[{number}] field 'file': {value!r} is the file of demos[{first}] "
                            f"({target}); each demonstration needs its own file"[:400])
        named[target] = number


def check_session_facts(path: Path, session) -> None:
    """Check the manifest's session facts with the session files' table."""
    from recorder.teacher.session_config import session_fact_problem

    if not isinstance(session, dict):
        raise UserError(f"{path}: 'session' must be an object of session facts")
    problem = session_fact_problem(session)
    if problem:
        raise UserError(f"{path}: session {problem}"[:400])
