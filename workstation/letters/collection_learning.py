"""Live learning for the letters collection page: after each saved
demonstration, relearn its letter and type and score what was learned
against the letter's skeleton (§5.1.1, §6.2.1), so a person sees at once
what their demonstrations teach.

A :class:`LiveLetters` holds each cell's demonstrations in memory (those in
the directory when it started, then each one saved). :meth:`LiveLetters.add`
learns the cell's SPD (KLfD, ``klfd.learn_stages`` with the experiment's
parameters, ``workstation.letters.experiment.ExperimentConfig``) at once and scores
its reproduction, the demonstrations' mean and, once fitted, GMM+GMR (TD
only, its number of components chosen by BIC as the experiment does, which
takes longer: :meth:`LiveLetters.fit_baseline`, run in the background by the
page server). Costs are ``klfd.normalized_dtw_cost`` against the skeleton
path (pixels).
"""

from __future__ import annotations

import threading
import time

import numpy as np


def _path(trajectory) -> list[list[float]]:
    return np.round(np.asarray(trajectory.x, dtype=float), 2).tolist()


class LiveLetters:
    """In-memory demonstrations per (letter, type) and what they teach.

    ``cells``: optional ``{(letter, type): [klfd.Demonstration, ...]}`` to
    start from (e.g. ``klfd.letters.demo_files.read_directory``'s)."""

    def __init__(self, cells=None, config=None) -> None:
        from workstation.letters.experiment import ExperimentConfig

        self.config = config or ExperimentConfig()
        self.cells: dict[tuple[str, str], list] = {key: list(demos) for key, demos in (cells or {}).items()}
        self.learned: dict[tuple[str, str], dict] = {}
        self._lock = threading.Lock()

    def add(self, letter: str, kind: str, demonstration) -> dict:
        """Add a demonstration, relearn its cell with KLfD; returns
        :meth:`result` (GMM+GMR "pending" for TD until fitted)."""
        from klfd.learning import learn_stages
        from klfd.letters.skeleton import ground_truth
        from klfd.metrics import normalized_dtw_cost

        started = time.perf_counter()
        with self._lock:
            demos = self.cells.setdefault((letter, kind), [])
            demos.append(demonstration)
            demos = list(demos)
        reference = ground_truth(letter).path
        stages = learn_stages(demos, self.config.learning_config())
        reproduction = stages.spd.reproduce()
        learned = {
            "letter": letter, "type": kind, "demonstrations": len(demos),
            "keyframes": [s.n_keyframes for s in stages.keyframe_sequences], "clusters": int(stages.spd.n_clusters),
            "klfd": {"path": _path(reproduction), "cost": normalized_dtw_cost(reproduction.x, reference)},
            "demos_cost": float(np.mean([normalized_dtw_cost(d.x, reference) for d in demos])),
            "gmm_gmr": "pending" if kind == "TD" and len(demos) >= 2 else None,
            "milliseconds": {"klfd": 1000.0 * (time.perf_counter() - started)},
            "_stages": stages,
        }
        with self._lock:
            self.learned[letter, kind] = learned
        return self.result(letter, kind)

    def fit_baseline(self, letter: str, kind: str) -> dict:
        """Fit GMM+GMR on the cell's smoothed demonstrations (TD) and score it."""
        from klfd.letters.skeleton import ground_truth
        from klfd.metrics import normalized_dtw_cost
        from workstation.letters.experiment import fit_gmm_gmr

        with self._lock:
            learned = self.learned.get((letter, kind))
        if learned is None or learned["gmm_gmr"] != "pending":
            return self.result(letter, kind)
        started = time.perf_counter()
        model = fit_gmm_gmr(learned["_stages"].demonstrations, self.config)
        trajectory = model.reproduce()
        baseline = {"path": _path(trajectory), "cost": normalized_dtw_cost(trajectory.x, ground_truth(letter).path),
                    "components": len(model.priors)}
        with self._lock:
            if self.learned.get((letter, kind)) is learned:
                learned["gmm_gmr"] = baseline
                learned["milliseconds"]["gmm_gmr"] = 1000.0 * (time.perf_counter() - started)
        return self.result(letter, kind)

    def result(self, letter: str, kind: str) -> dict | None:
        """What the page draws for a cell (None before any demonstration)."""
        with self._lock:
            learned = self.learned.get((letter, kind))
            if learned is None:
                return None
            return {key: value for key, value in learned.items() if not key.startswith("_")}

    def warm_up(self) -> None:
        """Compile the numba parts (DTW) once, on made-up demonstrations."""
        from klfd.demonstration import Demonstration
        from klfd.learning import learn_stages
        from klfd.metrics import normalized_dtw_cost

        t = np.linspace(0.0, 1.0, 30)
        x = np.column_stack([100 + 100 * t, 100 + 50 * t])
        stages = learn_stages([Demonstration(t, x), Demonstration(t, x + 1.0)], self.config.learning_config())
        normalized_dtw_cost(stages.spd.reproduce().x, x)
