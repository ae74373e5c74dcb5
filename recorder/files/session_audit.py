"""Check a session directory's files against its manifest, trusting neither.

For every manifest entry the file is opened: its MCAP summary must read,
its ``/joint_states`` count must equal the entry's ``samples`` (when
given), and it must pass every check ``klfd learn`` makes before using a
file (``recorder.files.session_reader.read_demo_file``: CRCs, finite and
physically possible states, its own facts agreeing with the manifest), so
``klfd inspect`` reports what ``learn`` would refuse. Files in ``demos/``
the manifest does not list (a ``.part`` left by a crash, or a stray copy)
are reported too. ``klfd inspect DIR`` prints the result; the test suite's
random command sequences use it after each run.

A file that holds no samples is a problem only when the manifest marks it
usable: a demonstration recovered from a crash before its first sample
(or a ``start`` that left an empty file) is listed as not usable, and
reported as such, without failing the whole session.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from klfd.errors import UserError
from recorder.files.manifest import SessionManifest
from recorder.files.mcap_writer import PART_SUFFIX

JOINT_STATES = "/joint_states"


def open_summary(path: Path, stream):
    """(reader, summary) of an MCAP file; raises UserError in one line."""
    from mcap.reader import make_reader

    try:
        reader = make_reader(stream)
        summary = reader.get_summary()
    except Exception as error:  # noqa: BLE001 - any failure means the file cannot be read as MCAP
        detail = str(error).splitlines()[0][:120] if str(error) else type(error).__name__
        if Path(path).stat().st_size == 0:
            raise UserError(f"{path}: empty file, not an MCAP recording") from None
        raise UserError(f"{path}: not a readable MCAP file ({detail}); a file the daemon did not close is "
                        "recovered by starting the daemon on its session again") from None
    if summary is None or summary.statistics is None:
        raise UserError(f"{path}: no MCAP summary (the file was not closed cleanly)")
    return reader, summary


def used_by_learning(entry: dict) -> bool:
    """Whether ``klfd learn`` would use the manifest ``entry`` (as ``read_session`` decides)."""
    status = entry.get("status")
    return status not in ("discarded", "recording") and entry.get("usable", status in (None, "complete")) is True


NOTE = "not usable"
"""Start of a verdict that is reported but is no problem: an intact file
that holds no samples and is not used, or whose samples make no
demonstration of its type (learning skips it)."""


def check_demo_file(path: Path, entry: dict, session: dict | None = None) -> str:
    """``"ok"``, a note starting with :data:`NOTE`, or what is wrong with the
    demonstration file ``path`` listed by the manifest ``entry`` of a session
    with facts ``session``."""
    from recorder.files.session_reader import DemoFileError, UnusableDemonstration, read_demo_file

    if not path.is_file():
        return "missing"
    try:
        with open(path, "rb") as stream:
            _, summary = open_summary(path, stream)
        channels = [cid for cid, c in summary.channels.items() if c.topic == JOINT_STATES]
        samples = sum(summary.statistics.channel_message_counts.get(cid, 0) for cid in channels)
        if samples == 0:
            return (f"{NOTE}: no {JOINT_STATES} messages" if not used_by_learning(entry)
                    else f"no {JOINT_STATES} messages")
        if isinstance(entry.get("samples"), int) and entry["samples"] != samples:
            return f"{samples} joint-state samples, the manifest says {entry['samples']}"
        demo = read_demo_file(path, entry.get("index"), entry.get("status"), entry.get("usable"),
                              entry.get("goal_xy"), session=session, entry=entry)
        demo.joint_positions  # noqa: B018 - decodes every other channel (what replays and viewers read)
    except UnusableDemonstration as error:
        return f"{NOTE} for learning: " + str(error).split(": ", 1)[-1].removeprefix("not a usable ")
    except (UserError, DemoFileError) as error:
        return str(error).split(": ", 1)[-1] if str(error).startswith(str(path)) else str(error)
    except Exception as error:  # noqa: BLE001 - a summary that points at damaged records
        return f"damaged records ({type(error).__name__})"
    return "ok"


@dataclass
class SessionAudit:
    """``manifest``; ``files``: entry file (relative) -> "ok" or the problem;
    ``problems``: one line per problem, naming the file."""

    manifest: SessionManifest
    files: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)


def audit_session(directory) -> SessionAudit:
    """Check every file of a session directory (the manifest is validated
    as it is read; a bad one raises UserError)."""
    directory = Path(directory)
    audit = SessionAudit(SessionManifest.load(directory))
    for entry in audit.manifest.demos:
        relative = entry.get("file", f"demos/{entry['index']:03d}.mcap")
        partial = directory / (relative + PART_SUFFIX)
        if entry.get("status") == "recording" and partial.is_file():
            audit.files[relative] = "being recorded"
            audit.files[relative + PART_SUFFIX] = "being recorded"
            continue
        check = check_demo_file(directory / relative, entry, audit.manifest.session)
        audit.files[relative] = check
        if check != "ok" and not check.startswith(NOTE):
            audit.problems.append(f"{directory / relative}: {check}")
    demos = directory / "demos"
    for path in sorted(demos.glob("*.mcap*")) if demos.is_dir() else []:
        if f"demos/{path.name}" not in audit.files:
            partial = path.name.endswith(".part")
            audit.problems.append(f"{path}: not listed in the manifest" + (
                " (a partial file; start the daemon on this directory to recover it)" if partial else ""))
    return audit
