"""Teach the simulated arm by hand from a browser: the teaching daemon at
real-time pace and one page on 127.0.0.1 with the live 3D view (the Rerun web
viewer), the hand controls, the teaching commands and the skill relearned
after every demonstration.

Demonstrations are recorded to DIR/demos/NNN.mcap as with 'klfd daemon';
the live teaching recording is DIR/teach.rrd; the relearned models are
DIR/model/klfd.spd.json (and gmm_gmr.json with two trajectory
demonstrations). Ctrl-C closes an open demonstration cleanly (interrupted).
"""

from __future__ import annotations

HELP = "teach the arm by hand from a browser page on 127.0.0.1"

EXAMPLES = """examples:
  klfd station --session sessions/scoop.toml --out runs/by-hand        # then open the printed address
  klfd station --session sessions/place.toml --out runs/place --port 8770
  klfd station --session sessions/scoop.toml --small --out runs/quick --no-viewer
over ssh: ssh -L 8770:127.0.0.1:8770 -L VIEW:127.0.0.1:VIEW host
(the page and the 3D view's port, printed at the start; keep the same port numbers)
"""


def configure(parser) -> None:
    from workstation.cli.daemon import add_world_arguments

    add_world_arguments(parser)
    parser.add_argument("--port", type=int, default=8770, help="the page's port on 127.0.0.1 (default 8770; 0 = free)")
    parser.add_argument("--no-viewer", action="store_true", help="no 3D view (saves the viewer's CPU)")


def run(args) -> int:
    import signal
    import sys
    import threading

    from workstation.cli.daemon import world_and_session
    from klfd.errors import UserError
    from workstation.station.teaching_station import Station

    if not 0 <= args.port <= 65535:
        raise UserError(f"--port: expected a port number 0-65535, got {args.port}")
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
    print(f"klfd station: {world.skill} at goal {list(world.goal_xy)}, recording into {station.out_dir / 'demos'}",
          file=sys.stderr)
    if station.viewer_url():
        print(f"klfd station: 3D view {station.viewer_url()}", file=sys.stderr)
    print(f"klfd station: open {station.url} (127.0.0.1 only; Ctrl-C to stop)", flush=True)
    try:
        while not stop.wait(0.2) and not station.daemon.closed:
            pass
    finally:
        print("klfd station: stopping (an open demonstration is closed as interrupted)", file=sys.stderr)
        station.close()
    return 0
