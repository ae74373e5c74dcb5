"""Serve one teaching daemon until it is told to stop: the world of a
session file (or of a skill), the control server on a loopback port or a
Unix socket, and ``DIR/daemon.json`` saying where it listens.

:func:`serve_daemon` is the daemon process's body, called by this
package's own entry point (``python -m recorder.daemon``, the process
:func:`recorder.teacher.teach_session.teach_session` starts) and by the
workstation's ``klfd daemon``, which also attaches the live teaching
recording. Errors name :class:`DaemonSettings`' fields
(:class:`klfd.errors.ParameterError`); messages go to ``report``.
"""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from klfd.errors import ParameterError
from recorder.daemon.server import IDLE_TIMEOUT_SECONDS
from recorder.world.skills import SKILLS


@dataclass(frozen=True)
class DaemonSettings:
    """What one daemon serves.

    ``directory``: the session directory (created if missing);
    ``session_file``: a session TOML (skill, goals, beans, time step), or
    None for ``skill`` at its default goal; ``small``: the session's
    ``[small]`` overrides; ``n_beans``: beans instead of the session's;
    ``port``: loopback TCP port (None = the default 45710, 0 = any free
    one) or ``socket_path`` instead; ``host``: a loopback address;
    ``pace``: default pacing of hand streams; ``idle_timeout``: seconds a
    silent connection stays open.
    """

    directory: Path
    session_file: Path | None = None
    small: bool = False
    skill: str | None = None
    n_beans: int | None = None
    port: int | None = None
    socket_path: Path | None = None
    host: str = "127.0.0.1"
    pace: str = "realtime"
    idle_timeout: float = IDLE_TIMEOUT_SECONDS


def world_and_session(settings: DaemonSettings):
    """(WorldConfig, session facts dict) of ``settings``."""
    from recorder.teacher.session_config import load_session
    from recorder.world.world import WorldConfig

    if settings.skill is not None and settings.skill not in SKILLS:
        raise ParameterError("skill", f"expected one of {', '.join(SKILLS)}, got {settings.skill!r}")
    if settings.session_file is not None:
        config = load_session(settings.session_file, small=settings.small)
        world = config.world_config()
        session = config.to_dict()
    else:
        if settings.small:
            raise ParameterError("small", "needs a session file")
        world = WorldConfig(skill=settings.skill or "scoop")
        session = {"skill": world.skill, "n_beans": world.n_beans, "time_step": world.time_step}
    if settings.n_beans is not None:
        if settings.n_beans < 0:
            raise ParameterError("n_beans", f"expected a number >= 0, got {settings.n_beans}")
        world = replace(world, n_beans=settings.n_beans)
        session["n_beans"] = settings.n_beans
    return world, session


def serve_daemon(settings: DaemonSettings, attach: Callable | None = None,
                 report: Callable[[str], None] = print) -> int:
    """Run the daemon of ``settings`` until a ``shutdown`` request, SIGTERM
    or Ctrl-C; an open demonstration is then closed as interrupted.
    ``attach(daemon)``, if given, adds observers before serving and returns
    one with a ``path`` (reported). Returns 0."""
    from recorder.daemon.client import ADDRESS_FILE, DEFAULT_PORT
    from recorder.daemon.daemon import TeachingDaemon, WorldBuildError
    from recorder.daemon.server import ControlServer, loopback_host

    host = loopback_host(settings.host)
    world, session = world_and_session(settings)
    out = Path(settings.directory)
    try:
        daemon = TeachingDaemon(out, world, session=session, pace=settings.pace)
    except WorldBuildError as error:
        if settings.session_file is None:
            raise
        from recorder.teacher.session_config import goal_error, load_session

        raise goal_error(load_session(settings.session_file, small=settings.small), world.goal_xy, error) from None
    for result in daemon.recovered:
        report(f"recovered {result.path} ({result.messages} messages, stopped at: {result.stopped_at})")
    try:
        if attach is not None:
            live = attach(daemon)
            report(f"live recording {live.path}")
        if settings.socket_path is not None:
            server = ControlServer(daemon.handle, socket_path=settings.socket_path,
                                   idle_timeout=settings.idle_timeout)
            address = {"socket": str(Path(settings.socket_path).resolve())}
        else:
            server = ControlServer(daemon.handle, host=host,
                                   port=DEFAULT_PORT if settings.port is None else settings.port,
                                   idle_timeout=settings.idle_timeout)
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
    report(f"{world.skill} at goal {list(world.goal_xy)}, serving {address}, pace {settings.pace}; "
           f"recording into {out / 'demos'}")
    server.start_thread()
    try:
        while not daemon.stop_requested.wait(0.2):
            pass
    except KeyboardInterrupt:
        report("stopping (an open demonstration is closed as interrupted)")
    finally:
        server.replied_shutdown.wait(2.0 if daemon.stop_requested.is_set() else 0.0)
        daemon.close("signal")
        server.close()
        try:
            address_file.unlink()
        except OSError:
            pass
    return 0
