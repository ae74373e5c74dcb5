"""Playing the current skill on the station's arm: the evaluation's replay
(``evaluation.trials.plan_replay``: IK, approach, brake and hold;
``evaluation.tracking_controller``: computed torque) on the daemon's own
world, at real-time pace, so the person sees it in the view.

The daemon lends the world for it (``TeachingDaemon.exclusive_motion``: not
while a demonstration is recorded, joint friction off, observers see every
step, nothing is written to a demonstration file). Grams moved: for scoop,
the grams in the spoon at the end less those at the start; for pour, the
grams in the cup likewise; for place, the block's distance from the goal.
A scoop that moved no bean says which of two things happened: the tool
never came down to the beans (its lowest point above the highest bean), or
it went among them and lifted none; either way the replay itself ran to its
end (a replay that fails reports its error instead).
"""

from __future__ import annotations

import time

import numpy as np


def replay_skill(daemon, spd, should_stop=lambda: False) -> dict:
    """Replay ``spd`` (``klfd.SPD``, object frame) on ``daemon``'s arm;
    returns what the page shows (grams or placement error, tracking error,
    seconds). Raises ``recorder.daemon.state_machine.CommandRejected`` when the
    world is busy, ValueError when the skill cannot be reached here."""
    from evaluation.tracking_controller import ComputedTorque, execute
    from evaluation.trials import TrialSettings, UnreachableReplay, plan_replay

    settings = TrialSettings()
    trajectory = spd.reproduce()
    with daemon.exclusive_motion("replay") as step:
        world = daemon.world
        before = world.state()
        beans_before = np.asarray(world.bean_positions(), dtype=float).reshape(-1, 3)
        try:
            replay = plan_replay(world, np.asarray(trajectory.t), np.asarray(trajectory.x), settings)
        except UnreachableReplay as error:
            raise ValueError(f"replay: the skill is out of reach here ({error})") from None
        plan, t_ik, x_ik, joints = replay.plan, replay.t_ik, replay.x_ik, replay.joint_indices
        controller = ComputedTorque(world.client, world.arm, joints, settings.kp, settings.kd)
        release_step = None
        if world.config.skill == "place":
            release_step = plan.skill_start + int(round(t_ik[int(np.argmin(x_ik[:, 2]))] / world.time_step))
        wall0 = time.perf_counter()

        def paced_step(torque) -> None:
            if should_stop():
                raise InterruptedError("replay stopped")
            step(torque)
            ahead = world.time - before.t - (time.perf_counter() - wall0)
            if ahead > 0:
                time.sleep(ahead)

        def on_step(k: int) -> None:
            if k == release_step:
                world.release_block()

        log = execute(plan, controller, paced_step, world.tool_link, on_step=on_step)
        after = world.state()
    wall = time.perf_counter() - wall0
    result = {"skill": world.config.skill, "seconds": float(after.t - before.t), "wall_seconds": wall,
              "tracking_error_mm": 1000.0 * log.tracking_error_mean_m}
    if world.config.skill == "scoop":
        result["grams"] = float(after.grams_in_spoon - before.grams_in_spoon)
        result["what"] = "grams scooped into the spoon"
        lowest_m = float(np.min(log.observed_tool[:, 2])) if len(log.observed_tool) else None
        result["why"] = scoop_outcome(result["grams"], lowest_m, beans_before)
    elif world.config.skill == "pour":
        result["grams"] = float(after.grams_in_cup - before.grams_in_cup)
        result["what"] = "grams poured into the cup"
    else:
        goal = np.asarray(world.object_frame[0])[:2]
        result["placement_error_mm"] = 1000.0 * float(np.linalg.norm(np.asarray(after.block_position)[:2] - goal))
        result["what"] = "block placed from the goal"
    return result


def scoop_outcome(grams: float, lowest_m: float | None, beans) -> str:
    """Why a scoop moved ``grams``: ``lowest_m`` the tool's lowest height
    during the replay (m, base frame), ``beans`` (n, 3) the bean centres
    before it (m). Empty when beans were scooped."""
    if grams > 0:
        return ""
    if len(beans) == 0:
        return "the replay ran to its end; there are no beans in the bowl"
    top = float(np.max(beans[:, 2]))
    if lowest_m is None:
        return "the replay ran to its end; the tool's height was not observed"
    if lowest_m > top:
        return (f"the replay ran to its end, but no bean was reached: the tool's lowest point stayed "
                f"{1000 * (lowest_m - top):.0f} mm above the highest bean")
    return (f"the replay ran to its end and the tool went {1000 * (top - lowest_m):.0f} mm below the highest bean, "
            "but no bean stayed in the spoon")
