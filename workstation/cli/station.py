"""Teach the simulated arm by hand from a browser: the teaching daemon at
real-time pace and one page on 127.0.0.1 with the live 3D view (the Rerun web
viewer), the hand controls, the teaching commands and the skill relearned
after every demonstration.

Demonstrations are recorded to DIR/demos/NNN.mcap as with 'klfd daemon';
the live teaching recording is DIR/teach.rrd; the relearned models are
DIR/model/klfd.spd.json (and gmm_gmr.json with two trajectory
demonstrations). Ctrl-C closes an open demonstration cleanly (interrupted).
pybullet's build-time banner is kept off the terminal: stdout carries the
page's address, and an error is the only line a failed start prints.
"""

from __future__ import annotations

HELP = "teach the arm by hand from a browser page on 127.0.0.1"

EXAMPLES = """examples:
  klfd station --session sessions/scoop.toml --out runs/by-hand        # then open the printed address
  klfd station --session sessions/place.toml --out runs/place --port 8770
  klfd station --session sessions/scoop.toml --small --out runs/quick --no-viewer
  klfd station --session sessions/scoop_pour.toml --small --out runs/by-hand-sp   # N: next placement
over ssh: ssh -L 8770:127.0.0.1:8770 -L VIEW:127.0.0.1:VIEW host
(the page and the 3D view's port, printed at the start; keep the same port numbers)
"""


def configure(parser) -> None:
    from workstation.cli.daemon import add_world_arguments

    add_world_arguments(parser)
    parser.add_argument("--port", type=int, default=8770, help="the page's port on 127.0.0.1 (default 8770; 0 = free)")
    parser.add_argument("--no-viewer", action="store_true", help="no 3D view (saves the viewer's CPU)")


def _import_pybullet_quietly() -> None:
    """Import pybullet with file descriptors 1 and 2 on /dev/null: its
    module prints "pybullet build time: ..." through C's stdio when imported."""
    import ctypes
    import os
    import sys

    sys.stdout.flush()
    sys.stderr.flush()
    saved, quiet = [os.dup(1), os.dup(2)], os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)
    os.dup2(quiet, 2)
    try:
        import pybullet  # noqa: F401
    finally:
        ctypes.CDLL(None).fflush(None)  # C's buffered banner goes to /dev/null, not later to the terminal
        for descriptor, copy in ((1, saved[0]), (2, saved[1])):
            os.dup2(copy, descriptor)
            os.close(copy)
        os.close(quiet)


def run(args) -> int:
    import signal
    import sys
    import threading

    from klfd.errors import UserError
    from workstation.cli.daemon import world_and_session
    from workstation.station.teaching_station import Station

    if not 0 <= args.port <= 65535:
        raise UserError(f"--port: expected a port number 0-65535, got {args.port}")
    _import_pybullet_quietly()
    world, session = world_and_session(args)
    try:
        station = Station(args.out, world, session=session, port=args.port, viewer=not args.no_viewer)
    except OSError as error:
        raise UserError(f"--port {args.port}: cannot listen on 127.0.0.1 ({error.strerror or error})") from None
    stop = threading.Event()

    def stopping(signum, frame):
        stop.set()

    signal.signal(signal.SIGTERM, stopping)
    signal.signal(signal.SIGINT, stopping)
    for result in station.daemon.recovered:
        print(f"klfd station: recovered {result.path} ({result.messages} messages)", file=sys.stderr)
    placement = station.placement_status()
    where = f"goal {list(world.goal_xy)}" if placement is None else f"placement {placement['label']}"
    print(f"klfd station: {world.skill} at {where}, recording into {station.out_dir / 'demos'}", file=sys.stderr)
    if station.viewer_url():
        print(f"klfd station: 3D view {station.viewer_url()}", file=sys.stderr)
    print(f"klfd station: open {station.url} (127.0.0.1 only; Ctrl-C to stop)", flush=True)
    try:
        while not stop.wait(0.2) and not station.daemon.closed:
            pass
    finally:
        demo = station.daemon.machine.demo
        closing = "" if demo is None else f" (demonstration {demo.index} is closed as interrupted)"
        print(f"klfd station: stopping{closing}", file=sys.stderr)
        station.close()
    return 0
