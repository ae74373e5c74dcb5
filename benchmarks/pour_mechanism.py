"""Why a replayed pour moves the grams it does, one trial per method: where
the spoon is and how fast it turns when the beans leave, how well the arm
follows its plan, and how close each joint comes to its stop. Not a test.

    python benchmarks/pour_mechanism.py runs/quick/pour  # demos (one replay each), klfd, klfd_paper, gmm_gmr
    python benchmarks/pour_mechanism.py runs/quick/pour --methods gmm_gmr --figure pour.png

Each trial is ``evaluation.session_plan.plan_session``'s trial 0 (the same
world, seed, IK plan and controller as ``klfd evaluate``), executed with a
step hook that records the joints and the tool pose at every physics step.
Printed per trial: grams in the cup; the spoon's tilt (angle of its z axis
from the cup frame's, deg), tilt rate (deg/s) and position in the cup's
frame (mm) when half the beans that leave have left; the largest tracking
error (mm); and, per joint, the smallest distance (deg) to its URDF stop,
planned and executed (negative planned, about zero executed: the plan
went past a stop the arm is held at, ``docs/simulation.md``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import pybullet  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from evaluation.session_plan import plan_session  # noqa: E402
from evaluation.tracking_controller import ComputedTorque, execute  # noqa: E402
from evaluation.trials import UnreachableReplay, plan_replay  # noqa: E402
from recorder.world.world import TeachingWorld, WorldConfig  # noqa: E402

COUNT_HZ = 30.0
"""Rate of the bean counts (as ``evaluation.trials``'s observations)."""


def tilt_deg(quaternions: np.ndarray) -> np.ndarray:
    """Angle (deg) of each tool z axis from the frame's z axis, (n,) for (n, 4) x-y-z-w."""
    return np.degrees(np.arccos(np.clip(Rotation.from_quat(quaternions).as_matrix()[:, 2, 2], -1.0, 1.0)))


def traced_trial(spec) -> dict:
    """Run one pour trial; per physics step: joints (m, 7) rad, tool pose in the
    cup's frame (m, 7), the planned joints; bean counts at ``COUNT_HZ``."""
    from recorder.world.poses import compose, inverse

    settings = spec.settings
    world = TeachingWorld(WorldConfig(skill=spec.skill, goal_xy=tuple(spec.goal_xy), n_beans=spec.n_beans,
                                      seed=spec.seed, mode="replay", **spec.world_options))
    try:
        try:
            replay = plan_replay(world, spec.t, spec.x, settings, q_reference=spec.q_reference)
        except UnreachableReplay as error:
            raise SystemExit(f"{spec.source}: {error}") from None
        plan, joints = replay.plan, replay.joint_indices
        controller = ComputedTorque(world.client, world.arm, joints, settings.kp, settings.kd)
        limits = np.array([pybullet.getJointInfo(world.arm, j, physicsClientId=world.client)[8:10] for j in joints])
        to_object = inverse(world.object_frame)
        every = max(1, int(round(1.0 / (COUNT_HZ * world.time_step))))
        q, tool, base_tool, counts = [], [], [], []

        def step(torque):
            k = len(q)
            world.step(joint_torque=torque)
            q.append(controller.joint_state()[0])
            link = pybullet.getLinkState(world.arm, world.tool_link, computeForwardKinematics=True,
                                         physicsClientId=world.client)
            position, quaternion = compose(to_object, (np.asarray(link[4]), np.asarray(link[5])))
            tool.append(np.concatenate([position, quaternion]))
            base_tool.append(link[4])
            if k % every == 0:
                state = world.state()
                counts.append((plan.t[k], state.grams_in_spoon, state.grams_in_cup))

        execute(plan, controller, step, world.tool_link)
        final = world.state()
        return dict(t=plan.t - plan.t[plan.skill_start], q=np.array(q), plan_q=plan.q, tool=np.array(tool),
                    error=np.linalg.norm(np.array(base_tool) - plan.tool_position, axis=1), limits=limits,
                    counts=np.array(counts) - [plan.t[plan.skill_start], 0.0, 0.0], grams=float(final.grams_in_cup))
    finally:
        world.close()


def summary(trace: dict) -> dict:
    """The printed figures of one traced trial (module docstring)."""
    t, counts = trace["t"], trace["counts"]
    tilt = tilt_deg(trace["tool"][:, 3:])
    rate = np.gradient(tilt, t)
    left = counts[0, 1] - counts[:, 1]
    half = counts[int(np.argmax(left >= 0.5 * left[-1])), 0]
    k = int(np.searchsorted(t, half))
    lower, upper = trace["limits"][:, 0], trace["limits"][:, 1]
    margin = lambda q: np.degrees(np.minimum(upper - q, q - lower)).min(axis=0)  # noqa: E731
    return dict(grams=trace["grams"], half_s=float(half), tilt=float(tilt[k]),
                rate=float(np.median(rate[max(0, k - 12):k + 12])),
                position_mm=1000.0 * trace["tool"][k, :3], error_max_mm=1000.0 * float(np.nanmax(trace["error"])),
                planned_margin=margin(trace["plan_q"]), executed_margin=margin(trace["q"]))


def figure(traces: list[tuple[str, dict]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
    for (label, trace), colour in zip(traces, plt.rcParams["axes.prop_cycle"].by_key()["color"] * 4):
        t, counts = trace["t"], trace["counts"]
        worst = int(np.argmin(trace["planned_margin_per_step"].min(axis=0)))
        axes[0].plot(t, tilt_deg(trace["tool"][:, 3:]), color=colour,
                     label=f"{label}: {trace['grams']:.1f} g in the cup")
        axes[1].plot(counts[:, 0], counts[:, 1], color=colour)
        axes[1].plot(counts[:, 0], counts[:, 2], color=colour, ls="--")
        axes[2].plot(t, 1000.0 * trace["error"], color=colour)
        axes[3].plot(t, trace["planned_margin_per_step"][:, worst], color=colour, ls=":")
        axes[3].plot(t, trace["executed_margin_per_step"][:, worst], color=colour, label=f"joint {worst + 1}")
    axes[0].set_ylabel("spoon tilt (deg)")
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel("grams: spoon (solid), cup (dashed)")
    axes[2].set_ylabel("tracking error (mm)")
    axes[3].set_ylabel("closest joint to its stop (deg)\nplanned dotted, executed solid")
    axes[3].axhline(0.0, color="k", lw=0.8)
    axes[3].set_ylim(-6, 40)
    axes[3].legend(fontsize=8)
    axes[3].set_xlabel("seconds from the skill's start")
    for axis in axes:
        axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.split("\n")[0])
    parser.add_argument("session", type=Path, help="a learned pour session directory")
    parser.add_argument("--methods", default="demos,klfd,klfd_paper,gmm_gmr")
    parser.add_argument("--figure", type=Path, help="write the traces as a PNG figure")
    args = parser.parse_args()
    plan = plan_session(args.session, args.methods.split(","), trials=1, replays=1)
    if plan.skill != "pour":
        raise SystemExit(f"{args.session}: a pour session is expected, got {plan.skill}")
    traces = []
    print("method      source            g in cup  half out at  tilt  deg/s  spoon x,y,z mm (cup frame)  "
          "track max mm  closest to a stop, deg: planned / executed (joint)")
    for spec in plan.specs:
        trace = traced_trial(spec)
        lower, upper = trace["limits"][:, 0], trace["limits"][:, 1]
        trace["planned_margin_per_step"] = np.degrees(np.minimum(upper - trace["plan_q"], trace["plan_q"] - lower))
        trace["executed_margin_per_step"] = np.degrees(np.minimum(upper - trace["q"], trace["q"] - lower))
        row = summary(trace)
        joint = int(np.argmin(row["planned_margin"]))
        x, y, z = row["position_mm"]
        print(f"{spec.method:11s} {Path(spec.source).name:17s} {row['grams']:8.1f}  {row['half_s']:9.2f} s  "
              f"{row['tilt']:4.0f}  {row['rate']:5.0f}  {x:6.1f} {y:6.1f} {z:6.1f}"
              f"            {row['error_max_mm']:6.1f}        {row['planned_margin'][joint]:5.1f} / "
              f"{row['executed_margin'][joint]:4.1f} (joint {joint + 1})", flush=True)
        traces.append((f"{spec.method} {Path(spec.source).name}", trace))
    if args.figure:
        figure(traces, args.figure)
        print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
