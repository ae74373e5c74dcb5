"""The run ledger: which stages of a ``klfd run`` have completed.

``DIR/run.json`` maps each stage name to its record (status, seconds taken,
the parameters it ran with). A stage is marked done only after all its
outputs are written, so an interrupted run leaves completed stages in place
and the next run resumes at the first stage that is not done. A stage whose
parameters changed (another profile) runs again.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from klfd.atomic_files import write_text

LEDGER_NAME = "run.json"
LEDGER_VERSION = 1


@dataclass
class Ledger:
    """Stage records of one run directory."""

    path: Path
    stages: dict[str, dict] = field(default_factory=dict)

    @classmethod
    def open(cls, run_dir: Path) -> "Ledger":
        path = Path(run_dir) / LEDGER_NAME
        if not path.exists():
            return cls(path)
        try:
            data = json.loads(path.read_text())
            if data.get("version") != LEDGER_VERSION or not isinstance(data.get("stages"), dict):
                raise ValueError("unknown version or missing 'stages'")
        except (OSError, ValueError) as error:
            raise ValueError(f"{path}: not a readable run ledger ({error}); move it away to start afresh") from error
        return cls(path, data["stages"])

    def is_done(self, stage: str, parameters: dict) -> bool:
        """Whether ``stage`` completed with ``parameters``, compared as the
        ledger stores them (JSON: a tuple of the profile reads back as a list)."""
        record = self.stages.get(stage)
        return (bool(record) and record.get("status") == "done"
                and record.get("parameters") == json.loads(json.dumps(parameters)))

    def mark_done(self, stage: str, parameters: dict, seconds: float, summary: dict | None = None) -> None:
        self.stages[stage] = {"status": "done", "parameters": parameters, "seconds": round(seconds, 3),
                              "summary": summary or {}}
        self._write()

    def mark_failed(self, stage: str, parameters: dict, reason: str) -> None:
        self.stages[stage] = {"status": "failed", "parameters": parameters, "reason": reason}
        self._write()

    def _write(self) -> None:
        write_text(self.path, json.dumps({"version": LEDGER_VERSION, "stages": self.stages}, indent=2))
