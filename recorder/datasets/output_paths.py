"""Where an export writes: never over something that exists (an empty
directory excepted), and whole or not at all (a temporary name beside the
target, renamed once complete)."""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from klfd.errors import UserError


def refuse_existing(out: Path, what: str) -> None:
    """One-line error if ``out`` exists and is not an empty directory."""
    if out.is_dir() and not any(out.iterdir()):
        return
    if out.exists() or out.is_symlink():
        raise UserError(f"{out}: already exists; give a new --out for the {what} (nothing is overwritten)")


@contextlib.contextmanager
def new_directory(out) -> Iterator[Path]:
    """Yield a temporary directory beside ``out``; renamed to ``out`` when the
    block completes, removed when it raises."""
    out = Path(out)
    refuse_existing(out, "dataset")
    out.parent.mkdir(parents=True, exist_ok=True)
    temporary = out.with_name(f".{out.name}.{os.getpid()}.part")
    shutil.rmtree(temporary, ignore_errors=True)
    temporary.mkdir()
    try:
        yield temporary
        if out.is_dir():
            out.rmdir()  # empty (refuse_existing); fails loudly if something appeared meanwhile
        os.rename(temporary, out)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise


@contextlib.contextmanager
def new_file(out) -> Iterator[Path]:
    """Yield a temporary file name beside ``out``; renamed to ``out`` when the
    block completes (refusing an ``out`` created meanwhile), removed when it raises."""
    out = Path(out)
    refuse_existing(out, "file")
    if out.is_dir():
        raise UserError(f"{out}: is a directory; expected a file name for the export")
    out.parent.mkdir(parents=True, exist_ok=True)
    temporary = out.with_name(f".{out.name}.{os.getpid()}.part")
    try:
        yield temporary
        os.link(temporary, out)  # fails if out appeared meanwhile: never overwritten
        temporary.unlink()
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
