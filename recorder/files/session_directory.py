"""A session directory as the daemon holds it: one daemon at a time, and
what a crash left behind put right before anything new is recorded.

``DIR/.daemon.lock`` is held with ``flock`` for the daemon's life (the
operating system releases it even after SIGKILL), so a second daemon on the
same directory is refused instead of writing beside the first.

On start every ``demos/NNN.mcap.part`` (a demonstration whose daemon died)
is rewritten into ``NNN.mcap`` by :func:`recorder.files.recovery.recover_partial`
and marked ``recovered``, not usable, in the manifest; finished files are
never touched. Manifest entries still at ``recording`` whose file was closed
(a crash between the rename and the manifest update) become ``recovered``
too, or ``interrupted`` with a note when the file is missing.
"""

from __future__ import annotations

import fcntl
import os
import sys
from pathlib import Path

from recorder.files.manifest import SessionManifest
from recorder.files.mcap_writer import PART_SUFFIX
from recorder.files.recovery import RecoveryResult, recover_partial


def lock_directory(directory: Path):
    """Hold an exclusive lock on ``directory/.daemon.lock``; returns the open
    file (close it to release). Raises ValueError when another daemon holds it."""
    handle = open(Path(directory) / ".daemon.lock", "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise ValueError(f"{directory}: another daemon is recording into this directory") from None
    handle.seek(0)
    handle.truncate()
    handle.write(str(os.getpid()))
    handle.flush()
    return handle


def recover_leftovers(directory: Path, manifest: SessionManifest) -> list[RecoveryResult]:
    """Recover every partial file of ``directory/demos`` and settle the
    manifest entries (the caller saves the manifest)."""
    demos = Path(directory) / "demos"
    results = []
    for part in sorted(demos.glob("*.mcap" + PART_SUFFIX)):
        stem = part.name.split(".")[0]
        if not stem.isdigit():
            continue
        final = part.with_name(part.name[: -len(PART_SUFFIX)])
        if final.exists():
            print(f"klfd daemon: warning: {part} left alone, {final.name} exists", file=sys.stderr)
            continue
        result = recover_partial(part, final)
        manifest.upsert(
            int(stem), file=f"demos/{final.name}", status="recovered", usable=False,
            samples=result.topic_counts.get("/joint_states", 0), events=list(result.events),
            end_time=result.last_time, recovery=result.stopped_at[:200],
        )
        results.append(result)
    for demo in manifest.demos:
        if demo.get("status") == "recording":
            final = Path(directory) / demo.get("file", f"demos/{demo['index']:03d}.mcap")
            demo["status"] = "recovered" if final.exists() else "interrupted"
            demo["usable"] = False
            if not final.exists():
                demo["note"] = "file missing"
    return results
