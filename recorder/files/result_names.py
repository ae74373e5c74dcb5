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

PLACEMENT_MODEL_FILES = {"klfd_cup": "model/klfd_cup.spd.json", "klfd_task": TASK_MODEL_FILE,
                         "gmm_task": "model/gmm_gmr.task.json"}
"""Models ``klfd learn`` writes for a skill of several objects, reproduced by
``klfd evaluate`` for a placement of every object, by method: ``klfd_cup``
the one-frame KLfD in the cup's frame (``klfd.spd`` JSON), ``klfd_task`` the
task-parameterised SPD, ``gmm_task`` TP-GMM + GMR (``klfd.task_gmm_gmr``
JSON); frames base, bowl, cup."""

LEARN_OUTPUTS = (*MODEL_FILES.values(), *PLACEMENT_MODEL_FILES.values(), *recording_outputs("learn.rrd"))
"""Every file ``klfd learn`` may write (glob patterns allowed)."""
FRAME_WEIGHTS_FILE = "frame_weights.csv"
"""Per cluster, each frame's share of the task-parameterised SPD's
reproduction at each evaluated placement (``klfd evaluate``, a skill of
several objects)."""
EVALUATE_OUTPUTS = ("metrics.csv", "metrics.parquet", FRAME_WEIGHTS_FILE, *recording_outputs("evaluate.rrd"),
                    "goal_map/*")
"""Every file ``klfd evaluate`` may write (glob patterns allowed)."""
