"""Earlier results of a session directory are kept, never overwritten, and
never given up for a new set that did not complete.

``klfd learn`` (models, ``learn.rrd`` and its blueprints) and ``klfd
evaluate`` (metrics, ``evaluate.rrd``, the goal map) write their outputs
through :func:`staged_results`:

1. every output is written into a staging folder inside the session
   directory, ``DIR/.staging-<stage>-<pid>/`` (the same file system, so
   moving a file out of it is a rename), under the relative path it will
   have (``model/klfd.spd.json``);
2. only when the stage completed are the current files of that stage moved
   together into ``DIR/earlier/N/`` (N = 1, 2, ... the first number free,
   taken with an exclusive ``mkdir``, the same relative paths inside) and the
   staged files renamed into their places. A failure before then (a full
   disk, an error, Ctrl-C) removes the staging folder and leaves every
   current file where it was; a failure while moving puts back what was moved.

The files moved aside are the stage's declared outputs (``outputs``: the
relative paths and glob patterns the stage may write, declared where it
writes them) and every file it staged, so nothing the stage writes is ever
overwritten and an output this run did not write (``gmm_gmr.json`` of an
earlier trajectory session) is not left beside the new set as if current.

:func:`keep_earlier` alone moves files aside (the daemon's ``teach.rrd``).
One stage per session directory at a time is :mod:`recorder.files.results_lock`'s.
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from recorder.files.session_directory import refuse_links_out

EARLIER = "earlier"
STAGING_PREFIX = ".staging-"


def _new_earlier_folder(directory: Path) -> Path:
    """Create and return ``directory/earlier/N`` with the first free N; an
    exclusive ``mkdir``, so two processes never take the same N."""
    (directory / EARLIER).mkdir(exist_ok=True)
    number = 1
    while True:
        target = directory / EARLIER / str(number)
        if not target.exists():
            try:
                target.mkdir()
                return target
            except FileExistsError:
                pass
        number += 1


def _existing(directory: Path, names) -> list[Path]:
    found: list[Path] = []
    for name in names:
        for path in sorted(directory.glob(name)):
            if (path.is_file() or path.is_symlink()) and path not in found:
                found.append(path)
    return found


def _move_all(moves: list[tuple[Path, Path]]) -> None:
    """Rename each (source, destination), creating folders; on a failure the
    renames already made are undone and the error is raised."""
    done: list[tuple[Path, Path]] = []
    try:
        for source, destination in moves:
            destination.parent.mkdir(parents=True, exist_ok=True)
            os.rename(source, destination)
            done.append((source, destination))
    except BaseException:
        for source, destination in reversed(done):
            with contextlib.suppress(OSError):
                os.rename(destination, source)
        raise


def _remove_if_empty(folder: Path) -> None:
    """Remove ``folder`` and its sub-folders if they hold no file (a failed
    move was undone); a file in it is never removed."""
    for sub in sorted((p for p in folder.rglob("*") if p.is_dir()), key=lambda p: len(p.parts), reverse=True):
        with contextlib.suppress(OSError):
            sub.rmdir()
    with contextlib.suppress(OSError):
        folder.rmdir()


def keep_earlier(directory, names) -> Path | None:
    """Move the files ``names`` (paths relative to ``directory``; glob
    patterns allowed, e.g. ``learn.*.rbl``) that exist into a new
    ``directory/earlier/N/``; returns that folder, or None if none existed."""
    directory = Path(directory)
    refuse_links_out(directory, EARLIER)
    found = _existing(directory, names)
    if not found:
        return None
    target = _new_earlier_folder(directory)
    try:
        _move_all([(path, target / path.relative_to(directory)) for path in found])
    except BaseException:
        _remove_if_empty(target)
        raise
    return target


def describe_kept(directory, kept: Path | None) -> str | None:
    """``"kept the earlier results in DIR/earlier/N/ (a, b)"`` or None."""
    if kept is None:
        return None
    names = sorted(str(p.relative_to(kept)) for p in kept.rglob("*") if p.is_file())
    return f"kept the earlier {', '.join(names)} in {kept}/"


@dataclass
class StagedResults:
    """The staging folder of one stage's run (:func:`staged_results`).

    ``path``: write every output under it at its relative path (``final``
    maps a staged path to where it will be). After the ``with`` block:
    ``written`` (the final paths, sorted) and ``kept`` (``DIR/earlier/N/`` or None).
    """

    directory: Path
    path: Path
    outputs: tuple[str, ...]
    written: list[Path] = field(default_factory=list)
    kept: Path | None = None

    def final(self, staged) -> Path:
        """Where the staged file ``staged`` goes in the session directory."""
        return self.directory / Path(staged).relative_to(self.path)

    def staged_names(self) -> list[str]:
        """Relative paths (POSIX) of every file staged so far."""
        return sorted(p.relative_to(self.path).as_posix() for p in self.path.rglob("*")
                      if p.is_file() or p.is_symlink())

    def undeclared(self) -> list[str]:
        """Staged files that match none of the declared ``outputs``."""
        return [name for name in self.staged_names()
                if not any(fnmatch.fnmatchcase(name, pattern) for pattern in self.outputs)]

    def swap_in(self) -> None:
        """Move the current outputs into ``earlier/N/`` and the staged ones
        into their places (module docstring, step 2)."""
        staged = self.staged_names()
        current = _existing(self.directory, [*self.outputs, *staged])
        if current:
            self.kept = _new_earlier_folder(self.directory)
        aside = [(path, self.kept / path.relative_to(self.directory)) for path in current]
        into_place = [(self.path / name, self.directory / name) for name in staged]
        try:
            _move_all(aside + into_place)
        except BaseException:
            if self.kept is not None:
                _remove_if_empty(self.kept)
                self.kept = None
            raise
        self.written = [self.directory / name for name in staged]


def remove_abandoned_staging(directory) -> list[Path]:
    """Remove staging folders that runs which died left behind (call with the
    session's results lock held, so none belongs to a live run); returns them."""
    removed = []
    for folder in sorted(Path(directory).glob(STAGING_PREFIX + "*")):
        if folder.is_dir() and not folder.is_symlink():
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


@contextlib.contextmanager
def staged_results(directory, stage: str, outputs) -> Iterator[StagedResults]:
    """Stage the outputs of ``stage`` ("learn", "evaluate") for ``directory``
    and swap them in when the block completes (module docstring); when it
    raises, the staged files are removed and nothing current is moved.

    ``outputs``: relative paths and glob patterns the stage may write. Call
    it with the session's results lock held (``recorder.files.results_lock``):
    staging folders already there are then those of runs that died, and are
    removed first.
    """
    directory = Path(directory)
    refuse_links_out(directory, EARLIER)
    remove_abandoned_staging(directory)
    path = directory / f"{STAGING_PREFIX}{stage}-{os.getpid()}"
    path.mkdir()
    staging = StagedResults(directory, path, tuple(outputs))
    try:
        yield staging
        staging.swap_in()
    finally:
        shutil.rmtree(path, ignore_errors=True)
