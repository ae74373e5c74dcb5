"""Writing files whole: every output goes to a temporary name beside its
target and is renamed over it only once complete, so a crash or an error
never leaves a half-written model, table, figure or blueprint, and readers
see either the old file or the new one.

The temporary file is created with ordinary permissions (the process umask),
so the result is as readable as any other file the user writes.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def replacing(path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; when the block completes the
    temporary file is renamed over ``path``, when it raises it is removed.

    Example::

        with replacing("DIR/metrics.parquet") as temporary:
            frame.to_parquet(temporary)
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        yield temporary
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` whole; returns the path."""
    path = Path(path)
    with replacing(path) as temporary:
        temporary.write_text(text, encoding="utf-8")
    return path
