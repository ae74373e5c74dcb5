"""Summarise what is in a session directory, an MCAP demonstration or a model file.

- a session directory: its facts, every demonstration with status, samples,
  keyframes and beans (and, for a skill of several objects, where each
  object stood), and which models and recordings exist; every listed
  file is opened and checked (readable summary, its joint-state count
  against the manifest's), and each problem is printed as one line on
  stderr (exit code 1);
- ``NNN.mcap``: channels with message counts, metadata records, attachments
  (or that the file has no summary, i.e. it was not closed), then every
  record and CRC is checked (a damaged file is one line on stderr, exit 2);
- ``*.spd.json`` / ``klfd.task_spd.json`` / ``gmm_gmr.json`` / ``gmm_gmr.task.json``: the model's size and
  parameters.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from klfd.errors import UserError

HELP = "summarise a session directory, an MCAP file or a model"

EXAMPLES = """examples:
  klfd inspect runs/quick/scoop
  klfd inspect runs/quick/scoop/demos/000.mcap
  klfd inspect runs/quick/scoop/model/klfd.spd.json
"""

SESSION_FILES = ("teach.rrd", "learn.rrd", "evaluate.rrd", "model/klfd.spd.json", "model/gmm_gmr.json", "metrics.csv")


def configure(parser) -> None:
    parser.add_argument("path", metavar="PATH", help="session directory, .mcap file or model .json")


def run(args) -> int:
    path = Path(args.path)
    if not path.exists():
        raise UserError(f"{path}: no such file or directory")
    if path.is_dir():
        return _inspect_session(path)
    if path.suffix == ".mcap":
        return _inspect_mcap(path)
    if path.suffix == ".json":
        _inspect_model(path)
        return 0
    raise UserError(f"{path}: expected a session directory, a .mcap file or a model .json")


def _inspect_session(directory: Path) -> int:
    from recorder.files.session_audit import audit_session

    audit = audit_session(directory)
    manifest = audit.manifest
    if not manifest.demos and not (directory / "demos").is_dir():
        raise UserError(f"{directory}: not a session directory (no manifest.json and no demos/)")
    facts = manifest.session
    print(f"session {directory}: skill {facts.get('skill', '?')}, {len(manifest.demos)} demonstrations")
    for key in sorted(k for k in facts if k != "skill"):
        print(f"  {key}: {facts[key]}")
    print(f"  {'index':>5}  {'type':10}  {'status':11}  {'usable':6}  {'samples':>7}  {'keyframes':>9}  file (checked)")
    for demo in manifest.demos:
        relative = demo.get("file", f"demos/{demo['index']:03d}.mcap")
        print(f"  {demo['index']:5d}  {str(demo.get('demo_type', '?')):10}  {str(demo.get('status', '?')):11}  "
              f"{str(demo.get('usable', '?')):6}  {demo.get('samples', '?')!s:>7}  {demo.get('keyframes', '?')!s:>9}  "
              f"{relative} ({audit.files.get(relative, '?')})")
        if isinstance(demo.get("object_poses"), dict):  # a skill of several objects: where each stood
            print("         objects: " + ", ".join(_placement_text(name, pose)
                                                  for name, pose in demo["object_poses"].items()))
    for name in SESSION_FILES:
        target = directory / name
        state = f"{target.stat().st_size / 1e6:.2f} MB" if target.exists() else "absent"
        print(f"  {name:20} {state}")
    for problem in audit.problems:
        print(f"klfd inspect: {problem}", file=sys.stderr)
    return 1 if audit.problems else 0


def _placement_text(name: str, pose) -> str:
    """``bowl (0.740, -0.100) m, yaw -14.0°`` of a manifest ``object_poses`` entry [x m, y m, yaw rad]."""
    import math

    try:
        x, y, yaw = (float(v) for v in pose)
    except (TypeError, ValueError):
        return f"{name} {pose!r}"[:80]
    return f"{name} ({x:.3f}, {y:.3f}) m, yaw {math.degrees(yaw):.1f}°"


def _inspect_mcap(path: Path) -> int:
    from recorder.files.session_audit import open_summary

    with open(path, "rb") as stream:
        reader, summary = open_summary(path, stream)
        statistics = summary.statistics
        print(f"{path}: {statistics.message_count} messages, "
              f"{(statistics.message_end_time - statistics.message_start_time) * 1e-9:.2f} s")
        for channel_id, channel in sorted(summary.channels.items()):
            schema = summary.schemas.get(channel.schema_id)
            count = statistics.channel_message_counts.get(channel_id, 0)
            print(f"  {channel.topic:24} {schema.name if schema else '?':32} {count:7d}")
        try:
            for record in reader.iter_metadata():
                print(f"  metadata {record.name}: {json.dumps(dict(record.metadata))[:300]}")
            for attachment in reader.iter_attachments():
                print(f"  attachment {attachment.name} ({attachment.media_type}, {len(attachment.data)} bytes)")
        except Exception as error:  # noqa: BLE001 - a summary pointing at damaged records
            raise UserError(f"{path}: damaged metadata or attachment records ({type(error).__name__})") from None
    check_integrity(path)
    return 0


def check_integrity(path: Path) -> None:
    """Every record and CRC of an MCAP file (``recorder.files.mcap_bulk_reader``); UserError in one line."""
    from recorder.files.mcap_bulk_reader import read_mcap

    try:
        contents = read_mcap(path, ())
        contents.gather(contents.topics)
    except Exception as error:  # noqa: BLE001 - any failure means damaged bytes
        raise UserError(f"{path}: damaged ({type(error).__name__}: {str(error)[:200]})") from None


def _inspect_model(path: Path) -> None:
    from klfd.errors import ModelFormatError
    from klfd.json_limits import read_json

    document = read_json(path, "model file", ModelFormatError)  # bounded depth and size (klfd.json_limits)
    kind = document.get("format") if isinstance(document, dict) else None
    if kind == "klfd.spd":
        from klfd.spd.model import SPD

        model = SPD.load(path)
        print(f"{path}: SPD with {len(model.means)} clusters over {model.means.shape[1]} state dimensions, "
              f"{float(sum(model.durations)):.2f} s, members per cluster {list(map(int, model.member_counts))}")
    elif kind == "klfd.gmm_gmr":
        from klfd.gmm_gmr.gmm_gmr import GMMGMR

        model = GMMGMR.load(path)
        print(f"{path}: GMM+GMR with {len(model.priors)} components over time and {model.means.shape[1] - 1} "
              f"state dimensions, trained on {len(model.aligned_states)} aligned demonstrations")
    elif kind == "klfd.task_spd":
        from klfd.task_spd import TaskParameterisedSPD

        try:
            model = TaskParameterisedSPD.load(path)
        except ValueError as error:
            raise UserError(f"{path}: {str(error).splitlines()[0]}"[:300]) from None
        first = model.frame_model(model.frame_names[0])
        print(f"{path}: task-parameterised SPD with {len(first.means)} clusters over {first.means.shape[1]} state "
              f"dimensions, {float(sum(first.durations)):.2f} s, frames {', '.join(model.frame_names)}")
    elif kind == "klfd.task_gmm_gmr":
        from klfd.gmm_gmr.task_gmm_gmr import TaskGMMGMR

        model = TaskGMMGMR.load(path)
        print(f"{path}: TP-GMM+GMR with {model.n_components} components over time and {model.n_dims} state "
              f"dimensions, {float(model.aligned_times[-1]):.2f} s, frames {', '.join(model.frame_names)}")
    else:
        raise UserError(f"{path}: 'format' is {kind!r}, expected 'klfd.spd', 'klfd.task_spd', "
                        "'klfd.task_gmm_gmr' or 'klfd.gmm_gmr.gmm_gmr'")
