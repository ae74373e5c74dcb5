"""A taught and learned ``scoop_pour`` session: the demonstrations' grams and
where the task-parameterised SPD scoops and pours for new (bowl, cup) pairs.

    klfd teach sessions/scoop_pour.toml --small --out DIR && klfd learn DIR
    python benchmarks/scoop_pour_placements.py DIR

Prints, per demonstration, the grams scooped (in the spoon when the pour's
segment opens) and in the cup at the end
(``RecordedDemonstration.scoop_pour_grams``); then, for each new pair, the
distance (mm) of the reproduction's scoop bottom (its lowest point in the
first half, in the new bowl's frame) and pour (its most tilted pose in the
second half, in the new cup's frame) from the demonstrations' mean of the
same points in their own frames, and which frame each cluster followed.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.spatial.transform import Rotation

NEW_PAIRS = (((0.755, -0.13, -11.0), (0.68, 0.19, 18.0)), ((0.75, -0.14, -4.0), (0.69, 0.12, 8.0)),
             ((0.77, -0.10, -16.0), (0.67, 0.24, 22.0)))
"""(bowl, cup) placements [x m, y m, yaw deg] none of the sessions teaches
(the first is ``sessions/scoop_pour.toml``'s evaluation placement)."""


def _frame(x: float, y: float, yaw_deg: float):
    from recorder.world.poses import yaw_quaternion

    return np.array([x, y, 0.0]), yaw_quaternion(math.radians(yaw_deg))


def landmarks(x: np.ndarray, bowl, cup) -> tuple[np.ndarray, np.ndarray]:
    """(scoop bottom (3,) in ``bowl``'s frame, pour (3,) in ``cup``'s frame)
    of tool poses (n, 7) in the base frame (m)."""
    from recorder.world.poses import compose, inverse

    half = len(x) // 2
    bottom = int(np.argmin(x[:half, 2]))
    pour = half + int(np.argmin(Rotation.from_quat(x[half:, 3:]).apply([0.0, 0.0, 1.0])[:, 2]))
    return (compose(inverse(bowl), (x[bottom, :3], x[bottom, 3:]))[0],
            compose(inverse(cup), (x[pour, :3], x[pour, 3:]))[0])


def main() -> None:
    from klfd.task_spd import TaskParameterisedSPD
    from recorder.files.session_reader import read_session
    from recorder.world.poses import compose

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("directory", help="a learned scoop_pour session directory")
    args = parser.parse_args()
    recorded = read_session(args.directory)
    grams = np.array([demo.scoop_pour_grams() for demo in recorded])
    for demo, (scooped, in_cup) in zip(recorded, grams):
        print(f"{demo.path.name}: scooped {scooped:5.1f} g, in the cup {in_cup:5.1f} g")
    print(f"mean: scooped {grams[:, 0].mean():.1f} g, in the cup {grams[:, 1].mean():.1f} g")

    taught = []
    for demo in recorded:
        position, quaternion = compose(demo.object_frame, (demo.demonstration.x[:, :3], demo.demonstration.x[:, 3:]))
        taught.append(landmarks(np.hstack([position, quaternion]), demo.object_frames["bowl"],
                                demo.object_frames["cup"]))
    scoop_taught, pour_taught = (np.mean([pair[k] for pair in taught], axis=0) for k in (0, 1))
    model = TaskParameterisedSPD.load(f"{args.directory}/model/klfd.task_spd.json")
    identity = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    for bowl_pose, cup_pose in NEW_PAIRS:
        bowl, cup = _frame(*bowl_pose), _frame(*cup_pose)
        reproduction = model.reproduce({"base": identity, "bowl": bowl, "cup": cup})
        scoop, pour = landmarks(reproduction.trajectory.x, bowl, cup)
        runs: list[list] = []  # the frame each cluster follows, in runs: [name, count]
        for k in np.argmax(reproduction.position_weights, axis=1):
            if runs and runs[-1][0] == model.frame_names[k]:
                runs[-1][1] += 1
            else:
                runs.append([model.frame_names[k], 1])
        print(f"bowl {bowl_pose} cup {cup_pose}: scoop {1000 * np.linalg.norm(scoop - scoop_taught):.1f} mm, "
              f"pour {1000 * np.linalg.norm(pour - pour_taught):.1f} mm; clusters follow "
              + ", ".join(f"{name} ×{count}" for name, count in runs))


if __name__ == "__main__":
    main()
