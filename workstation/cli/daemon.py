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


def add_world_arguments(parser) -> None:
    """--out, --session, --small, --skill, --beans: the session directory and
    the world a daemon holds (read by :func:`world_and_session`)."""
    parser.add_argument("--out", required=True, metavar="DIR", help="session directory (created if missing)")
    parser.add_argument("--session", metavar="FILE", help="session TOML (skill, goals, beans, time step)")
    parser.add_argument("--small", action="store_true", help="apply the session's [small] overrides")
    parser.add_argument("--skill", choices=("scoop", "pour", "place"), help="skill when no --session is given")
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


def world_and_session(args):
    """(WorldConfig, session facts dict) from :func:`add_world_arguments`' options."""
    from dataclasses import replace

    from klfd.errors import UserError
    from recorder.teacher.session_config import load_session
    from recorder.world.world import WorldConfig

    if args.session:
        config = load_session(args.session, small=args.small)
        world = config.world_config()
        session = config.to_dict()
    else:
        if args.small:
            raise UserError("--small: needs --session FILE")
        world = WorldConfig(skill=args.skill or "scoop")
        session = {"skill": world.skill, "n_beans": world.n_beans, "time_step": world.time_step}
    if args.beans is not None:
        if args.beans < 0:
            raise UserError(f"--beans: expected a number >= 0, got {args.beans}")
        world = replace(world, n_beans=args.beans)
        session["n_beans"] = args.beans
    return world, session


def run(args) -> int:
    import json
    import os
    import signal
    import sys
    from pathlib import Path

    from recorder.daemon.client import ADDRESS_FILE, DEFAULT_PORT
    from recorder.daemon.daemon import TeachingDaemon, WorldBuildError
    from recorder.daemon.server import ControlServer, loopback_host

    host = loopback_host(args.host)
    world, session = world_and_session(args)
    out = Path(args.out)
    try:
        daemon = TeachingDaemon(out, world, session=session, pace=args.pace)
    except WorldBuildError as error:
        if not args.session:
            raise
        from recorder.teacher.session_config import goal_error, load_session

        raise goal_error(load_session(args.session, small=args.small), world.goal_xy, error) from None
    for result in daemon.recovered:
        print(f"klfd daemon: recovered {result.path} ({result.messages} messages, stopped at: {result.stopped_at})",
              file=sys.stderr)
    try:
        if not args.no_rrd:
            from viewer_blueprints.teaching_recording import attach_teaching_recording

            live = attach_teaching_recording(daemon, viewer_url=args.viewer)
            print(f"klfd daemon: live recording {live.path}", file=sys.stderr)
        if args.socket:
            server = ControlServer(daemon.handle, socket_path=args.socket, idle_timeout=args.idle_timeout)
            address = {"socket": str(Path(args.socket).resolve())}
        else:
            server = ControlServer(daemon.handle, host=host, port=DEFAULT_PORT if args.port is None else args.port,
                                   idle_timeout=args.idle_timeout)
            address = {"host": server.address[0], "port": server.address[1]}
    except BaseException:
        daemon.close("could not listen")
        raise
    address_file = out / ADDRESS_FILE
    temporary = address_file.with_suffix(".tmp")
    temporary.write_text(json.dumps({**address, "pid": os.getpid()}) + "\n")
    os.replace(temporary, address_file)

    def stop(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second signal must not break the clean close
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    print(f"klfd daemon: {world.skill} at goal {list(world.goal_xy)}, serving {address}, pace {args.pace}; "
          f"recording into {out / 'demos'}", file=sys.stderr)
    server.start_thread()
    try:
        while not daemon.stop_requested.wait(0.2):
            pass
    except KeyboardInterrupt:
        print("klfd daemon: stopping (an open demonstration is closed as interrupted)", file=sys.stderr)
    finally:
        server.replied_shutdown.wait(2.0 if daemon.stop_requested.is_set() else 0.0)
        daemon.close("signal")
        server.close()
        try:
            address_file.unlink()
        except OSError:
            pass
    return 0
