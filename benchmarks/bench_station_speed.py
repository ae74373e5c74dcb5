"""Can the teaching station keep up with the wall clock with the full bowl?

    python benchmarks/bench_station_speed.py            # 4 simulated seconds per case
    python benchmarks/bench_station_speed.py --seconds 10

The scoop scene with 450 beans, a trajectory demonstration recorded while
the hand follows a slow circle, streamed as the station's hand driver does
(``hand`` requests of 1/30 s through ``TeachingDaemon.handle``), at fast
pace so the measurement is the cost, not the pacing. Cases, in one run:
the daemon recording only; with the station's observers (the live teaching
recording, without a viewer process, and the in-memory demonstrations).

Printed: simulated seconds per CPU second of the stepping thread
(``time.thread_time``, load-independent: above 1 the scene keeps up on one
free core) and per wall second (what this machine gave now), and the
ratio of each case's CPU cost to the recording-only case.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]


def run_case(seconds: float, observers: str) -> tuple[float, float]:
    from recorder.daemon.daemon import TeachingDaemon
    from recorder.daemon.protocol import parse_request
    from recorder.teacher.session_config import load_session
    from viewer_blueprints.teaching_recording import attach_teaching_recording
    from workstation.station.live_demonstrations import LiveDemonstrations

    config = load_session(REPOSITORY / "sessions/scoop.toml")
    with tempfile.TemporaryDirectory() as out:
        daemon = TeachingDaemon(out, config.world_config(), session=config.to_dict(), pace="fast")
        try:
            if observers != "none":
                attach_teaching_recording(daemon)
                demos = LiveDemonstrations(lambda live: None, lambda: daemon.world.object_frame)
                daemon.observers.append(demos)
            daemon.handle(parse_request('{"cmd": "start", "type": "trajectory"}'))
            start = daemon.world.state(count_beans=False).tool_pose_base.tolist()
            chunk = 1.0 / 30.0
            cpu, wall = time.thread_time(), time.perf_counter()
            for k in range(int(round(seconds / chunk))):
                a = 2 * math.pi * k * chunk / 4.0
                pose = [start[0] + 0.05 * math.cos(a) - 0.05, start[1] + 0.05 * math.sin(a), start[2], *start[3:]]
                reply = daemon.handle(parse_request(json.dumps({"cmd": "hand", "waypoints": [[chunk, *pose]]})))
                assert reply["ok"], reply
            cpu, wall = time.thread_time() - cpu, time.perf_counter() - wall
            daemon.handle(parse_request('{"cmd": "end"}'))
        finally:
            daemon.close()
    return seconds / cpu, seconds / wall


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per case")
    args = parser.parse_args(argv)
    rows = [(name, *run_case(args.seconds, name)) for name in ("none", "station")]
    print(f"scoop, 450 beans, {args.seconds:g} simulated s per case")
    print(f"{'observers':<18} {'sim s / CPU s':>14} {'sim s / wall s':>15} {'CPU cost vs none':>17}")
    for name, per_cpu, per_wall in rows:
        print(f"{name:<18} {per_cpu:14.2f} {per_wall:15.2f} {rows[0][1] / per_cpu:17.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
