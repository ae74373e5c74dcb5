"""Seeded fuzzing of model files (klfd/json_limits.py, klfd/model_bounds.py,
klfd/spd.py, klfd/gmm_gmr/gmm_gmr_format.py).

An SPD and a GMM+GMR model learned from the six recorded pours
(tests/data/pour_demonstrations.npz) are mutated: bit flips, truncations,
type swaps, huge, tiny and non-finite numbers, deep nesting, zero
quaternions. Every mutated file is read the two ways the commands read
models: ``klfd inspect FILE`` and evaluation's loader (load, reproduce at
100 Hz, check the pose; ``evaluation.session_plan``). Each must end in
success or a one-line error that starts with the file's name; never a
traceback, never more than a few seconds, and the session's current model
files are never changed.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import random
import signal
import time
from pathlib import Path

import numpy as np
import pytest

import klfd
from klfd.demonstration import Demonstration
from klfd.errors import UserError
from workstation.cli.main import main
from workstation.presets import ROBOT

DATA = Path(__file__).resolve().parents[1] / "data" / "pour_demonstrations.npz"
SEED = 23
CASES_PER_MODEL = 300
CASE_LIMIT_S = 5
MUTATIONS = ("bit flip", "truncation", "type swap", "number", "deep nesting", "zero quaternion")
NUMBERS = ("1e300", "-1e300", "1e400", "-1e400", "NaN", "Infinity", "-Infinity", "1e5", "1e-300", "0", "-1",
           "1" + "0" * 400, "9" * 5000, "2.5e-7", "1e12")


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """A session folder holding the current models (klfd, gmm_gmr), and their texts."""
    with np.load(DATA) as data:
        demos = [Demonstration(data[f"t{i}"][::4], data[f"x{i}"][::4].astype(float)) for i in range(3)]
    session = tmp_path_factory.mktemp("current")
    spd = klfd.learn_stages(demos, ROBOT).spd
    gmm = klfd.GMMGMR(n_components=3, quaternion_start=3, max_iter=20).fit(demos)
    spd.save(session / "model" / "klfd.spd.json")
    gmm.save(session / "model" / "gmm_gmr.json")
    return session, {"klfd": (session / "model" / "klfd.spd.json").read_text(),
                     "gmm_gmr": (session / "model" / "gmm_gmr.json").read_text()}


def _leaves(value, path=()):
    """Every (path, value) of a parsed document, containers included."""
    yield path, value
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _leaves(item, path + (key,))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _leaves(item, path + (index,))


def _replace(document, path, text_of_value: str) -> str:
    """The document's JSON with the value at ``path`` replaced by raw JSON
    text (the document is changed only while it is written)."""
    if not path:
        return text_of_value
    marker = "\u0001MARK\u0001"
    target = document
    for part in path[:-1]:
        target = target[part]
    original = target[path[-1]]
    target[path[-1]] = marker
    try:
        return json.dumps(document).replace(json.dumps(marker), text_of_value)
    finally:
        target[path[-1]] = original


class _Model:
    """A model's text, its parsed document and the paths mutations pick from (computed once)."""

    def __init__(self, text: str):
        self.text = text
        self.document = json.loads(text)
        leaves = list(_leaves(self.document))
        self.shallow = [path for path, _ in leaves if len(path) <= 3]
        self.top = [path for path, _ in leaves if len(path) <= 2]
        self.numbers = [path for path, value in leaves
                        if isinstance(value, (int, float)) and not isinstance(value, bool)]


def _mutate(model: _Model, kind: str, rng: random.Random) -> str | bytes:
    text = model.text
    if kind == "bit flip":
        data = bytearray(text.encode())
        for _ in range(rng.choice((1, 1, 2, 8))):
            index = rng.randrange(len(data))
            data[index] ^= 1 << rng.randrange(8)
        return bytes(data)
    if kind == "truncation":
        return text[: rng.randrange(len(text))]
    document = model.document
    if kind == "type swap":
        path = rng.choice(model.shallow)
        return _replace(document, path, rng.choice(('"text"', "null", "true", "{}", "[]", "[[1, 2], [3]]", "7",
                                                    '{"format": "klfd.spd"}', "-0.0")))
    if kind == "number":
        return _replace(document, rng.choice(model.numbers), rng.choice(NUMBERS))
    if kind == "deep nesting":
        depth = rng.choice((65, 1000, 200_000))
        path = rng.choice(model.top)
        return _replace(document, path, "[" * depth + "1" + "]" * depth)
    # zero quaternion in one mean (columns 3..6 of the SPD, 4..7 of the mixture's time-first means)
    means = np.array(document["means"], dtype=float)
    means[rng.randrange(len(means)), (3 if document["format"] == "klfd.spd" else 4):][:4] = 0.0
    return json.dumps({**document, "means": means.tolist()})


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang()


def _one_line_error_or_success(run, path: Path) -> str:
    """Run ``run()``; "ok", or "refused" when it raised UserError naming the file in one line."""
    try:
        run()
    except UserError as error:
        message = str(error)
        assert message.startswith(str(path)) and "\n" not in message, message
        return "refused"
    return "ok"


def _inspect(path: Path) -> str:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(["inspect", str(path)])
    lines = err.getvalue().strip().splitlines()
    if code == 0:
        return "ok"
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"klfd inspect: {path}"), (code, lines)
    return "refused"


def test_mutated_model_files_end_in_success_or_a_one_line_error(models, tmp_path):
    from evaluation.session_plan import _model_trajectory

    session, texts = models
    parsed = {method: _Model(text) for method, text in texts.items()}
    current = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (session / "model").iterdir()}
    rng = random.Random(SEED)
    counts = {}
    slowest = 0.0
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        for method, file_name in (("klfd", "klfd.spd.json"), ("gmm_gmr", "gmm_gmr.json")):
            for case in range(CASES_PER_MODEL):
                kind = MUTATIONS[case % len(MUTATIONS)]
                mutated = _mutate(parsed[method], kind, rng)
                scratch = tmp_path / f"{method}-{case:03d}"
                path = scratch / "model" / file_name
                path.parent.mkdir(parents=True)
                path.write_bytes(mutated if isinstance(mutated, bytes) else mutated.encode())
                started = time.perf_counter()
                signal.alarm(CASE_LIMIT_S)
                try:
                    inspected = _inspect(path)
                    loaded = _one_line_error_or_success(lambda: _model_trajectory(scratch, method), path)
                except _Hang:
                    pytest.fail(f"{method} case {case} ({kind}) ran longer than {CASE_LIMIT_S} s")
                finally:
                    signal.alarm(0)
                slowest = max(slowest, time.perf_counter() - started)
                key = (method, kind, f"inspect {inspected}, evaluate {loaded}")
                counts[key] = counts.get(key, 0) + 1
    finally:
        signal.signal(signal.SIGALRM, previous)
    total = sum(counts.values())
    print(f"\n{total} mutated model files, slowest {slowest:.2f} s:")
    for key in sorted(counts):
        print(f"  {' / '.join(key)}: {counts[key]}")
    assert total >= 500
    assert {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (session / "model").iterdir()} == current
    refused = sum(n for (method, kind, outcome), n in counts.items() if "refused" in outcome)
    assert refused > total // 3  # the mutations do reach the checks
