"""The letters experiment's recording ``DIR/letters.rrd`` (paper §5.1, §6.1.1).

Every learned letter and input type is one skill logged with
:func:`viewer_blueprints.learning_recording.log_learning` under the prefix
``letters/<letter>/<input>`` (e.g. ``letters/P/HD``): demonstrations,
conversion on ``iteration``, alignment on ``alignment_step``, clusters, the
KLfD and GMM+GMR reproductions. Beside the reproductions, at
``letters/<letter>/<input>/reproduction/skeleton`` (static), the letter's
ground-truth skeleton path, so the reproduction view shows what the metric
compares against (absent for LASA shapes, which have no template). Each
skill's text log also carries its scores.

Blueprint: one tab per letter, holding one 3D view per input type (its
demonstrations, the KLfD and GMM+GMR reproductions and the skeleton) and
the letter's parameter, decision and score logs; saved in the file and as
``letters.rbl`` beside it. A few dozen views load in seconds; the five
learning views of every skill (16 views each, about 600 for a full run)
kept the viewer busy for minutes. Every stage of one skill stays in the
file for a learning blueprint (:func:`.learning_views.learning_blueprints`
with :func:`skill_prefix`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from viewer_blueprints.display_geometry import embed_3d
from viewer_blueprints.learning_recording import log_learning
from viewer_blueprints.learning_views import VIEW_TIMELINES, time_panel
from viewer_blueprints.recording_files import (
    application_id,
    blueprint_path,
    finish,
    new_recording,
    partial_path,
    save_blueprint,
)

SKELETON_COLOR = (220, 30, 30)


def skill_prefix(letter: str, kind: str) -> str:
    """Entity prefix of one letter and input type."""
    return f"letters/{letter}/{kind}"


def letters_blueprint(keys: list[tuple[str, str]]) -> rrb.Blueprint:
    """One tab per letter (module docstring): a 3D view ``"<letter> <input>"``
    per input type and a text log ``"<letter>: parameters, decisions,
    scores"`` of them all."""
    kinds: dict[str, list[str]] = {}
    for letter, kind in keys:
        kinds.setdefault(letter, []).append(kind)
    tabs = []
    for letter, letter_kinds in kinds.items():
        scenes = [rrb.Spatial3DView(name=f"{letter} {kind}", origin="/",
                                    contents=[f"+ /{skill_prefix(letter, kind)}/reproduction/**",
                                              f"+ /{skill_prefix(letter, kind)}/demos/path/**"])
                  for kind in letter_kinds]
        log = rrb.TextLogView(name=f"{letter}: parameters, decisions, scores", origin=f"/letters/{letter}",
                              contents=[f"+ /{skill_prefix(letter, kind)}/log" for kind in letter_kinds])
        tabs.append(rrb.Vertical(rrb.Grid(*scenes), log, row_shares=[3, 1], name=letter))
    return rrb.Blueprint(rrb.Tabs(*tabs), time_panel(VIEW_TIMELINES["overview"]), collapse_panels=True)


def _score_lines(rows, letter: str, kind: str) -> list[str]:
    mine = rows[(rows["letter"] == letter) & (rows["input"] == kind)]
    lines = []
    for method, group in mine.groupby("method", sort=False):
        lines.append(f"score {method}: mean normalised DTW cost {group['cost'].mean():.3f} px over {len(group)} row(s)")
    return lines


def write_letters_recording(path, result, skeletons: dict | None = None) -> list[Path]:
    """Write ``path`` (``letters.rrd``) and ``letters.rbl`` for an experiment
    result (``workstation.letters.experiment.ExperimentResult``).

    Parameters
    ----------
    skeletons : dict letter -> ndarray (r, 2), optional
        Ground-truth paths in pixels, drawn beside each reproduction.

    Returns the files written. The recording is written under ``*.part``
    and renamed when complete.
    """
    path = Path(path)
    learned = [cell for cell in result.cells if cell.stages is not None]
    keys = [(cell.letter, cell.input) for cell in learned]
    blueprint = letters_blueprint(keys)
    temporary = partial_path(path)
    rec = new_recording("letters")
    rec.save(str(temporary), default_blueprint=blueprint)
    for cell in learned:
        prefix = skill_prefix(cell.letter, cell.input)
        notes = [f"source {result.source}, scoring {result.scoring}; demonstrations: {', '.join(cell.labels)}"]
        notes += _score_lines(result.rows, cell.letter, cell.input)
        log_learning(rec, cell.stages, cell.gmm, prefix, notes=notes,
                     gmm_skipped=None if cell.gmm is not None else "only trajectory input is learned with GMM+GMR")
        if skeletons and cell.letter in skeletons:
            rec.log(f"/{prefix}/reproduction/skeleton",
                    rr.LineStrips3D([embed_3d(np.asarray(skeletons[cell.letter]))], colors=[SKELETON_COLOR],
                                    radii=[0.5], labels=["skeleton (ground truth)"]),
                    static=True)
    finish(rec, temporary, path)
    return [path, save_blueprint(blueprint, application_id("letters"), blueprint_path(path))]
