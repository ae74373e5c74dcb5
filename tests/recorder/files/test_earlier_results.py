"""Results are swapped in whole or not at all (recorder/files/earlier_results.py),
one learn or evaluate per session directory (recorder/files/results_lock.py):
a full disk while writing, an error, or a failure in the middle of the swap
leaves the current files where they were; earlier folders are numbered
without two processes ever taking the same one; a second holder of the lock
is refused naming the first one's pid, and a dead one's lock is taken over."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from klfd.atomic_files import write_text
from recorder.files import earlier_results
from recorder.files.earlier_results import keep_earlier, staged_results
from recorder.files.results_lock import LOCK_NAME, SessionBusy, results_lock

OUTPUTS = ("model/a.json", "model/b.json", "run.rrd", "run.*.rbl")
REPO = Path(__file__).resolve().parents[3]


@pytest.fixture
def session(tmp_path):
    directory = tmp_path / "session"
    write_text(directory / "model" / "a.json", "current a")
    write_text(directory / "model" / "b.json", "current b")
    write_text(directory / "run.rrd", "current rrd")
    write_text(directory / "run.view.rbl", "current view")
    return directory


def _tree(directory: Path) -> dict:
    return {p.relative_to(directory).as_posix(): p.read_text() for p in sorted(directory.rglob("*")) if p.is_file()}


def test_a_complete_set_is_swapped_in_and_the_earlier_one_kept_whole(session):
    with staged_results(session, "run", OUTPUTS) as staging:
        write_text(staging.path / "model" / "a.json", "new a")
        write_text(staging.path / "run.rrd", "new rrd")
        assert _tree(session)["model/a.json"] == "current a"  # nothing moved while the stage runs
    assert staging.kept == session / "earlier" / "1"
    assert _tree(session) == {
        "earlier/1/model/a.json": "current a", "earlier/1/model/b.json": "current b",
        "earlier/1/run.rrd": "current rrd", "earlier/1/run.view.rbl": "current view",
        "model/a.json": "new a", "run.rrd": "new rrd"}
    assert staging.written == [session / "model/a.json", session / "run.rrd"]


def test_a_full_disk_while_writing_leaves_the_current_set_where_it_was(session, monkeypatch):
    before = _tree(session)

    def full_disk(path, text):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    with pytest.raises(OSError, match="No space left"):
        with staged_results(session, "run", OUTPUTS) as staging:
            write_text(staging.path / "model" / "a.json", "new a")
            full_disk(staging.path / "model" / "b.json", "new b")
    assert _tree(session) == before
    assert not (session / "earlier").exists() and not list(session.glob(".staging-*"))


def test_a_failure_in_the_middle_of_the_swap_puts_everything_back(session, monkeypatch):
    before = _tree(session)
    real_rename = os.rename
    calls = []

    def failing_rename(source, destination):
        calls.append(source)
        if len(calls) == 5:  # after the four current files went aside, the first new one fails
            raise OSError(errno.EIO, "Input/output error")
        real_rename(source, destination)

    monkeypatch.setattr(earlier_results.os, "rename", failing_rename)
    with pytest.raises(OSError, match="Input/output"):
        with staged_results(session, "run", OUTPUTS) as staging:
            write_text(staging.path / "model" / "a.json", "new a")
            write_text(staging.path / "run.rrd", "new rrd")
    assert len(calls) >= 5
    assert _tree(session) == before
    assert not (session / "earlier" / "1").exists()


def test_a_killed_runs_staging_folder_is_removed_by_the_next_run(session):
    abandoned = session / ".staging-run-999999"
    write_text(abandoned / "model" / "a.json", "half of a killed run")
    with staged_results(session, "run", OUTPUTS) as staging:
        write_text(staging.path / "run.rrd", "new rrd")
        assert not abandoned.exists()
    assert _tree(session)["earlier/1/model/a.json"] == "current a" and _tree(session)["run.rrd"] == "new rrd"
    assert not list(session.glob(".staging-*"))


def test_a_staged_file_not_declared_is_not_overwritten_either(session):
    write_text(session / "notes.txt", "current notes")
    with staged_results(session, "run", OUTPUTS) as staging:
        write_text(staging.path / "notes.txt", "new notes")
        assert staging.undeclared() == ["notes.txt"]
    assert _tree(session)["earlier/1/notes.txt"] == "current notes"
    assert _tree(session)["notes.txt"] == "new notes"


def test_earlier_folders_taken_meanwhile_are_skipped_not_an_error(session, monkeypatch):
    (session / "earlier" / "1").mkdir(parents=True)
    (session / "earlier" / "2").mkdir()
    real_exists = Path.exists
    # as if another process took them between the look and the mkdir
    monkeypatch.setattr(Path, "exists", lambda self: False if self.parent.name == "earlier" else real_exists(self))
    kept = keep_earlier(session, ["run.rrd"])
    assert kept == session / "earlier" / "3" and (kept / "run.rrd").read_text() == "current rrd"


HOLDER = textwrap.dedent("""
    import sys, time
    from recorder.files.results_lock import results_lock
    with results_lock(sys.argv[1], "klfd learn"):
        print("held", flush=True)
        time.sleep(60)
""")


def test_a_second_holder_is_refused_naming_the_first_and_a_dead_ones_lock_is_taken_over(session):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(session)], env=env, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(SessionBusy) as caught:
            with results_lock(session, "klfd evaluate"):
                pass
        message = str(caught.value)
        assert message.startswith(f"{session}: klfd learn (pid {holder.pid}) is writing results here")
        assert "\n" not in message
    finally:
        holder.kill()
        holder.wait()
    assert (session / LOCK_NAME).read_text().split()[0] == str(holder.pid)  # left by the dead holder
    with results_lock(session, "klfd evaluate"):
        assert (session / LOCK_NAME).read_text() == f"{os.getpid()} klfd evaluate\n"
    assert not (session / LOCK_NAME).exists()  # removed after a clean exit
