"""``klfd teach`` as a function: a scripted teaching session end to end
(``recorder.teacher.teach_session``), printing one line per demonstration
and the real-time factor."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from workstation.config_options import option

TEACHING_RECORDING = "viewer_blueprints.teaching_recording:attach_teaching_recording"
"""The live ``teach.rrd`` observer a daemon process attaches (``--subprocess``)."""


@dataclass(frozen=True)
class TeachConfig:
    """One teaching session: the session file, the directory it fills and how."""

    session: Path = option(help="session file (sessions/*.toml)", positional=True, metavar="SESSION.toml")
    out: Path = option(help="session directory (created if missing)", metavar="DIR")
    small: bool = option(False, help="apply the session's [small] overrides (fast)")
    beans: int | None = option(None, metavar="N", help="beans in the bowl instead of the session's n_beans (scooping)")
    subprocess: bool = option(False, help="run the daemon as a process of its own (default: a server thread)")
    no_rrd: bool = option(False, help="do not write the live DIR/teach.rrd")
    quiet: bool = option(False, help="no progress bar")
    append: bool = option(False, help="add to a DIR that already holds a session, if it was taught with the "
                                      "same settings")


def teach_main(config: TeachConfig) -> int:
    """Teach ``config``'s session; returns the exit code (0)."""
    from recorder.teacher.session_config import load_session
    from recorder.teacher.teach_session import teach_session

    session = load_session(config.session, small=config.small)
    if config.beans is not None:
        from dataclasses import replace

        if config.beans < 0:
            raise ValueError(f"--beans: expected a count >= 0, got {config.beans}")
        session = replace(session, n_beans=config.beans)
    attach = None
    if not config.no_rrd and not config.subprocess:
        from viewer_blueprints.teaching_recording import attach_teaching_recording

        attach = attach_teaching_recording
    summary = teach_session(session, config.out, daemon_process=config.subprocess, small=config.small,
                            progress=not config.quiet, attach=attach,
                            process_attach=None if config.no_rrd else TEACHING_RECORDING, append=config.append)
    for demo in summary.demos:
        print(f"demo {demo['index']:3d}  {demo['demo_type']:10s}  location {demo['location']}  "
              f"goal ({demo['goal_xy'][0]:.3f}, {demo['goal_xy'][1]:.3f})  {demo['status']:9s}  "
              f"{demo['samples']:6d} samples  {demo['keyframes']:2d} keyframes  "
              f"spoon {demo['grams_in_spoon']:5.1f} g  cup {demo['grams_in_cup']:5.1f} g")
    print(f"klfd teach: {len(summary.demos)} demonstrations, {summary.simulated_seconds:.1f} s simulated in "
          f"{summary.wall_seconds:.1f} s ({summary.real_time_factor:.1f}x real time) -> {config.out}", file=sys.stderr)
    return 0
