"""The session manifest, ``DIR/manifest.json``: every demonstration and its status.

::

    {"format": "klfd.session_manifest", "version": 1,
     "session": {...session facts: skill, name, goal locations, ...},
     "demos": [{"index": 0, "file": "demos/000.mcap", "status": "complete",
                "usable": true, "demo_type": "trajectory", "goal_xy": [x, y],
                "seed": 11, "samples": 2400, "keyframes": 0, "segments": 0,
                "start_time": 0.0, "end_time": 10.0, ...}, ...]}

Statuses: ``recording`` (file still ``.part``), ``complete`` (ended by the
teacher), ``discarded`` (the teacher discarded it; the file is kept),
``interrupted`` (closed cleanly by SIGTERM, Ctrl-C or shutdown before its
end), ``recovered`` (rewritten from a crashed ``.part``), ``failed`` (ended
by the daemon when the simulation became non-finite; the file holds the
samples before that, the world was rebuilt). Only ``complete``
demonstrations are ``usable`` by default; a person may set ``usable`` on an
interrupted or recovered one by editing the file.

Reading checks every field (``recorder.files.manifest_checks``): a damaged or
mistyped manifest is a one-line error naming the file, entry and field, and
no entry's ``file`` may lead out of the session directory.

Every write goes to a temporary file that is fsynced and renamed over the
manifest, so a crash leaves either the old or the new manifest, never half.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from klfd.errors import UserError
from recorder.files.bounded_json import loads_bounded
from recorder.files.manifest_checks import check_entries, check_session_facts

FORMAT = "klfd.session_manifest"
VERSION = 1
STATUSES = ("recording", "complete", "discarded", "interrupted", "recovered", "failed")


class SessionManifest:
    """In-memory manifest of one session directory; :meth:`save` writes it atomically."""

    def __init__(self, directory, session: dict | None = None, demos: list[dict] | None = None) -> None:
        self.directory = Path(directory)
        self.session = dict(session or {})
        self.demos = list(demos or [])

    @property
    def path(self) -> Path:
        return self.directory / "manifest.json"

    @classmethod
    def load(cls, directory) -> "SessionManifest":
        """Read ``directory/manifest.json``; an absent file gives an empty manifest."""
        directory = Path(directory)
        path = directory / "manifest.json"
        if not path.exists():
            return cls(directory)
        try:
            text = path.read_text()
        except (OSError, ValueError) as error:
            raise UserError(f"{path}: not a readable JSON manifest ({error})") from None
        try:
            data = loads_bounded(text, str(path))
        except ValueError as error:
            message = str(error)
            raise UserError(message if message.startswith(str(path)) else
                            f"{path}: not a readable JSON manifest ({message})") from None
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise UserError(f"{path}: 'format' is not {FORMAT!r}")
        if data.get("version") != VERSION:
            raise UserError(f"{path}: unknown manifest version {data.get('version')!r}, expected {VERSION}")
        unknown = sorted(set(data) - {"format", "version", "session", "demos"})
        if unknown:
            raise UserError(f"{path}: unknown key {unknown[0]!r} (expected format, version, session, demos)")
        demos = data.get("demos")
        check_entries(path, demos, STATUSES)
        session = data.get("session") or {}
        check_session_facts(path, session)
        return cls(directory, session, demos)

    def entry(self, index: int) -> dict | None:
        for demo in self.demos:
            if demo.get("index") == index:
                return demo
        return None

    def next_index(self) -> int:
        """One past the highest index in the manifest or among the files in ``demos/``."""
        used = [int(d["index"]) for d in self.demos]
        demos_dir = self.directory / "demos"
        if demos_dir.is_dir():
            for path in demos_dir.iterdir():
                stem = path.name.split(".")[0]
                if stem.isdigit():
                    used.append(int(stem))
        return max(used, default=-1) + 1

    def upsert(self, index: int, **fields) -> dict:
        """Create or update the entry of demonstration ``index``."""
        if "status" in fields and fields["status"] not in STATUSES:
            raise ValueError(f"manifest status: expected one of {STATUSES}, got {fields['status']!r}")
        demo = self.entry(index)
        if demo is None:
            demo = {"index": index}
            self.demos.append(demo)
            self.demos.sort(key=lambda d: d["index"])
        demo.update(fields)
        return demo

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "session": self.session, "demos": self.demos}

    def save(self) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        text = json.dumps(self.to_dict(), indent=2, sort_keys=False) + "\n"
        handle, temporary = tempfile.mkstemp(prefix=".manifest.", suffix=".tmp", dir=self.directory)
        try:
            os.fchmod(handle, 0o644)
            with os.fdopen(handle, "w") as stream:
                stream.write(text)
                stream.flush()
                os.fsync(stream.fileno())
            os.replace(temporary, self.path)
        except BaseException:
            if os.path.exists(temporary):
                os.unlink(temporary)
            raise
