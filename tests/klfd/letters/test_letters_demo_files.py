"""Collected demonstration files: the document, round trips, bad input naming the file."""

import json

import numpy as np
import pytest

from klfd.errors import UserError
from klfd.letters.demo_files import (
    demonstration_document,
    document_to_demonstration,
    read_demonstration_file,
    read_directory,
    save_document,
)
from klfd.letters.mouse_teacher import demonstrate


def _document(kind, events, letter="P"):
    return {"format": "klfd.letters.demonstration", "version": 1, "letter": letter, "type": kind,
            "canvas": {"width": 320, "height": 320}, "events": events}


def _drag(t0, points):
    return {"kind": "drag", "points": [[t0 + 0.02 * i, x, y] for i, (x, y) in enumerate(points)]}


@pytest.mark.parametrize("kind", ["TD", "KD", "HD"])
def test_saved_demonstration_reads_back_identically(tmp_path, kind):
    demo = demonstrate("B", kind, [4, 4])
    path = save_document(tmp_path, demonstration_document("B", kind, demo))
    assert path.name == f"B_{kind}_001.json"
    letter, read_kind, back = read_demonstration_file(path)
    assert (letter, read_kind, back.kind) == ("B", kind, kind)
    np.testing.assert_array_equal(back.x, demo.x)
    np.testing.assert_allclose(back.t, demo.t - demo.t[0])
    np.testing.assert_array_equal(back.keyframe, demo.keyframe)


def test_clicks_are_keyframes_and_drags_trajectory_segments():
    events = [{"kind": "click", "t": 10.0, "x": 100, "y": 270}, {"kind": "click", "t": 10.5, "x": 100, "y": 50},
              _drag(11.0, [(165, 50), (200, 70), (220, 105), (200, 140), (165, 160)]),
              {"kind": "click", "t": 12.0, "x": 100, "y": 160}]
    letter, kind, demo = document_to_demonstration(_document("HD", events))
    assert demo.kind == "HD" and demo.t[0] == 0.0
    assert demo.keyframe.tolist() == [True, True] + [False] * 5 + [True]
    assert demo.trajectory_segments == [(2, 7)]


def test_samples_sharing_a_time_stamp_keep_the_later_position():
    drag = {"kind": "drag", "points": [[0.0, 1, 1], [0.01, 2, 2], [0.01, 3, 3], [0.02, 4, 4]]}
    _, _, demo = document_to_demonstration(_document("TD", [drag]))
    assert demo.x.tolist() == [[1, 1], [3, 3], [4, 4]]


def test_saving_never_overwrites_and_numbers_on(tmp_path):
    document = demonstration_document("O", "KD", demonstrate("O", "KD", [0, 0]))
    names = [save_document(tmp_path, document).name for _ in range(3)]
    (tmp_path / "O_KD_002.json").unlink()
    names.append(save_document(tmp_path, document).name)
    assert names == ["O_KD_001.json", "O_KD_002.json", "O_KD_003.json", "O_KD_004.json"]
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


BAD = {
    "one point": (_document("KD", [{"kind": "click", "t": 0.0, "x": 1, "y": 2}]), "at least two points"),
    "no movement": (_document("TD", [_drag(0.0, [(50, 50)] * 6)]), "a drag with no movement"),
    "wrong type": (_document("TD", [{"kind": "click", "t": 0.0, "x": 1, "y": 2}, _drag(1.0, [(1, 1), (5, 5)])]),
                   "declared type TD needs one drag and no click"),
    "time back": (_document("KD",
                            [{"kind": "click", "t": 1.0, "x": 1, "y": 2}, {"kind": "click", "t": 0.5, "x": 3, "y": 4}]),
                  "not after the previous event"),
    "bad letter": (_document("KD", [], letter="Q"), "field 'letter'"),
    "bad canvas": ({**_document("KD", []), "canvas": {"width": 640, "height": 480}}, "field 'canvas'"),
    "bad number": (_document("KD", [{"kind": "click", "t": 0.0, "x": "left", "y": 2}]),
                   r"events\[0\].x: expected a finite number"),
    "future version": ({**_document("KD", []), "version": 2}, "unknown version 2"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_document_is_refused_with_the_reason(case):
    document, reason = BAD[case]
    with pytest.raises(UserError, match=reason):
        document_to_demonstration(document, "test.json")


def test_bad_files_in_a_directory_are_named_and_the_rest_is_read(tmp_path):
    good = save_document(tmp_path, demonstration_document("P", "TD", demonstrate("P", "TD", [0, 1])))
    (tmp_path / "corrupt.json").write_text('{"format": "klfd.letters.demonstration", "vers')
    (tmp_path / "single.json").write_text(json.dumps(BAD["one point"][0]))
    (tmp_path / "still.json").write_text(json.dumps(BAD["no movement"][0]))
    (tmp_path / "notes.txt").write_text("not a demonstration")
    cells, problems = read_directory(tmp_path)
    assert [path for path, _ in cells["P", "TD"]] == [good]
    assert len(problems) == 3
    for name, reason in (("corrupt.json", "not a readable JSON"), ("single.json", "at least two points"),
                         ("still.json", "no movement")):
        assert any(name in line and reason in line for line in problems), (name, problems)


def test_a_missing_directory_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="not a directory"):
        read_directory(tmp_path / "absent")
