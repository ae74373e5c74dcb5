"""Send one command to a running teaching daemon and print its reply (JSON).

Exits 0 on an ok reply, 1 on an error reply (the reason is printed on stderr),
2 when no daemon answers. Hand targets are read as JSON from --waypoints or a
file: [[t, px, py, pz, qx, qy, qz, qw], ...] (t in seconds from now, metres,
quaternion x-y-z-w).
"""

from __future__ import annotations

HELP = "send one command to a running daemon (start, keyframe, end, ...)"

EXAMPLES = """examples:
  klfd demo status                                   # daemon on 127.0.0.1:45710
  klfd demo --dir runs/mine start --type keyframe     # address from runs/mine/daemon.json
  klfd demo hand --frame object --waypoints '[[1.0, -0.05, 0, 0.15, 0, 0, 0, 1]]'
  klfd demo keyframe
  klfd demo segment on
  klfd demo end
  klfd demo --socket /tmp/klfd.sock discard --reason "bumped the bowl"
  klfd demo reset --goal 0.74,0.05 --seed 3
"""

COMMANDS = ("start", "keyframe", "segment", "end", "discard", "status", "hand", "settle", "release", "reset",
            "shutdown")


def configure(parser) -> None:
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--port", type=int, default=None, help="daemon's loopback port (default 45710)")
    where.add_argument("--socket", metavar="PATH", help="daemon's Unix socket")
    where.add_argument("--dir", metavar="DIR", help="session directory of the daemon (reads DIR/daemon.json)")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds to wait for the reply")
    parser.add_argument("command", choices=COMMANDS, metavar="COMMAND", help=", ".join(COMMANDS))
    parser.add_argument("state", nargs="?", choices=("on", "off"), help="for 'segment': on or off")
    parser.add_argument("--type", dest="demo_type", help="start: trajectory, keyframe or hybrid")
    parser.add_argument("--reason", help="discard: why")
    parser.add_argument("--waypoints", help="hand: JSON list of [t, px, py, pz, qx, qy, qz, qw], or @FILE")
    parser.add_argument("--frame", choices=("base", "object"), help="hand: frame of the waypoints (default base)")
    parser.add_argument("--interpolation", choices=("linear", "hold"), help="hand: between waypoints")
    parser.add_argument("--pace", choices=("realtime", "fast"), help="hand/settle: override the daemon's pace")
    parser.add_argument("--seconds", type=float, help="settle: simulated seconds")
    parser.add_argument("--goal", metavar="X,Y", help="reset: goal location in metres")
    parser.add_argument("--seed", type=int, help="reset: world seed")


def _fields(args) -> dict:
    import json
    from pathlib import Path

    from klfd.errors import UserError

    fields = {}
    if args.command == "start":
        if not args.demo_type:
            raise UserError("start: needs --type trajectory|keyframe|hybrid")
        fields["type"] = args.demo_type
    if args.command == "segment":
        if not args.state:
            raise UserError("segment: needs 'on' or 'off'")
        fields["state"] = args.state
    if args.command == "discard" and args.reason:
        fields["reason"] = args.reason
    if args.command == "hand":
        if not args.waypoints:
            raise UserError("hand: needs --waypoints JSON or @FILE")
        text = Path(args.waypoints[1:]).read_text() if args.waypoints.startswith("@") else args.waypoints
        try:
            fields["waypoints"] = json.loads(text)
        except ValueError as error:
            raise UserError(f"hand --waypoints: not JSON ({error})") from None
        for name in ("frame", "interpolation"):
            if getattr(args, name):
                fields[name] = getattr(args, name)
    if args.command in ("hand", "settle") and args.pace:
        fields["pace"] = args.pace
    if args.command == "settle":
        if args.seconds is None:
            raise UserError("settle: needs --seconds")
        fields["seconds"] = args.seconds
    if args.command == "reset":
        if not args.goal:
            raise UserError("reset: needs --goal X,Y")
        try:
            fields["goal_xy"] = [float(v) for v in args.goal.split(",")]
        except ValueError:
            raise UserError(f"reset --goal: expected X,Y in metres, got {args.goal!r}") from None
        if args.seed is not None:
            fields["seed"] = args.seed
    return fields


def run(args) -> int:
    import json
    import sys

    from klfd.errors import UserError
    from recorder.daemon.client import DaemonClient, address_from_directory

    fields = _fields(args)
    port, socket_path = args.port, args.socket
    if args.dir:
        address = address_from_directory(args.dir)
        port, socket_path = address.get("port"), address.get("socket")
    try:
        client = DaemonClient(port=port, socket_path=socket_path, timeout=args.timeout, connect_timeout=2.0)
    except ConnectionError as error:
        raise UserError(f"{error}; start one with 'klfd daemon --out DIR'") from None
    with client:
        reply = client.request(args.command, **fields)
    print(json.dumps(reply, indent=2))
    if not reply.get("ok"):
        print(f"klfd demo {args.command}: {reply.get('error')}", file=sys.stderr)
        return 1
    return 0
