"""Outputs are written whole: a failed write leaves the old file and no
temporary behind; a finished one is readable like any other file."""

import os
import stat

import pytest

from klfd.atomic_files import replacing, write_text


def test_write_text_replaces_the_file_whole_with_ordinary_permissions(tmp_path):
    target = tmp_path / "deep" / "model.json"
    write_text(target, "old")
    write_text(target, "new")
    assert target.read_text() == "new"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask
    assert [p.name for p in target.parent.iterdir()] == ["model.json"]


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "metrics.csv"
    target.write_text("kept")
    with pytest.raises(RuntimeError):
        with replacing(target) as temporary:
            temporary.write_text("half")
            raise RuntimeError("writer failed")
    assert target.read_text() == "kept"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.csv"]
