"""Nothing is overwritten: an output directory in the way is renamed aside."""

from __future__ import annotations

from pathlib import Path

from klfd.errors import UserError


def move_aside(directory: Path, label: str) -> Path | None:
    """Rename an existing ``directory`` to ``<name>.<label>-N`` (the first free
    N from 1) and return the new path; None if it does not exist."""
    directory = Path(directory)
    if not directory.exists():
        return None
    for number in range(1, 10_000):
        target = directory.with_name(f"{directory.name}.{label}-{number}")
        if not target.exists():
            directory.rename(target)
            return target
    raise UserError(f"{directory}: too many {label} copies beside it; remove some")
