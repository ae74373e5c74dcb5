"""Open a .rrd recording with its saved blueprint (the .rbl beside it), or a
demonstration file (.mcap; the arm's meshes come from the shipped ROS
packages, put on the viewer's ROS_PACKAGE_PATH).

Uses the native Rerun viewer where there is a display (DISPLAY or
WAYLAND_DISPLAY set); otherwise, or with --web, serves the web viewer on
127.0.0.1 only and prints the address to open in a browser: Rerun's own
page and data servers listen on ports browsers refuse, and the browser
reaches both through one port that checks Host and Origin
(workstation/viewer_proxy.py). Ctrl-C stops the viewer and everything it
started.
"""

from __future__ import annotations

HELP = "open a .rrd recording with its blueprint, or a demonstration .mcap"

EXAMPLES = """examples:
  klfd view runs/scoop/learn.rrd                       # native viewer, learn.rbl (all views as tabs)
  klfd view runs/scoop/learn.rrd --view alignment      # learn.alignment.rbl
  klfd view runs/scoop/teach.rrd --web --port 9090     # browser: open the printed http://127.0.0.1:9090/... address
  klfd view runs/scoop/demos/000.mcap                  # one demonstration file, the arm from its URDF

views of learn.rrd: overview, conversion, alignment, clusters, reproduction
(over ssh: ssh -L 9090:127.0.0.1:9090 host, then open the address)
"""


def configure(parser) -> None:
    parser.add_argument("file", metavar="FILE", help="recording to open (.rrd, or a demonstration .mcap)")
    parser.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1 instead of a window")
    parser.add_argument("--port", type=int, default=9090, help="web viewer HTTP port (default 9090)")
    parser.add_argument("--grpc-port", type=int, default=None,
                        help="port of the viewer's own data server on 127.0.0.1, one of the ports browsers refuse "
                             "(default: a free one of them)")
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
    if args.grpc_port is not None and args.grpc_port not in vp.BROWSER_BLOCKED_PORTS:
        raise UserError(f"--grpc-port: expected one of the ports browsers refuse "
                        f"({', '.join(map(str, vp.BROWSER_BLOCKED_PORTS))}), got {args.grpc_port}")
    if path.suffix == ".mcap" and args.view is not None:
        raise UserError("--view: a demonstration file has no saved views; open it without --view")
    blueprint = vp.blueprint_for(path, args.view) if path.suffix == ".rrd" else None
    if blueprint is None and path.suffix == ".rrd":
        print(f"klfd view: no {path.with_suffix('.rbl').name} beside {path.name}; using the recording's own layout",
              file=sys.stderr)
    web = args.web or not vp.has_display()
    if args.grpc_port is not None and not vp.port_is_free(args.grpc_port):
        raise UserError(f"--grpc-port: port {args.grpc_port} on 127.0.0.1 is in use")
    if web and not vp.port_is_free(args.port):
        raise UserError(f"--port: port {args.port} on 127.0.0.1 is in use; choose another with --port N")
    # Rerun's own servers on ports browsers refuse; with --web the browser reaches them through the checked proxy
    rerun_ports = [port for port in vp.blocked_free_ports(3) if port != args.grpc_port]
    grpc_port = args.grpc_port or rerun_ports.pop()
    web_port = rerun_ports.pop()
    command = vp.viewer_command(path, blueprint, web, web_port, grpc_port)

    def interrupted(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupted)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # also when started with SIGINT ignored
    process = vp.start_viewer(command)
    proxy = None
    try:
        if web:
            if not (vp.wait_for_port(web_port, process) and vp.wait_for_port(grpc_port, process)):
                code = process.poll()
                raise UserError(f"the web viewer did not start (exit code {code}); command: {' '.join(command)}")
            from workstation.viewer_proxy import ViewerProxy

            try:
                proxy = ViewerProxy(web_port, grpc_port, port=args.port,
                                    log=lambda line: print(line, file=sys.stderr, flush=True))
            except OSError as error:
                raise UserError(f"--port: cannot listen on 127.0.0.1:{args.port} ({error.strerror or error})") from None
            print(f"klfd view: serving {path.name}" + (f" with {blueprint.name}" if blueprint else "")
                  + " on 127.0.0.1 only; open this address in a browser (Ctrl-C to stop):", flush=True)
            print(proxy.viewer_url(), flush=True)
        else:
            print(f"klfd view: opening {path.name}" + (f" with {blueprint.name}" if blueprint else ""), flush=True)
        return int(process.wait() or 0)
    except KeyboardInterrupt:
        print("klfd view: stopping the viewer", file=sys.stderr)
        return 0
    finally:
        vp.stop_group(process)
        if proxy is not None:
            proxy.close()
