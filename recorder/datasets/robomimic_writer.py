"""A session's usable demonstrations as one robomimic HDF5 file
(``klfd export DIR --format robomimic --out FILE.hdf5``; the layout of
robomimic's ``docs/datasets/overview.md``, details in ``docs/datasets.md``)::

    data                 attrs: total (samples), env_args (JSON: env_name, env_type, env_kwargs),
                                action_min, action_max, action_names, action_normalization
    data/demo_<i>        attr num_samples; one group per demonstration, in index order
        actions          (N, 14) float64 in [-1, 1]: the next frame's state, normalised (below)
        rewards          (N,) float64, all 0: taught demonstrations carry no reward signal
        dones            (N,) int64, 1 at the last sample
        states           (N, 14) float64: joint positions, joint velocities (the arm's simulator state)
        obs/<key>        joint_pos (N, 7), tool_pos_object (N, 3), tool_quat_object (N, 4),
                         tool_pos_base (N, 3), tool_quat_base (N, 4), object_pose_base (N, 7),
                         beans (N, 2), bean_grams (N, 2)
        next_obs/<key>   the same one sample later (the last sample repeats)
    mask/train, mask/valid   demo names (bytes); valid: one in ten, at least one, spread over the session

Samples are the recorded physics steps (``recorder.datasets.episode_frames``).
Actions: ``a = 2 (x - action_min) / (action_max - action_min) - 1`` per
dimension, with the minimum and maximum over the whole file (stored as
``data`` attributes, so ``x = action_min + (a + 1) (action_max - action_min) / 2``);
a dimension that never changes is stored as 0. ``env_type`` is 0, none of
robomimic's environment types: rollouts need this project's simulation
(``env_kwargs`` holds its world settings).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from recorder.datasets.episode_frames import EpisodeFrames

ENV_TYPE = 0
VALID_FRACTION = 0.1


@dataclass
class RobomimicExport:
    """What :func:`write_robomimic` wrote."""

    out: Path
    demos: int
    samples: int
    train: list[str]
    valid: list[str]


def _observations(e: EpisodeFrames) -> dict[str, np.ndarray]:
    return {
        "joint_pos": e.joint_positions,
        "tool_pos_object": e.tool_pose_object[:, :3], "tool_quat_object": e.tool_pose_object[:, 3:],
        "tool_pos_base": e.tool_pose_base[:, :3], "tool_quat_base": e.tool_pose_base[:, 3:],
        "object_pose_base": e.object_pose_base,
        "beans": e.beans, "bean_grams": e.bean_grams,
    }


def _next(values: np.ndarray) -> np.ndarray:
    return np.concatenate([values[1:], values[-1:]])


def normalise_actions(actions: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(n, a) actions into [-1, 1] per dimension (module docstring)."""
    span = high - low
    scaled = np.zeros_like(actions, dtype=np.float64)
    moving = span > 0
    scaled[:, moving] = 2.0 * (actions[:, moving] - low[moving]) / span[moving] - 1.0
    return np.clip(scaled, -1.0, 1.0)


def validation_demos(n: int) -> list[int]:
    """Indices (0..n-1) of the validation demonstrations: one in ten, at
    least one when there are two or more, spread evenly, the last included."""
    if n < 2:
        return []
    count = max(1, int(round(VALID_FRACTION * n)))
    return sorted({n - 1 - int(k * n / count) for k in range(count)})


def write_robomimic(episodes: list[EpisodeFrames], path: Path) -> RobomimicExport:
    """Write ``episodes`` to the (new) HDF5 file ``path``."""
    import h5py

    if not episodes:
        raise ValueError("no usable demonstrations to export")
    skills = sorted({e.skill for e in episodes})
    if len(skills) != 1:
        raise ValueError(f"demonstrations of several skills ({', '.join(skills)}); a dataset holds one task")
    actions = [e.action for e in episodes]
    stacked = np.concatenate(actions)
    low, high = stacked.min(axis=0), stacked.max(axis=0)
    names = [f"demo_{k}" for k in range(len(episodes))]
    valid = [names[k] for k in validation_demos(len(episodes))]
    train = [name for name in names if name not in valid]
    env_args = {"env_name": f"klfd_{skills[0]}", "env_type": ENV_TYPE,
                "env_kwargs": {"world_config": episodes[0].world_config, "fps": round(1.0 / episodes[0].time_step),
                               "note": "the klfd workstation's pybullet world (recorder.world); not a robomimic env"}}
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        for name, e, action in zip(names, episodes, actions):
            group = data.create_group(name)
            group.attrs["num_samples"] = e.n_frames
            group.attrs["source"] = e.source.name
            group.attrs["demo_type"] = e.demo_type
            group.create_dataset("actions", data=normalise_actions(action, low, high))
            group.create_dataset("rewards", data=np.zeros(e.n_frames))
            dones = np.zeros(e.n_frames, dtype=np.int64)
            dones[-1] = 1
            group.create_dataset("dones", data=dones)
            group.create_dataset("states", data=np.hstack([e.joint_positions, e.joint_velocities]))
            for key, values in _observations(e).items():
                group.create_dataset(f"obs/{key}", data=values)
                group.create_dataset(f"next_obs/{key}", data=_next(values))
        data.attrs["total"] = int(sum(e.n_frames for e in episodes))
        data.attrs["env_args"] = json.dumps(env_args)
        data.attrs["action_min"] = low
        data.attrs["action_max"] = high
        data.attrs["action_names"] = json.dumps(episodes[0].state_names)
        data.attrs["action_normalization"] = ("a = 2 (x - action_min) / (action_max - action_min) - 1 per dimension; "
                                              "x = the next sample's [joint positions (rad), tool pose in the object "
                                              "frame (m, quaternion x-y-z-w)]; constant dimensions are 0")
        mask = f.create_group("mask")
        mask.create_dataset("train", data=np.array(train, dtype="S"))
        mask.create_dataset("valid", data=np.array(valid, dtype="S"))
    return RobomimicExport(out=path, demos=len(episodes), samples=int(stacked.shape[0]), train=train, valid=valid)
