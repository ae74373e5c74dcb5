"""Recording files: one ``.rrd`` per stage with its blueprints beside it.

Layout next to a recording ``DIR/learn.rrd`` (same for teach and evaluate):

- ``DIR/learn.rrd``: the data; its default blueprint is embedded too;
- ``DIR/learn.rbl``: the blueprint ``klfd view`` opens by default;
- ``DIR/learn.<view>.rbl``: one blueprint per view (``klfd view --view
  <view>``), e.g. ``learn.alignment.rbl``.

A blueprint only applies to recordings of the same application id. Each
stage has its id (:data:`APPLICATION_IDS`), followed, for a session's
recordings, by the session's skill and name from its manifest
(:func:`session_application_id`, e.g. ``klfd_learn-scoop-scoop-small``), so
the viewer names a recording by what it holds rather than by its file path;
its blueprints are saved with the same id. Files are written under a
temporary name (``*.part``) and renamed when complete, so a reader never sees
half a file under the final name. Recordings are written without the
wall-clock ``log_time`` timeline (deterministic and smaller files).
"""

from __future__ import annotations

import os
import re
import uuid
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from klfd.atomic_files import replacing

#: Application id of each stage's recording (blueprints must match it).
APPLICATION_IDS = {
    "teach": "klfd_teach",
    "learn": "klfd_learn",
    "evaluate": "klfd_evaluate",
    "letters": "klfd_letters",
}


def application_id(stage: str, skill: str | None = None, session: str | None = None) -> str:
    """The application id of a stage ("teach", "learn", "evaluate", "letters"),
    with ``-<skill>`` and ``-<session>`` when given. Rerun 0.41 takes only
    letters, digits, ``_`` and ``-`` as they are (it rewrites other ids and
    appends a hash), so other characters of the parts become ``_``."""
    try:
        base = APPLICATION_IDS[stage]
    except KeyError:
        raise ValueError(f"unknown recording stage {stage!r}; expected one of {sorted(APPLICATION_IDS)}") from None
    return "-".join([base, *(re.sub(r"[^A-Za-z0-9_-]", "_", str(part)) for part in (skill, session) if part)])


def session_application_id(stage: str, directory, skill: str | None = None) -> str:
    """:func:`application_id` of ``stage`` for the session in ``directory``:
    the skill (else ``skill``) and name of its ``manifest.json`` (the
    directory's name when the manifest names none); the stage's own id when
    there is no readable manifest."""
    from klfd.errors import UserError
    from recorder.files.manifest import SessionManifest

    directory = Path(directory)
    if not (directory / "manifest.json").is_file():
        return application_id(stage)
    try:
        session = SessionManifest.load(directory).session
    except UserError:
        return application_id(stage)
    return application_id(stage, session.get("skill") or skill, session.get("name") or directory.resolve().name)


def new_recording(stage: str, recording_id: str | None = None, app_id: str | None = None) -> rr.RecordingStream:
    """A fresh recording stream for ``stage`` (not the global one), with the
    wall-clock timelines off. ``recording_id`` defaults to a random UUID;
    ``app_id`` (e.g. :func:`session_application_id`) to the stage's id."""
    rec = rr.RecordingStream(app_id or application_id(stage), recording_id=recording_id or str(uuid.uuid4()))
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    return rec


def partial_path(path: str | Path) -> Path:
    """Where a recording is written until it is complete: ``<path>.part``."""
    path = Path(path)
    return path.with_name(path.name + ".part")


def blueprint_path(rrd_path: str | Path, view: str | None = None) -> Path:
    """``DIR/NAME.rbl`` (default view) or ``DIR/NAME.<view>.rbl``."""
    rrd_path = Path(rrd_path)
    suffix = ".rbl" if view is None else f".{view}.rbl"
    return rrd_path.with_name(rrd_path.stem + suffix)


def save_blueprint(blueprint: rrb.Blueprint, app_id: str, path: str | Path) -> Path:
    """Write one ``.rbl`` (through a temporary name)."""
    path = Path(path)
    with replacing(path) as temporary:
        blueprint.save(app_id, str(temporary))
    return path


def save_blueprints(rrd_path: str | Path, app_id: str, default: rrb.Blueprint,
                    views: dict[str, rrb.Blueprint]) -> list[Path]:
    """Write the default blueprint and one per view beside ``rrd_path``;
    returns the paths written."""
    written = [save_blueprint(default, app_id, blueprint_path(rrd_path))]
    for name, blueprint in views.items():
        written.append(save_blueprint(blueprint, app_id, blueprint_path(rrd_path, name)))
    return written


def finish(rec: rr.RecordingStream, temporary: Path, final: Path) -> Path:
    """Flush and close ``rec`` (which was saving to ``temporary``) and rename
    the file to ``final``."""
    rec.flush()
    rec.disconnect()
    os.replace(temporary, final)
    return final
