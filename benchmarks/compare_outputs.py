"""Same seeds, same results: ``klfd run --profile tiny`` and the letters
experiment run from two checkouts, and their tables and model files compared.

Made to show that a change of layout changed no behaviour (issue 11): by
default the old checkout is commit 0266462 (the last one before the
redesign), extracted with ``git archive`` into a temporary folder, and the
new one is this working tree. Each checkout runs with its own sources first
on ``PYTHONPATH``, in a fresh process, with the same seeds:

- ``klfd run --profile tiny --seed S``: teach, learn and evaluate the three
  skills with the sessions' ``[small]`` settings, and the letters P and M;
- ``klfd letters --seed S``: all six letters, four demonstrations per input
  type, with the paper's clustering and the four §4.2.1 alternatives.

Compared, file by file: every ``*.csv`` table (``metrics.csv``,
``letters.csv``), byte for byte; every learned model (``model/*.json``),
byte for byte; every ``*.parquet`` table as a data frame. Reports, figures,
recordings and logs carry times and are not compared. Exit code 0 when
everything is identical, 1 otherwise (each difference is printed).

Usage::

    python benchmarks/compare_outputs.py                       # 0266462 against this tree
    python benchmarks/compare_outputs.py --old ../other-tree   # any two checkouts
    python benchmarks/compare_outputs.py --keep runs/compare   # keep the outputs (and reuse them next time)

Takes about two minutes per checkout on two cores.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]
PRE_REDESIGN = "0266462"
LETTERS_CLUSTERINGS = "connected,ordered-split,graph-cut,median-count,max-count"


def extract_commit(commit: str, into: Path) -> Path:
    """The tree of ``commit`` of this repository, unpacked into ``into``."""
    into.mkdir(parents=True, exist_ok=True)
    archive = into.with_suffix(".tar")
    subprocess.run(["git", "-C", str(REPOSITORY), "archive", "--format=tar", "-o", str(archive), commit], check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into)
    archive.unlink()
    return into


def entry_module(checkout: Path) -> str:
    """The module of the ``klfd`` command in this checkout (it moved in the redesign)."""
    for module in ("workstation.cli.main", "klfd.cli.main"):
        if (checkout / (module.replace(".", "/") + ".py")).exists():
            return module
    raise SystemExit(f"{checkout}: no klfd command found (expected workstation/cli/main.py or klfd/cli/main.py)")


def run_klfd(checkout: Path, argv: list[str], log: Path) -> float:
    """``klfd ARGV`` from ``checkout``'s sources; returns the seconds it took."""
    environment = dict(os.environ, PYTHONPATH=str(checkout), PYTHONHASHSEED="0", RERUN_DISABLE_ANALYTICS="1")
    for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        environment.setdefault(variable, "1")
    started = time.perf_counter()
    with log.open("w") as output:
        code = subprocess.run([sys.executable, "-m", entry_module(checkout), *argv], cwd=checkout, env=environment,
                              stdout=output, stderr=subprocess.STDOUT).returncode
    if code != 0:
        raise SystemExit(f"{checkout}: klfd {' '.join(argv)} failed with exit code {code}; see {log}")
    return time.perf_counter() - started


DONE_MARKER = "outputs-complete"


def produce(checkout: Path, out: Path, seed: int) -> dict[str, float]:
    """Both runs of one checkout into ``out``; the seconds of each. Outputs
    kept from an earlier call (``--keep``, marked complete) are reused."""
    if (out / DONE_MARKER).exists():
        return {"reused": 0.0}
    if out.exists():
        raise SystemExit(f"{out}: holds incomplete outputs of an earlier comparison; remove it first")
    out.mkdir(parents=True)
    seconds = {}
    seconds["run"] = run_klfd(checkout, ["run", "--profile", "tiny", "--seed", str(seed), "--out", str(out / "run")],
                              out / "run.log")
    seconds["letters"] = run_klfd(checkout, ["letters", "--out", str(out / "letters"), "--seed", str(seed),
                                             "--clustering", LETTERS_CLUSTERINGS, "--no-figures", "--no-recording"],
                                  out / "letters.log")
    (out / DONE_MARKER).write_text(f"{checkout}\n")
    return seconds


def compared_files(out: Path) -> list[Path]:
    """The files whose contents must not change, relative to ``out``."""
    names = [path for pattern in ("**/*.csv", "**/*.parquet", "**/model/*.json") for path in out.glob(pattern)]
    return sorted(path.relative_to(out) for path in names)


def differences(old: Path, new: Path) -> tuple[list[str], int]:
    """One line per difference between the two output folders, and the number of files compared."""
    import pandas as pd

    old_files, new_files = compared_files(old), compared_files(new)
    found = [f"only in the old outputs: {name}" for name in sorted(set(old_files) - set(new_files))]
    found += [f"only in the new outputs: {name}" for name in sorted(set(new_files) - set(old_files))]
    for name in sorted(set(old_files) & set(new_files)):
        if name.suffix == ".parquet":
            a, b = pd.read_parquet(old / name), pd.read_parquet(new / name)
            if not a.equals(b):
                found.append(f"{name}: the tables differ")
        elif (old / name).read_bytes() != (new / name).read_bytes():
            found.append(f"{name}: the files differ")
    return found, len(set(old_files) & set(new_files))


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--old", default=None, metavar="DIR", help=f"old checkout (default: commit {PRE_REDESIGN})")
    parser.add_argument("--old-commit", default=PRE_REDESIGN,
                        help=f"commit used when --old is not given (default {PRE_REDESIGN})")
    parser.add_argument("--new", default=str(REPOSITORY), metavar="DIR", help="new checkout (default: this tree)")
    parser.add_argument("--seed", type=int, default=0, help="seed of both runs (default 0)")
    parser.add_argument("--keep", default=None, metavar="DIR",
                        help="write the outputs into DIR/old and DIR/new and keep them; complete ones are reused")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="klfd-compare-") as scratch:
        work = Path(args.keep) if args.keep else Path(scratch)
        old = Path(args.old).resolve() if args.old else extract_commit(args.old_commit, Path(scratch) / "old-checkout")
        new = Path(args.new).resolve()
        timings = {}
        for label, checkout in (("old", old), ("new", new)):
            print(f"{label}: {checkout}", flush=True)
            timings[label] = produce(checkout, work / label, args.seed)
        found, count = differences(work / "old", work / "new")
        for label in ("old", "new"):
            print(f"{label}: " + ", ".join(f"{name} {value:.0f} s" for name, value in timings[label].items()))
        if found:
            print(f"{len(found)} differences in {count} compared files:")
            print("\n".join(f"  {line}" for line in found))
            return 1
        print(f"identical: {count} files (tables and model files) of klfd run --profile tiny and "
              "the letters experiment")
        return 0


if __name__ == "__main__":
    sys.exit(main())
