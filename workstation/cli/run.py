"""Run the whole chain on the default sessions and write a results report.

Teaches scooping, pouring, placing and the two-object scoop and pour
(scoop_pour) with the scripted teacher (MCAP recordings and teach.rrd),
learns each skill (learn.rrd, models), evaluates every method at the
held-out goal (evaluate.rrd, metrics) with its goal map (over pairs of
placements for scoop_pour), runs the letters
experiment, and writes DIR/report.md and DIR/report.html. An interrupted run
keeps its completed stages; running the same command again resumes.
"""

from __future__ import annotations

HELP = "the whole chain on the default sessions, with a report"

EXAMPLES = """examples:
  klfd run                                  # quick profile into runs/quick (about 4 minutes on 2 cores)
  klfd run --profile paper --out runs/paper # the paper's sizes: 450 beans, 10 trials, 18 replays (about 11 minutes)
  klfd run --out runs/quick                 # again after an interruption: resumes

profiles:
  quick  450 beans, 3 trials per learned method, each demonstration replayed once;
         scoop_pour from its [small] session, a map of 6 (bowl, cup) pairs
  paper  450 beans, 10 trials per learned method, each demonstration replayed 3 times;
         scoop_pour's full session, a map of 16 pairs
  tiny   the sessions' [small] settings, one trial, letters P and M: checks an install in about a minute
"""


def configure(parser) -> None:
    parser.add_argument("--profile", choices=("quick", "paper", "tiny"), default="quick",
                        help="sizes of the run (default quick; tiny takes about a minute)")
    parser.add_argument("--out", default=None, metavar="DIR", help="run directory (default runs/PROFILE)")
    parser.add_argument("--sessions", default=None, metavar="DIR",
                        help="folder of scoop/pour/place.toml (default: the project's sessions/)")
    parser.add_argument("--seed", type=int, default=None,
                        help="base seed of evaluation trials and the letters teacher (default 0)")


def run(args) -> int:
    from dataclasses import replace
    from pathlib import Path

    from workstation.chain import DEFAULT_SESSIONS, PROFILES, run_chain

    profile = PROFILES[args.profile]
    if args.seed is not None:
        profile = replace(profile, seed=args.seed)
    out = Path(args.out or f"runs/{profile.name}")
    run_chain(out, profile, Path(args.sessions) if args.sessions else DEFAULT_SESSIONS, debug=args.debug)
    print(f"klfd run: report at {out / 'report.md'} and {out / 'report.html'}")
    return 0
