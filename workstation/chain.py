"""The chain ``klfd run`` executes, stage by stage, resumably.

Each stage is a call of a stage function (``workstation.stages``) with a
configuration built from the chosen profile, run in this process; the
command that reproduces it (shown as it runs and in the report) is derived
from the configuration (``workstation.config_options.command_line``)::

    teach-scoop   klfd teach sessions/scoop.toml --out DIR/scoop [--beans N]
    teach-pour    klfd teach sessions/pour.toml  --out DIR/pour
    teach-place   klfd teach sessions/place.toml --out DIR/place
    teach-scoop_pour  klfd teach sessions/scoop_pour.toml --out DIR/scoop_pour [--small]
    learn-scoop   klfd learn DIR/scoop            (likewise pour, place, scoop_pour)
    evaluate-*    klfd evaluate DIR/<skill> --trials T --replays R --seed S [--beans N] [--map --map-spacing M]
                  (scoop_pour: [--methods ...] [--map-pairs N], its map over (bowl, cup) pairs)
    letters       klfd letters --out DIR/letters --seed S
    report        DIR/report.md and DIR/report.html

Resuming (decision): the ledger (:mod:`workstation.ledger`) records a stage as
done once its function returned 0. A later run skips done stages whose
parameters are unchanged. A teaching stage that was interrupted left a
partial session directory; it is moved aside to ``DIR/<skill>.incomplete-N``
(recordings are never deleted or overwritten) and the stage runs afresh.
Learning, evaluation and the letters experiment rewrite their own outputs
through temporary names, so they simply run again.

Interrupts (:mod:`workstation.interrupts`): Ctrl-C stops the chain even when
the process inherited SIGINT ignored or a stage swallowed the
``KeyboardInterrupt``; the stage it interrupted is recorded as failed
("interrupted"), never as done.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from klfd.errors import UserError
from recorder.world.skills import MULTI_OBJECT_SKILLS, RUN_SKILLS
from workstation.command_errors import INTERRUPTED, exit_code_of
from workstation.config_options import command_line
from workstation.interrupts import ChainInterrupts
from workstation.kept_copies import move_aside
from workstation.ledger import Ledger
from workstation.stages.evaluate_stage import EvaluateConfig, evaluate_main
from workstation.stages.learn_stage import LearnConfig, learn_main
from workstation.stages.letters_stage import LettersConfig, letters_main
from workstation.stages.teach_stage import TeachConfig, teach_main

REPOSITORY = Path(__file__).resolve().parents[1]
DEFAULT_SESSIONS = REPOSITORY / "sessions"


@dataclass(frozen=True)
class Profile:
    """Sizes of one ``klfd run``.

    ``teach_beans`` / ``evaluate_beans``: beans in the bowl (None = the
    session file's 450); ``trials``: runs per learned method; ``replays``:
    replays of each demonstration at its own location (the paper: 3, so 18
    per skill); ``small_sessions``: teach with the session files' ``[small]``
    tables (few beans, one demonstration per location); ``letters`` and
    ``letter_demos``: a subset of letters and demonstrations per type (None =
    all six, four each); ``seed``: base seed of evaluation trials and of the
    letters' simulated teacher; ``map_spacing_m``: the evaluation also runs
    the goal map (``klfd evaluate --map``) at this grid spacing (None: no map;
    a skill of several objects: each object's grid, ``evaluation.pair_map``).
    ``small_skills``: skills taught with their session's ``[small]`` table
    even when ``small_sessions`` is not set; for a skill of several objects
    (``scoop_pour``) ``pair_map_pairs``, the pairs of its map (``klfd evaluate
    --map-pairs``; None: the map's default, 16), and ``pair_methods``, the
    methods it evaluates (``--methods``; None: every learned model's).
    """

    name: str
    teach_beans: int | None
    evaluate_beans: int | None
    trials: int
    replays: int
    small_sessions: bool = False
    letters: str | None = None
    letter_demos: int | None = None
    seed: int = 0
    map_spacing_m: float | None = None
    small_skills: tuple[str, ...] = ()
    pair_map_pairs: int | None = None
    pair_methods: str | None = None


PROFILES = {
    # under 10 minutes on 2 cores: the full bowl, 3 trials per learned method, one replay per demo, goal maps
    # on a 10 cm grid (8-11 goals a skill; the scoop's 16 map trials cost ~26 CPU s each, ~3.5 min on 2 cores);
    # scoop_pour from its [small] session (3 demonstrations, 300 beans), KLfD and TP-KLfD, a map of 6 pairs (3 taught)
    "quick": Profile("quick", teach_beans=None, evaluate_beans=None, trials=3, replays=1, map_spacing_m=0.10,
                     small_skills=("scoop_pour",), pair_map_pairs=6, pair_methods="demos,klfd,klfd_task"),
    # the paper's sizes: 450 beans, 10 trials per learned method, 18 replays; scoop_pour's full session and
    # its map of 16 (bowl, cup) pairs, 13 of them never taught together
    "paper": Profile("paper", teach_beans=None, evaluate_beans=None, trials=10, replays=3, map_spacing_m=0.05),
    # a minute: the sessions' [small] tables, one trial, two letters; for trying an install and for tests
    "tiny": Profile("tiny", teach_beans=None, evaluate_beans=None, trials=1, replays=1, small_sessions=True,
                    letters="P,M", letter_demos=2, pair_methods="demos,klfd,klfd_task"),
}


@dataclass(frozen=True)
class Stage:
    """One step of the chain: its name, the ``klfd`` sub-command it is, the
    stage function and its configuration, and the session directory it
    fills (teaching stages only)."""

    name: str
    command: str
    function: Callable[[object], int]
    config: object
    session_dir: Path | None = None

    @property
    def argv(self) -> tuple[str, ...]:
        """The ``klfd`` arguments that reproduce this stage."""
        return tuple(command_line(self.command, self.config))

    def run(self, debug: bool = False) -> int:
        """Call the stage function; its exit code, as the command's (``workstation.command_errors``)."""
        return exit_code_of(self.command, lambda: self.function(self.config), debug=debug)


def plan(run_dir: Path, profile: Profile, sessions_dir: Path = DEFAULT_SESSIONS, skills=RUN_SKILLS) -> list[Stage]:
    """The stages of a run, in order (the report is added by :func:`run_chain`)."""
    stages = []
    for skill in skills:
        session_file = sessions_dir / f"{skill}.toml"
        if not session_file.exists():
            raise UserError(f"{session_file}: session file not found (--sessions names the folder)")
        beans = profile.teach_beans if skill == "scoop" else None
        config = TeachConfig(session=session_file, out=run_dir / skill,
                             small=profile.small_sessions or skill in profile.small_skills, beans=beans)
        stages.append(Stage(f"teach-{skill}", "teach", teach_main, config, session_dir=run_dir / skill))
    for skill in skills:
        stages.append(Stage(f"learn-{skill}", "learn", learn_main, LearnConfig(directory=run_dir / skill)))
    for skill in skills:
        several = skill in MULTI_OBJECT_SKILLS
        mapped = profile.map_spacing_m is not None
        config = EvaluateConfig(directory=run_dir / skill, trials=profile.trials, replays=profile.replays,
                                seed=profile.seed, beans=profile.evaluate_beans if skill == "scoop" else None,
                                map=mapped, map_spacing=profile.map_spacing_m,
                                map_pairs=profile.pair_map_pairs if several and mapped else None,
                                methods=profile.pair_methods if several else None)
        stages.append(Stage(f"evaluate-{skill}", "evaluate", evaluate_main, config))
    config = LettersConfig(out=run_dir / "letters", seed=profile.seed, letters=profile.letters or None,
                           demos=profile.letter_demos or LettersConfig.demos)
    stages.append(Stage("letters", "letters", letters_main, config))
    return stages


def _move_aside(directory: Path) -> Path | None:
    return move_aside(directory, "incomplete")


def run_chain(run_dir, profile: Profile, sessions_dir: Path = DEFAULT_SESSIONS, skills=RUN_SKILLS,
              debug: bool = False, *, run_stage: Callable[[Stage], int] | None = None) -> dict:
    """Run every stage not yet done; returns the ledger's stage records.

    ``run_stage(stage) -> exit code`` runs one stage (default
    :meth:`Stage.run`; tests pass stand-ins).

    Raises :class:`UserError` naming the stage that failed (completed stages
    stay recorded, so the next run resumes there).
    """
    from workstation.run_report import write_report

    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    ledger = Ledger.open(run_dir)
    stages = plan(run_dir, profile, sessions_dir, skills)
    with ChainInterrupts() as interrupts:
        _run_stages(profile, stages, ledger, interrupts, run_stage or (lambda stage: stage.run(debug)))
        heading = f"[{len(stages) + 1}/{len(stages) + 1}] report"
        started = time.perf_counter()
        paths = write_report(run_dir, profile, ledger.stages, skills)
        interrupts.check()
    print(f"{heading}: {', '.join(str(p) for p in paths)} in {time.perf_counter() - started:.1f} s",
          file=sys.stderr, flush=True)
    return ledger.stages


def _run_stages(profile: Profile, stages, ledger: Ledger, interrupts: ChainInterrupts,
                run_stage: Callable[[Stage], int]) -> None:
    """Every stage not done yet, in order; an interrupt (even one a stage
    swallowed) stops the chain after the stage, which is not marked done."""
    parameters_of = {stage.name: {"argv": list(stage.argv), "profile": asdict(profile)} for stage in stages}
    for number, stage in enumerate(stages, start=1):
        interrupts.check()
        parameters = parameters_of[stage.name]
        heading = f"[{number}/{len(stages) + 1}] {stage.name}"
        if ledger.is_done(stage.name, parameters):
            print(f"{heading}: done earlier, kept", file=sys.stderr, flush=True)
            continue
        if stage.session_dir is not None:
            moved = _move_aside(stage.session_dir)
            if moved is not None:
                print(f"{heading}: moved the incomplete {stage.session_dir.name}/ aside to {moved.name}/",
                      file=sys.stderr, flush=True)
        print(f"{heading}: klfd {' '.join(stage.argv)}", file=sys.stderr, flush=True)
        started = time.perf_counter()
        try:
            code = run_stage(stage)
        except KeyboardInterrupt:
            code = INTERRUPTED
        seconds = time.perf_counter() - started
        if code == INTERRUPTED or interrupts.received.is_set():
            ledger.mark_failed(stage.name, parameters, "interrupted")
            print(f"{heading}: interrupted; run the same command again to resume here", file=sys.stderr, flush=True)
            raise KeyboardInterrupt
        if code != 0:
            ledger.mark_failed(stage.name, parameters, f"exit code {code}")
            raise UserError(f"stage {stage.name} failed (exit code {code}); fix it and run again to resume there")
        ledger.mark_done(stage.name, parameters, seconds)
        print(f"{heading}: done in {seconds:.1f} s", file=sys.stderr, flush=True)
