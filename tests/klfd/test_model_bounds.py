"""Model files are read within stated bounds (klfd/json_limits.py,
klfd/model_bounds.py): JSON nested 200,000 deep, durations of 1e5 s or
1e300 s, a zero quaternion in the means, NaN or infinity anywhere (also in
the metadata) are each a one-line ModelFormatError naming the file and the
field, never a RecursionError, a 12.5 GiB allocation or NaN poses."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

import klfd
from klfd.errors import ModelFormatError
from klfd.json_limits import MAX_DEPTH, nesting_depth, parse_json
from klfd.model_bounds import MAX_SKILL_SECONDS
from tests.klfd.test_spd import _spd


@pytest.fixture
def spd_document():
    return _spd(K=4, d=7, quaternion_start=3).to_json_dict()


def _write(tmp_path, text: str):
    path = tmp_path / "klfd.spd.json"
    path.write_text(text)
    return path


def _refused(path, field: str) -> str:
    with pytest.raises(ModelFormatError) as caught:
        klfd.SPD.load(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    assert field in message, message
    return message


def test_json_nested_200000_deep_is_refused_before_parsing(tmp_path, spd_document):
    text = json.dumps(spd_document).replace('"note": "test"', '"note": ' + "[" * 200_000 + "]" * 200_000)
    message = _refused(_write(tmp_path, text), "nested 200002 levels deep")
    assert f"at most {MAX_DEPTH}" in message


@pytest.mark.parametrize("total", [1e5, 1e300])
def test_durations_beyond_an_hour_are_refused(tmp_path, spd_document, total):
    spd_document["durations"] = [total / 3] * 3
    message = _refused(_write(tmp_path, json.dumps(spd_document)), "field 'durations'")
    assert f"at most {MAX_SKILL_SECONDS:g} s" in message


def test_a_tiny_interval_is_refused(tmp_path, spd_document):
    spd_document["durations"][1] = 1e-300
    _refused(_write(tmp_path, json.dumps(spd_document)), "field 'durations': interval 1")


def test_a_zero_quaternion_in_the_means_is_refused(tmp_path, spd_document):
    spd_document["means"][2][3:7] = [0.0, 0.0, 0.0, 0.0]
    _refused(_write(tmp_path, json.dumps(spd_document)), "field 'means': row 2's quaternion")


@pytest.mark.parametrize("where, text, field", [
    ("metadata", '"reproduction_rate_hz": NaN', "field 'metadata.reproduction_rate_hz': NaN"),
    ("metadata", '"reproduction_rate_hz": 1e400', "field 'metadata.reproduction_rate_hz': NaN or infinite"),
    ("means", None, "field 'means[0][1]': NaN or infinite"),
    ("velocities", None, "field 'velocities'"),
])
def test_non_finite_and_huge_numbers_name_the_field(tmp_path, spd_document, where, text, field):
    raw = json.dumps(spd_document)
    if where == "metadata":
        raw = raw.replace('"reproduction_rate_hz": 50.0', text)
    elif where == "means":
        raw = raw.replace(json.dumps(spd_document["means"][0][1]), "Infinity", 1)
    else:
        spd_document["velocities"][1][0] = 1e300
        raw = json.dumps(spd_document)
    _refused(_write(tmp_path, raw), field)


def test_an_integer_of_400_digits_is_refused(tmp_path, spd_document):
    raw = json.dumps(spd_document).replace('"member_counts": [1,', '"member_counts": [' + "1" * 400 + ",")
    _refused(_write(tmp_path, raw), "field 'member_counts[0]': integer outside")


def test_gmm_bounds_name_the_file_and_field(tmp_path):
    rng = np.random.default_rng(0)
    t = np.linspace(0, 2, 40)
    demos = [klfd.Demonstration(t, np.column_stack([np.sin(t + s), np.cos(t), t])) for s in rng.normal(0, 0.1, 3)]
    document = klfd.GMMGMR(n_components=2, max_iter=5).fit(demos).to_dict()
    path = tmp_path / "gmm_gmr.json"
    document["aligned_times"] = list(np.linspace(0, 1e5, len(document["aligned_times"])))
    path.write_text(json.dumps(document))
    with pytest.raises(ModelFormatError, match=rf"^{path}: field 'aligned_times': .* expected times in 0\.\.3600 s"):
        klfd.GMMGMR.load(path)
    path.write_text("[" * 200_000 + "]" * 200_000)
    with pytest.raises(ModelFormatError, match=rf"^{path}: JSON nested 200000 levels deep"):
        klfd.GMMGMR.load(path)


@pytest.mark.parametrize("text, depth", [
    ('{"a": [1, [2, {"b": 3}]]}', 4),
    ('{"a": "[[[[[[", "b": []}', 2),
    ('{"a": "\\"[[[", "b": 1}', 1),       # an escaped quote inside the string
    ('{"a": "x\\\\", "b": [[1]]}', 3),    # an escaped backslash ends the string
    ("5", 0),
    ('"[[["', 0),
])
def test_nesting_depth_counts_outside_strings_only(text, depth):
    assert nesting_depth(text.encode()) == depth
    if depth:
        json.loads(text)  # the cases are valid JSON


def test_nesting_depth_is_linear_on_adversarial_escapes():
    data = ('"' + '\\"' * 1_000_000 + "[" * 10).encode()
    started = time.perf_counter()
    nesting_depth(data)
    assert time.perf_counter() - started < 2.0


def test_parse_json_uses_the_callers_error_type():
    with pytest.raises(KeyError, match="manifest.json: JSON nested 100 levels deep"):
        parse_json(b"[" * 100 + b"]" * 100, "manifest.json", "manifest", KeyError)
