"""Mouse demonstrations saved as files, one JSON document each (§5.1.2).

The browser page (:mod:`workstation.letters.collect`) saves what the teacher did
as a list of events: a click is one keyframe, a drag the pointer samples
of one trajectory segment. Version 1 of the document::

    {"format": "klfd.letters.demonstration", "version": 1,
     "letter": "P", "type": "HD",
     "canvas": {"width": 320, "height": 320},
     "events": [{"kind": "click", "t": 0.0, "x": 100, "y": 270},
                {"kind": "drag", "points": [[t, x, y], ...]}, ...]}

``t`` is seconds (any origin; the demonstration starts at 0), ``x`` and
``y`` canvas pixels (``y`` down). The declared ``type`` must match the
events: TD one drag and no click, KD clicks only, HD both.

Rules (choices where the paper is silent):

- Pointer events may share a timestamp; within a drag, a sample whose time
  does not increase replaces the previous one. Times decreasing anywhere,
  or a click not after the previous event, are an error.
- A demonstration with fewer than two points, a drag without movement (all
  its samples at one position) and every malformed field are errors naming
  the file and the field.
- Two drags with no click between them become one trajectory segment
  (``klfd.Demonstration`` separates segments by keyframes only).

Files are written to a temporary name and linked into place, never
overwriting: ``<letter>_<type>_<NNN>.json``.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from klfd.demonstration import Demonstration
from klfd.errors import UserError
from klfd.letters import INPUT_TYPES, LETTERS
from klfd.letters.geometry import CANVAS_HEIGHT, CANVAS_WIDTH
from klfd.versioned_documents import check_header

FORMAT = "klfd.letters.demonstration"
VERSION = 1


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise UserError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _drag_samples(points, where: str) -> np.ndarray:
    """(n, 3) [t, x, y] of one drag with non-increasing times merged."""
    if not isinstance(points, list) or not points:
        raise UserError(f"{where}.points: expected a non-empty list of [t, x, y]")
    rows: list[list[float]] = []
    for k, point in enumerate(points):
        if not isinstance(point, list) or len(point) != 3:
            raise UserError(f"{where}.points[{k}]: expected [t, x, y], got {point!r}")
        row = [_number(v, f"{where}.points[{k}]") for v in point]
        if rows and row[0] < rows[-1][0]:
            raise UserError(f"{where}.points[{k}]: time {row[0]} goes back from {rows[-1][0]}")
        if rows and row[0] == rows[-1][0]:
            rows[-1] = row
        else:
            rows.append(row)
    samples = np.asarray(rows)
    if np.all(samples[:, 1:] == samples[0, 1:]):
        raise UserError(f"{where}: a drag with no movement (all {len(points)} samples at {samples[0, 1:].tolist()})")
    return samples


def document_to_demonstration(document, source: str = "demonstration") -> tuple[str, str, Demonstration]:
    """Check a document (module docstring) and build its demonstration.

    Returns
    -------
    (letter, type, klfd.Demonstration)
        State ``[x, y]`` pixels, time from 0 s, clicks marked as keyframes.

    Raises
    ------
    klfd.errors.UserError
        Naming ``source`` and the field.
    """
    check_header(document, source, FORMAT, VERSION, error=UserError)
    letter, kind = document.get("letter"), document.get("type")
    if letter not in LETTERS:
        raise UserError(f"{source}: field 'letter' must be one of {', '.join(LETTERS)}, got {letter!r}")
    if kind not in INPUT_TYPES:
        raise UserError(f"{source}: field 'type' must be one of {', '.join(INPUT_TYPES)}, got {kind!r}")
    canvas = document.get("canvas")
    if canvas != {"width": CANVAS_WIDTH, "height": CANVAS_HEIGHT}:
        raise UserError(f"{source}: field 'canvas' must be {{'width': {CANVAS_WIDTH}, 'height': {CANVAS_HEIGHT}}}, "
                        f"got {canvas!r}")
    events = document.get("events")
    if not isinstance(events, list):
        raise UserError(f"{source}: field 'events' must be a list")
    parts: list[np.ndarray] = []
    marks: list[np.ndarray] = []
    n_clicks, n_drags = 0, 0
    for i, event in enumerate(events):
        where = f"{source}: events[{i}]"
        if not isinstance(event, dict) or event.get("kind") not in ("click", "drag"):
            raise UserError(f"{where}: expected an object with 'kind' 'click' or 'drag'")
        if event["kind"] == "click":
            samples = np.asarray([[_number(event.get(k), f"{where}.{k}") for k in ("t", "x", "y")]])
            n_clicks += 1
        else:
            samples = _drag_samples(event.get("points"), where)
            n_drags += 1
        if parts and samples[0, 0] <= parts[-1][-1, 0]:
            raise UserError(f"{where}: starts at t = {samples[0, 0]}, "
                            f"not after the previous event (t = {parts[-1][-1, 0]})")
        parts.append(samples)
        marks.append(np.full(len(samples), event["kind"] == "click"))
    n_points = sum(len(p) for p in parts)
    if n_points < 2:
        raise UserError(f"{source}: a demonstration needs at least two points, got {n_points}")
    expected = {"TD": n_drags == 1 and n_clicks == 0, "KD": n_drags == 0, "HD": n_drags > 0 and n_clicks > 0}
    if not expected[kind]:
        need = {"TD": "one drag and no click", "KD": "clicks only", "HD": "clicks and drags"}[kind]
        raise UserError(f"{source}: declared type {kind} needs {need}, got {n_clicks} click(s) and {n_drags} drag(s)")
    samples = np.concatenate(parts)
    keyframe = np.concatenate(marks)
    try:
        demo = Demonstration(samples[:, 0] - samples[0, 0], samples[:, 1:], None if kind == "TD" else keyframe)
    except ValueError as error:
        raise UserError(f"{source}: {error}") from None
    return letter, kind, demo


def demonstration_document(letter: str, kind: str, demo: Demonstration) -> dict:
    """The document of a demonstration: keyframes as clicks, each trajectory
    segment as a drag (the inverse of :func:`document_to_demonstration`)."""
    events = []
    for i in demo.keyframe_indices:
        events.append((int(i),
                       {"kind": "click", "t": float(demo.t[i]), "x": float(demo.x[i, 0]), "y": float(demo.x[i, 1])}))
    for start, stop in demo.trajectory_segments:
        points = np.column_stack([demo.t[start:stop], demo.x[start:stop, :2]]).tolist()
        events.append((start, {"kind": "drag", "points": points}))
    return {
        "format": FORMAT,
        "version": VERSION,
        "letter": letter,
        "type": kind,
        "canvas": {"width": CANVAS_WIDTH, "height": CANVAS_HEIGHT},
        "events": [event for _, event in sorted(events, key=lambda item: item[0])],
    }


def read_demonstration_file(path) -> tuple[str, str, Demonstration]:
    """Read and check one file; UserError names the file on any problem."""
    path = Path(path)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise UserError(f"{path}: not a readable JSON demonstration ({error})") from None
    return document_to_demonstration(document, str(path))


def read_directory(directory) -> tuple[dict[tuple[str, str], list[tuple[Path, Demonstration]]], list[str]]:
    """Every ``*.json`` demonstration in ``directory``, grouped by (letter, type).

    Returns
    -------
    cells : dict (letter, type) -> list of (path, klfd.Demonstration), by file name
    problems : list of str
        One line per file that could not be used, naming it.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise UserError(f"{directory}: not a directory of demonstrations")
    cells: dict[tuple[str, str], list[tuple[Path, Demonstration]]] = {}
    problems: list[str] = []
    for path in sorted(directory.glob("*.json")):
        try:
            letter, kind, demo = read_demonstration_file(path)
        except UserError as error:
            problems.append(str(error))
            continue
        cells.setdefault((letter, kind), []).append((path, demo))
    return cells, problems


def save_document(directory, document) -> Path:
    """Check ``document`` and write it as ``<letter>_<type>_<NNN>.json`` in
    ``directory`` (created if needed) with the next free number; the file
    appears whole (temporary file, then a link that never overwrites)."""
    letter, kind, _ = document_to_demonstration(document, "submitted demonstration")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=".demo-", suffix=".json.part", dir=directory)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            json.dump(document, stream)
            stream.flush()
            os.fsync(stream.fileno())
        number = len(list(directory.glob(f"{letter}_{kind}_*.json"))) + 1
        while True:
            target = directory / f"{letter}_{kind}_{number:03d}.json"
            try:
                os.link(temporary, target)
                return target
            except FileExistsError:
                number += 1
    finally:
        os.unlink(temporary)
