"""Hold the simulated teaching world and serve the teaching API on 127.0.0.1
(or a Unix socket); every demonstration is recorded to DIR/demos/NNN.mcap.

Requests are newline-delimited JSON (see recorder/daemon/protocol.py); send them with
'klfd demo'. The world is the session file's skill at its first teaching goal
(or --skill with the default goal). SIGTERM or Ctrl-C closes an open
demonstration cleanly (status 'interrupted'); a crashed daemon's partial file
is recovered when it starts again on the same DIR.
"""

from __future__ import annotations

HELP = "hold the simulated world and serve the teaching API on 127.0.0.1"

EXAMPLES = """examples:
  klfd daemon --out runs/mine --session sessions/place.toml        # port 45710, real-time pace
  klfd daemon --out runs/mine --skill scoop --beans 150 --port 0   # a free port, written to runs/mine/daemon.json
  klfd daemon --out runs/mine --socket /tmp/klfd.sock --pace fast
then, in another shell:
  klfd demo --dir runs/mine start --type keyframe
"""


PARAMETER_FLAGS = {"directory": "--out", "session_file": "--session", "n_beans": "--beans",
                   "socket_path": "--socket"}
"""The option of each ``recorder.daemon.serve.DaemonSettings`` field not named as the option."""


def add_world_arguments(parser) -> None:
    """--out, --session, --small, --skill, --beans: the session directory and
    the world a daemon holds (read by :func:`world_and_session`)."""
    from recorder.world.skills import SKILLS

    parser.add_argument("--out", required=True, metavar="DIR", help="session directory (created if missing)")
    parser.add_argument("--session", metavar="FILE", help="session TOML (skill, goals, beans, time step)")
    parser.add_argument("--small", action="store_true", help="apply the session's [small] overrides")
    parser.add_argument("--skill", choices=SKILLS, help="skill when no --session is given")
    parser.add_argument("--beans", type=int, default=None, help="override the number of beans")


def configure(parser) -> None:
    from recorder.daemon.server import IDLE_TIMEOUT_SECONDS

    add_world_arguments(parser)
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--port", type=int, default=None, help="loopback TCP port (default 45710; 0 = any free port)")
    where.add_argument("--socket", metavar="PATH", help="serve on a Unix socket instead of TCP")
    parser.add_argument("--host", default="127.0.0.1", help="loopback address only: 127.0.0.1, ::1 or localhost")
    parser.add_argument("--pace", choices=("realtime", "fast"), default="realtime",
                        help="default pacing of hand streams (realtime for people, fast for scripts)")
    parser.add_argument("--no-rrd", action="store_true", help="do not write the live DIR/teach.rrd")
    parser.add_argument("--idle-timeout", type=float, default=IDLE_TIMEOUT_SECONDS, metavar="SECONDS",
                        help=f"close a connection silent this long between requests (default {IDLE_TIMEOUT_SECONDS:g})")
    parser.add_argument("--viewer", metavar="URL", default=None,
                        help="also stream live to a Rerun viewer on 127.0.0.1 (rerun+http://127.0.0.1:PORT/proxy)")


def daemon_settings(args):
    """``recorder.daemon.serve.DaemonSettings`` of the parsed options."""
    from pathlib import Path

    from recorder.daemon.serve import DaemonSettings

    extra = {}
    for name, option in (("port", "port"), ("socket_path", "socket"), ("host", "host"), ("pace", "pace"),
                         ("idle_timeout", "idle_timeout")):
        if getattr(args, option, None) is not None:
            extra[name] = Path(getattr(args, option)) if name == "socket_path" else getattr(args, option)
    return DaemonSettings(directory=Path(args.out), session_file=Path(args.session) if args.session else None,
                          small=args.small, skill=args.skill, n_beans=args.beans, **extra)


def world_and_session(args):
    """(WorldConfig, session facts dict) from :func:`add_world_arguments`' options."""
    from klfd.errors import ParameterError
    from recorder.daemon import serve
    from workstation.config_options import translated

    try:
        return serve.world_and_session(daemon_settings(args))
    except ParameterError as error:
        raise translated(error, PARAMETER_FLAGS) from None


def run(args) -> int:
    import sys

    from recorder.daemon.serve import serve_daemon

    attach = None
    if not args.no_rrd:
        from viewer_blueprints.teaching_recording import attach_teaching_recording

        def attach(daemon):
            return attach_teaching_recording(daemon, viewer_url=args.viewer)

    return serve_daemon(daemon_settings(args), attach=attach,
                        report=lambda line: print(f"klfd daemon: {line}", file=sys.stderr, flush=True))
