"""The result table on disk: ``letters.csv`` and ``letters.parquet``.

Columns ``letter, input, method, demo, cost``: ``input`` TD, KD or HD;
``method`` demos, klfd or gmm_gmr; ``demo`` the demonstration's index (for
leave-one-out scoring the held-out one), empty for a model scored against a
template; ``cost`` the normalised DTW cost in pixels. Both files are
written under a temporary name and renamed.
"""

from __future__ import annotations

from pathlib import Path

from klfd.atomic_files import replacing
from klfd.errors import UserError
from workstation.letters.experiment import COLUMNS

TABLE_NAMES = ("letters.csv", "letters.parquet")


def write_tables(rows, out_dir) -> list[Path]:
    """Write both files into ``out_dir``; returns their paths."""
    out_dir = Path(out_dir)
    written = []
    for name in TABLE_NAMES:
        path = out_dir / name
        with replacing(path) as temporary:
            if name.endswith(".csv"):
                rows.to_csv(temporary, index=False, columns=list(COLUMNS))
            else:
                rows.to_parquet(temporary, index=False)
        written.append(path)
    return written


def read_table(path):
    """Read ``letters.csv`` or ``letters.parquet`` back as a DataFrame with
    ``demo`` as a nullable integer; UserError names a file without the columns."""
    import pandas as pd

    path = Path(path)
    try:
        table = pd.read_csv(path) if path.suffix == ".csv" else pd.read_parquet(path)
    except (OSError, ValueError) as error:
        raise UserError(f"{path}: not a readable letters table ({error})") from None
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing:
        raise UserError(f"{path}: missing column(s) {', '.join(missing)}; expected {', '.join(COLUMNS)}")
    table["demo"] = table["demo"].astype("Int64")
    return table[list(COLUMNS)]
