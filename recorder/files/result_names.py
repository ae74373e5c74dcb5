"""Names of the results a session directory holds beside its recordings,
relative to ``DIR``: one home for the writers (``klfd learn``, ``klfd
evaluate``), the readers (evaluation, the report) and the keeping of earlier
results (``recorder.files.earlier_results``), which moves every current file
matching a stage's outputs aside when a new set is swapped in.
"""

from __future__ import annotations

MODEL_FILES = {"klfd": "model/klfd.spd.json", "klfd_paper": "model/klfd_paper.spd.json",
               "gmm_gmr": "model/gmm_gmr.json"}
"""Model files ``klfd learn`` writes, by the method ``klfd evaluate`` names them."""


def recording_outputs(name: str) -> tuple[str, ...]:
    """A recording ``NAME.rrd`` and its blueprints ``NAME.rbl``, ``NAME.<view>.rbl``
    (``viewer_blueprints.recording_files``), as relative paths and patterns."""
    stem = name.removesuffix(".rrd")
    return (f"{stem}.rrd", f"{stem}.rbl", f"{stem}.*.rbl")


TASK_MODEL_FILE = "model/klfd.task_spd.json"
"""The task-parameterised SPD ``klfd learn`` writes for a skill of several
objects (``klfd.task_spd`` JSON: frames base, and each object's), beside
``MODEL_FILES``."""

LEARN_OUTPUTS = (*MODEL_FILES.values(), TASK_MODEL_FILE, *recording_outputs("learn.rrd"))
"""Every file ``klfd learn`` may write (glob patterns allowed)."""
EVALUATE_OUTPUTS = ("metrics.csv", "metrics.parquet", *recording_outputs("evaluate.rrd"), "goal_map/*")
"""Every file ``klfd evaluate`` may write (glob patterns allowed)."""
