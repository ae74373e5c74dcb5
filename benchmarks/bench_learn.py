"""Learning an SPD from 6 trajectory demonstrations, conversion included, on one core:
the default learner ("aligned") beside the paper's chain, measured in the same run.

    python benchmarks/bench_learn.py            # default repetitions
    python benchmarks/bench_learn.py --quick    # fewer repetitions

Data: 6 seeded robot-like trajectory demonstrations of 2400 samples × 7
dimensions (10 s at 240 Hz): tool position in metres through five via
points of a scooping motion (rest to rest, minimum-jerk between via points,
varied per demo in place and timing) and a unit x-y-z-w quaternion turning
with it, plus sensor noise (0.5 mm, 0.001 per quaternion component). One
demo writes its quaternions with the other sign from the middle on.

Configuration: the robot presets (``workstation.presets.ROBOT``, the aligned
learner with threshold 1.25 mm, and ``ROBOT_PAPER``, the paper's chain with
5 mm): weights 1 for position and 0.1 for the quaternion components, 2 Hz
cut-off, quaternion at column 3.

Timed: ``klfd.learn_stages`` (preprocess → conversion → alignment →
clustering → statistics) under ``threadpoolctl.threadpool_limits(1)``, after
one warm-up call (which compiles the DTW kernel; its time is printed as
"first call"). Stages are timed in CPU time of the thread
(``time.thread_time``), which on this shared 2-core machine does not count
the time other processes hold the core; wall-clock medians and best times
are printed beside it. The target is a median under 50 ms for the default
learner; the script exits 1 when its CPU median is over it. The ratio
default / paper is printed (load-independent). A second table times the
paper chain's conversion alone at 1×, 4×
and 16× the samples of the same motion, to show it grows about linearly.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation
from threadpoolctl import threadpool_limits

from klfd.conversion import demonstration_to_keyframes
from klfd.demonstration import Demonstration
from klfd.learning import learn_stages
from klfd.preprocessing import prepare_demonstrations
from workstation.presets import ROBOT, ROBOT_PAPER

SEED = 0
RATE_HZ = 240.0
SECONDS = 10.0
N_DEMOS = 6
TARGET_SECONDS = 0.050
CONFIG = ROBOT_PAPER
LEARNERS = {"aligned": ROBOT, "paper": ROBOT_PAPER}

# via points of a scoop in the bowl frame: above, dip in, drag, lift, above the side (m)
VIA_POSITIONS = np.array([[0.0, -0.15, 0.20], [0.0, -0.06, 0.05], [0.0, 0.05, 0.03], [0.0, 0.10, 0.12],
                          [0.05, 0.0, 0.25]])
# tool rotation vectors at the via points (rad): tilt in, level, tilt up
VIA_ROTATIONS = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.1], [0.2, 0.0, 0.2], [-0.5, 0.0, 0.1], [-0.2, 0.1, 0.0]])


def _minimum_jerk_through(via: np.ndarray, via_times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Rest-to-rest minimum-jerk pieces through via points, sampled at t."""
    piece = np.clip(np.searchsorted(via_times, t, side="right") - 1, 0, len(via) - 2)
    s = (t - via_times[piece]) / (via_times[piece + 1] - via_times[piece])
    fraction = 10 * s**3 - 15 * s**4 + 6 * s**5
    return via[piece] + fraction[:, None] * (via[piece + 1] - via[piece])


def robot_demonstration(rng: np.random.Generator, samples: int = int(SECONDS * RATE_HZ),
                        rate_hz: float = RATE_HZ) -> Demonstration:
    """One demo, state [px, py, pz, qx, qy, qz, qw] (n, 7)."""
    t = np.arange(samples) / rate_hz
    gaps = rng.uniform(0.7, 1.3, len(VIA_POSITIONS) - 1)
    via_times = np.concatenate(([0.0], np.cumsum(gaps) / gaps.sum() * t[-1]))
    positions = VIA_POSITIONS + rng.normal(scale=0.01, size=VIA_POSITIONS.shape)
    rotations = VIA_ROTATIONS + rng.normal(scale=0.05, size=VIA_ROTATIONS.shape)
    p = _minimum_jerk_through(positions, via_times, t)
    q = Rotation.from_rotvec(_minimum_jerk_through(rotations, via_times, t)).as_quat()
    x = np.column_stack([p, q])
    x[:, :3] += rng.normal(scale=5e-4, size=(samples, 3))
    x[:, 3:] += rng.normal(scale=1e-3, size=(samples, 4))
    return Demonstration(t, x)


def demonstrations(seed: int = SEED) -> list[Demonstration]:
    rng = np.random.default_rng(seed)
    demos = [robot_demonstration(rng) for _ in range(N_DEMOS)]
    flipped = demos[2].x.copy()
    flipped[flipped.shape[0] // 2 :, 3:] *= -1.0
    demos[2] = Demonstration(demos[2].t, flipped)
    return demos


def time_learning(demos, repetitions: int, config=CONFIG):
    """First-call wall seconds; per repetition wall and CPU seconds, and per-stage CPU seconds."""
    start = time.perf_counter()
    stages = learn_stages(demos, config)
    first_call = time.perf_counter() - start
    wall, cpu, per_stage = [], [], {name: [] for name in stages.timings}
    for _ in range(repetitions):
        start_wall, start_cpu = time.perf_counter(), time.thread_time()
        stages = learn_stages(demos, config, clock=time.thread_time)
        cpu.append(time.thread_time() - start_cpu)
        wall.append(time.perf_counter() - start_wall)
        for name, seconds in stages.timings.items():
            per_stage[name].append(seconds)
    medians = {name: float(np.median(values)) for name, values in per_stage.items()}
    return first_call, np.array(wall), np.array(cpu), medians, stages


def time_conversion_scaling(repetitions: int):
    rows = []
    for factor in (1, 4, 16):
        rng = np.random.default_rng(SEED)
        samples = int(SECONDS * RATE_HZ) * factor
        demo = prepare_demonstrations([robot_demonstration(rng, samples, RATE_HZ * factor)], CONFIG.cutoff_hz,
                                      CONFIG.quaternion_start)[0]
        seconds = []
        for _ in range(repetitions):
            start = time.thread_time()
            sequence, _ = demonstration_to_keyframes(demo, CONFIG.threshold, CONFIG.weight_vector(demo.n_dims),
                                                     CONFIG.cutoff_hz, CONFIG.quaternion_start)
            seconds.append(time.thread_time() - start)
        rows.append((samples, sequence.n_keyframes, float(np.median(seconds))))
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args(argv)
    repetitions = 5 if args.quick else 30
    demos = demonstrations()
    with threadpool_limits(1):
        measured = {name: time_learning(demos, repetitions, config) for name, config in LEARNERS.items()}
        scaling = time_conversion_scaling(3 if args.quick else 10)

    medians = {}
    for name, (first_call, wall, cpu, stages_seconds, stages) in measured.items():
        medians[name] = float(np.median(cpu))
        print(f"learn_stages, learner {name}: {N_DEMOS} trajectory demos × {demos[0].n_samples} samples × "
              f"{demos[0].n_dims} dims, one thread")
        print(f"  keyframes per demo: {[s.n_keyframes for s in stages.keyframe_sequences]}, clusters: "
              f"{stages.spd.n_clusters}")
        print(f"  {'stage':<12} {'CPU ms':>8}   (medians of {repetitions})")
        for stage, seconds in stages_seconds.items():
            print(f"  {stage:<12} {seconds * 1e3:>8.2f}")
        print(f"  {'total':<12} {medians[name] * 1e3:>8.2f}")
        print(
            f"  wall clock: median {np.median(wall) * 1e3:.2f} ms, best {wall.min() * 1e3:.2f} ms;"
            f" first call {first_call * 1e3:.0f} ms (compiles the DTW kernel)"
        )
    median = medians["aligned"]
    print(f"default (aligned) {median * 1e3:.2f} ms, paper {medians['paper'] * 1e3:.2f} ms: "
          f"ratio default / paper {median / medians['paper']:.2f}; target default < {TARGET_SECONDS * 1e3:.0f} ms")
    print("conversion alone, same motion sampled finer:")
    print(f"  {'samples':>8} {'keyframes':>10} {'CPU ms':>10} {'ms per 1000 samples':>20}")
    for samples, keyframes, seconds in scaling:
        print(f"  {samples:>8} {keyframes:>10} {seconds * 1e3:>10.2f} {seconds * 1e6 / samples:>20.3f}")
    if median >= TARGET_SECONDS:
        print(f"FAIL: median {median * 1e3:.1f} ms is not under {TARGET_SECONDS * 1e3:.0f} ms")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
