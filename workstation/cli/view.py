"""Open a .rrd recording with its saved blueprint (the .rbl beside it), or a
demonstration file (.mcap; the arm's meshes come from the shipped ROS
packages, put on the viewer's ROS_PACKAGE_PATH).

Uses the native Rerun viewer where there is a display (DISPLAY or
WAYLAND_DISPLAY set); otherwise, or with --web, serves the web viewer on
127.0.0.1 only and prints the address to open in a browser. Ctrl-C stops
the viewer and everything it started.
"""

from __future__ import annotations

HELP = "open a .rrd recording with its blueprint, or a demonstration .mcap"

EXAMPLES = """examples:
  klfd view runs/scoop/learn.rrd                       # native viewer, learn.rbl (all views as tabs)
  klfd view runs/scoop/learn.rrd --view alignment      # learn.alignment.rbl
  klfd view runs/scoop/teach.rrd --web --port 9090     # browser: open the printed http://127.0.0.1:9090/... address
  klfd view runs/scoop/demos/000.mcap                  # one demonstration file, the arm from its URDF

views of learn.rrd: overview, conversion, alignment, clusters, reproduction
(over ssh: ssh -L 9090:127.0.0.1:9090 -L GRPC:127.0.0.1:GRPC host, then open the address)
"""


def configure(parser) -> None:
    parser.add_argument("file", metavar="FILE", help="recording to open (.rrd, or a demonstration .mcap)")
    parser.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1 instead of a window")
    parser.add_argument("--port", type=int, default=9090, help="web viewer HTTP port (default 9090)")
    parser.add_argument("--grpc-port", type=int, default=None,
                        help="port of the viewer's data server on 127.0.0.1 (default: a free one)")
    parser.add_argument("--view", default=None, metavar="NAME",
                        help="open FILE.<NAME>.rbl instead of FILE.rbl (e.g. alignment)")


def run(args) -> int:
    import signal
    import sys
    from pathlib import Path

    from klfd.errors import UserError
    from viewer_blueprints import viewer_process as vp

    path = Path(args.file)
    if not path.is_file():
        raise UserError(f"{path}: no such recording")
    if path.suffix not in (".rrd", ".mcap"):
        raise UserError(f"{path}: expected a .rrd recording or a .mcap demonstration file")
    for name in ("port", "grpc_port"):
        value = getattr(args, name)
        if value is not None and not 1 <= value <= 65535:
            raise UserError(f"--{name.replace('_', '-')}: expected a port number 1-65535, got {value}")
    if path.suffix == ".mcap" and args.view is not None:
        raise UserError("--view: a demonstration file has no saved views; open it without --view")
    blueprint = vp.blueprint_for(path, args.view) if path.suffix == ".rrd" else None
    if blueprint is None and path.suffix == ".rrd":
        print(f"klfd view: no {path.with_suffix('.rbl').name} beside {path.name}; using the recording's own layout",
              file=sys.stderr)
    web = args.web or not vp.has_display()
    grpc_port = args.grpc_port or vp.free_port()
    if not vp.port_is_free(grpc_port):
        raise UserError(f"--grpc-port: port {grpc_port} on 127.0.0.1 is in use")
    if web and not vp.port_is_free(args.port):
        raise UserError(f"--port: port {args.port} on 127.0.0.1 is in use; choose another with --port N")
    command = vp.viewer_command(path, blueprint, web, args.port, grpc_port)

    def interrupted(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupted)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # also when started with SIGINT ignored
    process = vp.start_viewer(command, stream=vp.streamed_files(path, blueprint))
    try:
        if web:
            if not vp.wait_for_port(args.port, process):
                code = process.poll()
                raise UserError(f"the web viewer did not start (exit code {code}); command: {' '.join(command)}")
            print(f"klfd view: serving {path.name}" + (f" with {blueprint.name}" if blueprint else "")
                  + " on 127.0.0.1 only; open this address in a browser (Ctrl-C to stop):", flush=True)
            print(vp.web_address(args.port, grpc_port), flush=True)
        else:
            print(f"klfd view: opening {path.name}" + (f" with {blueprint.name}" if blueprint else ""), flush=True)
        return int(process.wait() or 0)
    except KeyboardInterrupt:
        print("klfd view: stopping the viewer", file=sys.stderr)
        return 0
    finally:
        vp.stop_group(process)
