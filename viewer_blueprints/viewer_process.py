"""Starting the Rerun viewer on a recording with its blueprint (``klfd view``).

- Native viewer where there is a display (``DISPLAY`` or ``WAYLAND_DISPLAY``
  set): ``python -m rerun_cli -`` with ``FILE.rrd`` then ``FILE.rbl``
  streamed on its standard input.
- Web viewer otherwise (or on request): ``python -m rerun_cli --serve-web
  --bind 127.0.0.1 ... -``, the same stream, serving the page and the data on
  the loopback interface only; the address to open is printed. (The Python
  ``serve_grpc`` / ``serve_web_viewer`` functions bind every interface and
  are never used; ``docs/rerun-mcap.md``.)

Rerun 0.41 loads files named on its command line one by one as separate
data sources, and a blueprint file alone fails ("Data source finished
without loading a recording"); streamed after the recording on standard
input, the blueprint applies to it (``docs/rerun-mcap.md``). A
demonstration file (``.mcap``) is still named on the command line.

Both also bind the viewer's own gRPC server to 127.0.0.1. Every port a
Rerun server of the project listens on is one browsers refuse to open
(:data:`BROWSER_BLOCKED_PORTS`): Rerun's servers answer any Host and Origin,
so a browser reaches the web viewer only through the checked
``workstation.viewer_proxy``. The viewer runs
in its own process group; stopping (Ctrl-C) terminates the whole group,
since ``rerun_cli`` starts the real viewer as a child process. Its
environment puts the shipped ROS packages (``ros_packages``) first on
``ROS_PACKAGE_PATH``, so a demonstration file (``.mcap``) shows the arm's
meshes (``docs/ros-interop.md``).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from urllib.parse import quote

from klfd.errors import UserError
from recorder.daemon.loopback import LOOPBACK

#: Ports a browser never connects to (the Fetch standard's "bad ports" that
#: need no privileges to listen on, less 4190 and 6679, which Chromium 156
#: still opens): Rerun's own page and data servers listen on these, so a web
#: page that rebinds its name to 127.0.0.1 cannot reach them; the browser
#: gets the viewer through ``workstation.viewer_proxy``, which checks Host
#: and Origin (docs/rerun-mcap.md).
BROWSER_BLOCKED_PORTS = (1719, 1720, 1723, 2049, 3659, 4045, 5060, 5061, 6000, 6566, 6665, 6666, 6667, 6668, 6669,
                         6697, 10080)


def has_display(environ=None) -> bool:
    """True when a native window can be opened (X11 or Wayland)."""
    environ = os.environ if environ is None else environ
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def blueprint_for(rrd_path: Path, view: str | None = None) -> Path | None:
    """The ``.rbl`` beside ``rrd_path`` (``NAME.rbl``, or ``NAME.<view>.rbl``);
    None when there is none and no view was asked for."""
    from viewer_blueprints.recording_files import blueprint_path

    path = blueprint_path(rrd_path, view)
    if path.is_file():
        return path
    if view is not None:
        views = sorted(p.name for p in rrd_path.parent.glob(rrd_path.stem + ".*.rbl"))
        raise UserError(f"{path}: no blueprint for view {view!r} (found: {', '.join(views) or 'none'})")
    return None


def port_is_free(port: int, host: str = LOOPBACK) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError:
            return False
    return True


def free_port(host: str = LOOPBACK) -> int:
    """A port the operating system says is free on ``host``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


def blocked_free_ports(count: int, host: str = LOOPBACK) -> list[int]:
    """``count`` free ports of :data:`BROWSER_BLOCKED_PORTS` on ``host``, in a
    random order (two viewers starting at once rarely pick the same);
    UserError when too few are free."""
    import random

    candidates = list(BROWSER_BLOCKED_PORTS)
    random.SystemRandom().shuffle(candidates)
    free = [port for port in candidates if port_is_free(port, host)][:count]
    if len(free) < count:
        raise UserError(f"the Rerun viewer needs {count} free ports among the ports browsers refuse "
                        f"({', '.join(map(str, BROWSER_BLOCKED_PORTS))}) on {host}; "
                        f"only {len(free)} are free: stop another viewer or station")
    return free


def web_address(web_port: int, grpc_port: int, host: str = LOOPBACK) -> str:
    """The page to open: the web viewer, pointed at the local data server,
    both under the loopback name ``host`` (``127.0.0.1`` or ``localhost``)."""
    source = f"rerun+http://{host}:{grpc_port}/proxy"
    return f"http://{host}:{web_port}/?url={quote(source, safe='')}"


#: The viewer's argument for "read the recording from standard input".
STANDARD_INPUT = "-"


def streamed_files(path: Path, blueprint: Path | None) -> list[Path]:
    """What :func:`start_viewer` streams to the viewer for ``path``: a
    recording (``.rrd``) then its blueprint; nothing for a demonstration
    file (``.mcap``, named on the command line)."""
    path = Path(path)
    if path.suffix != ".rrd":
        return []
    return [path] + ([Path(blueprint)] if blueprint is not None else [])


def viewer_command(path: Path, blueprint: Path | None, web: bool, web_port: int, grpc_port: int) -> list[str]:
    """The ``python -m rerun_cli`` command line; a recording and its
    ``blueprint`` come on standard input (:func:`streamed_files`)."""
    command = [sys.executable, "-m", "rerun_cli"]
    if web:
        command += ["--serve-web", "--web-viewer-port", str(web_port)]
    command += ["--bind", LOOPBACK, "--port", str(grpc_port)]
    command.append(STANDARD_INPUT if streamed_files(path, blueprint) else str(path))
    return command


def live_viewer_command(web_port: int, grpc_port: int, server_memory_limit: str = "2GiB",
                        newest_first: bool = False) -> list[str]:
    """The ``python -m rerun_cli`` command serving the web viewer on
    127.0.0.1:``web_port`` and, on 127.0.0.1:``grpc_port``, the data server a
    live recording streams to (``rerun+http://127.0.0.1:PORT/proxy``); it
    buffers up to ``server_memory_limit`` for viewers that connect later.
    ``newest_first``: a viewer that connects gets the newest of that buffer
    first (a late tab shows now at once, the past fills in behind)."""
    return [sys.executable, "-m", "rerun_cli", "--serve-web", "--web-viewer-port", str(web_port), "--bind", LOOPBACK,
            "--port", str(grpc_port), "--server-memory-limit", server_memory_limit, "--hide-welcome-screen",
            "--expect-data-soon", *(["--newest-first"] if newest_first else [])]


def stop_group(process: subprocess.Popen, timeout: float = 5.0) -> None:
    """Terminate the process group of ``process`` (SIGTERM, then SIGKILL)."""
    if process.poll() is not None:
        return
    try:
        os.killpg(process.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.wait()


def viewer_environment(environ=None) -> dict[str, str]:
    """``environ`` (default ``os.environ``) with analytics off and the
    shipped ROS packages first on ``ROS_PACKAGE_PATH``."""
    from ros_packages import ROS_PACKAGE_PATH

    environment = dict(os.environ if environ is None else environ, RERUN_DISABLE_ANALYTICS="1")
    entries = [e for e in environment.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if e and e != str(ROS_PACKAGE_PATH)]
    environment["ROS_PACKAGE_PATH"] = os.pathsep.join([str(ROS_PACKAGE_PATH), *entries])
    return environment


def start_viewer(command: list[str], quiet: bool = False, stream: list[Path] = ()) -> subprocess.Popen:
    """Start ``command`` in a new process group (:func:`viewer_environment`);
    the files ``stream`` are written, one after the other, to its standard
    input by a thread, which then closes it."""
    environment = viewer_environment()
    output = subprocess.DEVNULL if quiet else None
    process = subprocess.Popen(command, env=environment, start_new_session=True, stdout=output, stderr=output,
                               stdin=subprocess.PIPE if stream else None)
    if stream:
        threading.Thread(target=_feed, args=(process.stdin, list(stream)), name="viewer-input", daemon=True).start()
    return process


def _feed(pipe, files: list[Path]) -> None:
    try:
        with pipe:
            for path in files:
                with open(path, "rb") as source:
                    shutil.copyfileobj(source, pipe, 1 << 20)
    except (BrokenPipeError, OSError, ValueError):
        pass  # the viewer closed first (stopped, or failed: its exit code tells)


def wait_for_port(port: int, process: subprocess.Popen, timeout: float = 20.0) -> bool:
    """Wait until something listens on 127.0.0.1:``port`` (or the process
    ends); True when it does."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            probe.settimeout(0.2)
            if probe.connect_ex((LOOPBACK, port)) == 0:
                return True
        time.sleep(0.1)
    return False


def start_on_blocked_ports(command_for, count: int, quiet: bool = False, attempts: int = 3):
    """Start the viewer command ``command_for(*ports)`` on ``count`` free
    ports of :data:`BROWSER_BLOCKED_PORTS` and wait until it listens on all;
    other ports are tried when it ends first (another viewer took one in
    the meantime). Returns (process, ports); RuntimeError after ``attempts``."""
    for _ in range(attempts):
        ports = blocked_free_ports(count)
        process = start_viewer(command_for(*ports), quiet=quiet)
        if all(wait_for_port(port, process) for port in ports):
            return process, ports
        stop_group(process)
    raise RuntimeError(f"the Rerun viewer did not start on ports browsers refuse (exit code {process.poll()})")
