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

``scoop_pour`` (two objects): the station replays the task-parameterised SPD
reproduced for the objects where they stand (``replay_path`` with the
joints of the nearest demonstration as the branch's reference, as
``klfd evaluate`` does); the grams that end in the cup, less those before,
and the grams scooped (the most the spoon held on the way, sampled at the
trial's ``observe_hz``, as ``evaluation.trials`` measures it); no gram in
the cup says why (:func:`scoop_pour_outcome`).
"""

from __future__ import annotations

import time

import numpy as np


def replay_skill(daemon, spd, should_stop=lambda: False) -> dict:
    """Replay ``spd`` (``klfd.SPD``, object frame) on ``daemon``'s arm;
    returns what the page shows (grams or placement error, tracking error,
    seconds). Raises ``recorder.daemon.state_machine.CommandRejected`` when the
    world is busy, ValueError when the skill cannot be reached here."""
    trajectory = spd.reproduce()
    return replay_path(daemon, np.asarray(trajectory.t), np.asarray(trajectory.x), should_stop=should_stop)


def replay_path(daemon, t, x, q_reference=None, should_stop=lambda: False) -> dict:
    """Replay the tool poses ``x`` (n, 7) in the goal object's frame at times
    ``t`` (n,) s on ``daemon``'s arm (``evaluation.trials.plan_replay``;
    ``q_reference`` (n, 7) rad: joints of the branch to fall back on);
    returns what :func:`replay_skill` returns."""
    from evaluation.tracking_controller import ComputedTorque, execute
    from evaluation.trials import TrialSettings, UnreachableReplay, plan_replay

    settings = TrialSettings()
    spoon_grams: list[float] = []
    with daemon.exclusive_motion("replay") as step:
        world = daemon.world
        before = world.state()
        beans_before = np.asarray(world.bean_positions(), dtype=float).reshape(-1, 3)
        try:
            replay = plan_replay(world, np.asarray(t), np.asarray(x), settings, q_reference=q_reference)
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

        observe, observe_every = None, 10
        if world.config.skill == "scoop_pour":
            observe_every = max(1, int(round(1.0 / (settings.observe_hz * world.time_step))))

            def observe() -> None:
                spoon_grams.append(float(world.state().grams_in_spoon))

        log = execute(plan, controller, paced_step, world.tool_link, on_step=on_step, observe=observe,
                      observe_every=observe_every)
        after = world.state()
    wall = time.perf_counter() - wall0
    result = {"skill": world.config.skill, "seconds": float(after.t - before.t), "wall_seconds": wall,
              "tracking_error_mm": 1000.0 * log.tracking_error_mean_m}
    lowest_m = float(np.min(log.observed_tool[:, 2])) if len(log.observed_tool) else None
    if world.config.skill == "scoop":
        result["grams"] = float(after.grams_in_spoon - before.grams_in_spoon)
        result["what"] = "grams scooped into the spoon"
        result["why"] = scoop_outcome(result["grams"], lowest_m, beans_before)
    elif world.config.skill == "pour":
        result["grams"] = float(after.grams_in_cup - before.grams_in_cup)
        result["what"] = "grams poured into the cup"
    elif world.config.skill == "scoop_pour":
        result["grams"] = float(after.grams_in_cup - before.grams_in_cup)
        result["grams_scooped"] = max(spoon_grams, default=0.0) - float(before.grams_in_spoon)
        result["what"] = f"grams in the cup ({result['grams_scooped']:.1f} g scooped)"
        result["why"] = scoop_pour_outcome(result["grams"], result["grams_scooped"],
                                           float(after.grams_in_spoon), lowest_m, beans_before)
    else:
        goal = np.asarray(world.object_frame[0])[:2]
        result["placement_error_mm"] = 1000.0 * float(np.linalg.norm(np.asarray(after.block_position)[:2] - goal))
        result["what"] = "block placed from the goal"
    return result


def scoop_pour_outcome(grams_in_cup: float, grams_scooped: float, grams_left_in_spoon: float,
                       lowest_m: float | None, beans) -> str:
    """Why a scoop and pour put ``grams_in_cup`` (g) in the cup: empty when
    it put some there; else whether the scoop took none
    (:func:`scoop_outcome`: the tool's ``lowest_m`` (m, base frame) against
    the beans (n, 3) before it), or the spoon held ``grams_scooped`` and
    still held ``grams_left_in_spoon`` at the end (not tipped over the cup),
    or lost them on the way or beside the cup."""
    if grams_in_cup > 0:
        return ""
    if grams_scooped <= 0:
        return "nothing was scooped, so nothing could be poured; " + scoop_outcome(0.0, lowest_m, beans)
    if grams_left_in_spoon > 0:
        return (f"the spoon scooped {grams_scooped:.1f} g and still held {grams_left_in_spoon:.1f} g at the end: "
                "it did not pour them over the cup")
    return f"the spoon scooped {grams_scooped:.1f} g, but none landed in the cup (spilled on the way or beside it)"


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
