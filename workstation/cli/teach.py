"""Run a scripted teaching session end to end: a daemon holds the world, a
virtual teacher guides the arm through the same API a person would use, and
every demonstration is recorded to DIR/demos/NNN.mcap (with DIR/manifest.json).

Prints one line per demonstration and the real-time factor. A DIR that
already holds a session is refused (nothing is mixed or overwritten);
--append adds to it only when the session's settings are the same.
"""

from __future__ import annotations

HELP = "run a scripted teaching session against the daemon"

EXAMPLES = """examples:
  klfd teach sessions/scoop.toml --out runs/scoop
  klfd teach sessions/place.toml --out runs/place-small --small      # few beans, short demos
  klfd teach sessions/scoop.toml --out runs/scoop-200 --beans 200     # a lighter bowl
  klfd teach sessions/pour.toml --out runs/pour --subprocess         # daemon as a separate process
  klfd teach sessions/scoop.toml --out runs/scoop --append           # more demonstrations, same settings
"""


def configure(parser) -> None:
    parser.add_argument("session", metavar="SESSION.toml", help="session file (sessions/*.toml)")
    parser.add_argument("--out", required=True, metavar="DIR", help="session directory (created if missing)")
    parser.add_argument("--small", action="store_true", help="apply the session's [small] overrides (fast)")
    parser.add_argument("--beans", type=int, default=None, metavar="N",
                        help="beans in the bowl instead of the session's n_beans (scooping)")
    parser.add_argument("--subprocess", action="store_true",
                        help="run the daemon as a 'klfd daemon' subprocess (default: a server thread)")
    parser.add_argument("--no-rrd", action="store_true", help="do not write the live DIR/teach.rrd")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--append", action="store_true",
                        help="add to a DIR that already holds a session, if it was taught with the same settings")


def run(args) -> int:
    import sys

    from recorder.teacher.session_config import load_session
    from recorder.teacher.teach_session import teach_session

    config = load_session(args.session, small=args.small)
    if args.beans is not None:
        from dataclasses import replace

        if args.beans < 0:
            raise ValueError(f"--beans: expected a count >= 0, got {args.beans}")
        config = replace(config, n_beans=args.beans)
    attach = None
    if not args.no_rrd and not args.subprocess:
        from viewer_blueprints.teaching_recording import attach_teaching_recording

        attach = attach_teaching_recording
    daemon_command = [sys.executable, "-m", "workstation.cli.main", "daemon"] if args.subprocess else None
    summary = teach_session(config, args.out, daemon_command=daemon_command, small=args.small,
                            progress=not args.quiet, attach=attach, live_recording=not args.no_rrd,
                            append=args.append)
    for demo in summary.demos:
        print(f"demo {demo['index']:3d}  {demo['demo_type']:10s}  location {demo['location']}  "
              f"goal ({demo['goal_xy'][0]:.3f}, {demo['goal_xy'][1]:.3f})  {demo['status']:9s}  "
              f"{demo['samples']:6d} samples  {demo['keyframes']:2d} keyframes  "
              f"spoon {demo['grams_in_spoon']:5.1f} g  cup {demo['grams_in_cup']:5.1f} g")
    print(f"klfd teach: {len(summary.demos)} demonstrations, {summary.simulated_seconds:.1f} s simulated in "
          f"{summary.wall_seconds:.1f} s ({summary.real_time_factor:.1f}x real time) -> {args.out}", file=sys.stderr)
    return 0
