"""Time to log a six-demonstration session to learn.rrd, and the same state
series logged row by row for comparison.

    python benchmarks/bench_learning_log.py [--samples 2400]

Six scoop-like 7-D trajectory demonstrations (10 s at 240 Hz by default)
are learned once (SPD and GMM+GMR, not timed), then logged with
``viewer_blueprints.learning_recording.log_learning``: the first call in the
process (including pyarrow's one-off lazy imports) and three more. The
row-by-row comparison logs only the demonstrations' state series (7
dimensions × 6 demos) with one ``rec.log`` per sample.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
os.environ.setdefault("RERUN_DISABLE_ANALYTICS", "1")


def main() -> None:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=2400, help="samples per demonstration (240 Hz)")
    args = parser.parse_args()

    import rerun as rr
    from threadpoolctl import threadpool_limits

    import klfd
    from tests.viewer_blueprints.test_learning_recording import ROBOT_CONFIG, robot_demo
    from viewer_blueprints.learning_recording import log_learning
    from viewer_blueprints.recording_files import new_recording

    with threadpool_limits(1):
        demos = [robot_demo(seed, n=args.samples, duration=args.samples / 240) for seed in range(6)]
        stages = klfd.learn_stages(demos, ROBOT_CONFIG)
        gmm = klfd.GMMGMR(n_components=10, quaternion_start=3).fit(stages.demonstrations)

    with tempfile.TemporaryDirectory() as directory:
        times, sizes = [], []
        for run in range(4):
            path = Path(directory) / f"learn{run}.rrd"
            rec = new_recording("learn")
            rec.save(str(path))
            info = log_learning(rec, stages, gmm)
            rec.flush()
            rec.disconnect()
            times.append(info["seconds"])
            sizes.append(path.stat().st_size)
        print(f"log_learning, 6 demos x {args.samples} samples: first call {times[0]:.3f} s, "
              f"then {', '.join(f'{t:.3f}' for t in times[1:])} s; file {sizes[-1] / 2**20:.1f} MiB")

        rec = new_recording("learn")
        rec.save(str(Path(directory) / "rows.rrd"))
        clock = time.perf_counter()
        for i, demo in enumerate(stages.demonstrations):
            for k in range(demo.n_samples):
                rec.set_time("time", duration=float(demo.t[k] - demo.t[0]))
                for d in range(demo.n_dims):
                    rec.log(f"/learn/state/x{d}/demo_{i}", rr.Scalars(float(demo.x[k, d])))
        rec.flush()
        rows = time.perf_counter() - clock
        rec.disconnect()
        n_rows = sum(d.n_samples * d.n_dims for d in stages.demonstrations)
        print(f"row by row, state series only ({n_rows} rows): {rows:.2f} s ({rows / n_rows * 1e6:.0f} µs a row)")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
