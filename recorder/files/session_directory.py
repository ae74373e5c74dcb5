"""A session directory as the daemon holds it: one daemon at a time, and
what a crash left behind put right before anything new is recorded.

``DIR/.daemon.lock`` is held with ``flock`` for the daemon's life (the
operating system releases it even after SIGKILL), so a second daemon on the
same directory is refused instead of writing beside the first; a clean exit
removes it (a killed daemon's stays, harmless: the next one locks it again).

On start every ``demos/NNN.mcap.part`` (a demonstration whose daemon died)
is rewritten into ``NNN.mcap`` by :func:`recorder.files.recovery.recover_partial`
and marked ``recovered``, not usable, in the manifest (an empty ``.part``, or
one killed before its first sample, gives a file without samples and an
entry with a ``reason``, which every reader accepts); finished files are
never touched. Manifest entries still at ``recording`` whose file was closed
(a crash between the rename and the manifest update) become ``recovered``
too, or ``interrupted`` with a note when the file is missing.

Nothing is written through a symbolic link that leads out of the session
(:func:`refuse_links_out`: ``demos/`` or ``model/`` linked elsewhere is an
error naming the link), and a session's facts are never changed under
recorded demonstrations (:func:`check_same_session`).
"""

from __future__ import annotations

import fcntl
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from recorder.files.manifest import SessionManifest
    from recorder.files.recovery import RecoveryResult


def refuse_links_out(directory, *names: str) -> None:
    """Raise ValueError if ``directory/name`` (for each name, e.g. ``demos``
    or ``model``) is a symbolic link, or lies behind one, whose target is
    outside ``directory``."""
    root = Path(directory).resolve()
    for name in names:
        path = Path(directory) / name
        target = path.resolve()
        if target != root and root not in target.parents:
            raise ValueError(f"{path}: a symbolic link out of the session directory (to {target}); "
                             "refusing to write through it, make it a plain folder")


IGNORED_FACTS = ("source",)
"""Session facts that may differ between two runs of one session (the
session file's path as typed)."""


def check_same_session(directory, recorded: dict, new: dict) -> None:
    """Raise ValueError naming the first fact that differs between the
    manifest's session facts ``recorded`` and ``new`` (facts only one side
    has are not compared): the skill first, as the fact that tells the
    sessions apart, then the others in alphabetical order."""
    for key in sorted(set(recorded) & set(new), key=lambda fact: (fact != "skill", fact)):
        if key not in IGNORED_FACTS and recorded[key] != new[key]:
            raise ValueError(f"{directory}: recorded under other session facts ({key!r} is {recorded[key]!r} "
                             f"in manifest.json, {new[key]!r} now); teach into a new directory"[:400])


def lock_directory(directory: Path):
    """Hold an exclusive lock on ``directory/.daemon.lock``; returns the open
    file (release it with :func:`unlock_directory`). Raises ValueError when
    another daemon holds it. The lock file is removed on a clean exit, so a
    lock taken on a file another daemon removed meanwhile is taken again on
    the new file."""
    path = Path(directory) / ".daemon.lock"
    for _ in range(10):
        handle = open(path, "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise ValueError(f"{directory}: another daemon is recording into this directory") from None
        try:
            same = os.path.samestat(os.fstat(handle.fileno()), os.stat(path))
        except OSError:
            same = False
        if same:
            break
        handle.close()  # the file was removed by the daemon that held it: lock the new one
    handle.seek(0)
    handle.truncate()
    handle.write(str(os.getpid()))
    handle.flush()
    return handle


def unlock_directory(directory: Path, handle) -> None:
    """Remove ``directory/.daemon.lock`` (still holding it) and release it."""
    try:
        path = Path(directory) / ".daemon.lock"
        if os.path.samestat(os.fstat(handle.fileno()), os.stat(path)):
            path.unlink()
    except (OSError, ValueError):
        pass
    handle.close()


def recover_leftovers(directory: Path, manifest: SessionManifest) -> list[RecoveryResult]:
    """Recover every partial file of ``directory/demos`` and settle the
    manifest entries (the caller saves the manifest)."""
    # imported here: the MCAP writer costs ``klfd learn`` (which only needs
    # refuse_links_out) a tenth of a second (docs/cold-start.md)
    from recorder.files.mcap_writer import PART_SUFFIX
    from recorder.files.recovery import recover_partial

    demos = Path(directory) / "demos"
    results = []
    for part in sorted(demos.glob("*.mcap" + PART_SUFFIX)):
        stem = part.name.split(".")[0]
        if not stem.isdigit():
            continue
        final = part.with_name(part.name[: -len(PART_SUFFIX)])
        if final.exists():
            print(f"teaching daemon: warning: {part} left alone, {final.name} exists", file=sys.stderr)
            continue
        result = recover_partial(part, final)
        samples = result.topic_counts.get("/joint_states", 0)
        fields = {"file": f"demos/{final.name}", "status": "recovered", "usable": False, "samples": samples,
                  "events": list(result.events), "recovery": result.stopped_at[:200]}
        if result.last_time is not None:  # a file without messages has no end; the entry says so by leaving it out
            fields["end_time"] = result.last_time
        if samples == 0:
            fields["reason"] = "no joint states were recorded before the daemon stopped"
        manifest.upsert(int(stem), **fields)
        results.append(result)
    for demo in manifest.demos:
        if demo.get("status") == "recording":
            final = Path(directory) / demo.get("file", f"demos/{demo['index']:03d}.mcap")
            demo["status"] = "recovered" if final.exists() else "interrupted"
            demo["usable"] = False
            if not final.exists():
                demo["note"] = "file missing"
    return results
