"""``klfd export DIR --format robomimic`` (recorder/datasets/robomimic_writer.py):
the file passes a schema check written from robomimic's documented layout
(``docs/datasets/overview.md``: ``data`` with ``total`` and ``env_args``,
``demo_i`` with ``num_samples``, ``actions`` in [-1, 1], ``rewards``,
``dones``, ``states``, ``obs``, ``next_obs``, ``mask``), the actions
denormalise to the next sample's state, and an existing file is refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from recorder.datasets.robomimic_writer import validation_demos
from recorder.files.session_reader import read_session
from workstation.cli.main import main

h5py = pytest.importorskip("h5py")


def robomimic_layout_problems(path) -> list[str]:
    """Every way the file departs from robomimic's documented HDF5 layout."""
    problems = []
    with h5py.File(path, "r") as f:
        if "data" not in f:
            return ["no group 'data'"]
        data = f["data"]
        for attribute in ("total", "env_args"):
            if attribute not in data.attrs:
                problems.append(f"data: no attribute {attribute!r}")
        try:
            env_args = json.loads(data.attrs["env_args"])
            if not (isinstance(env_args.get("env_name"), str) and isinstance(env_args.get("env_type"), int)
                    and isinstance(env_args.get("env_kwargs"), dict)):
                problems.append("data.env_args: expected env_name (str), env_type (int), env_kwargs (dict)")
        except (KeyError, TypeError, ValueError):
            problems.append("data.env_args: not a JSON string")
        demos = [name for name in data if name.startswith("demo_")]
        if not demos or len(demos) != len(data):
            problems.append(f"data: expected only demo_<i> groups, got {list(data)}")
        total = 0
        for name in demos:
            demo = data[name]
            n = int(demo.attrs.get("num_samples", -1))
            total += n
            for key in ("actions", "rewards", "dones", "states"):
                if key not in demo or demo[key].shape[0] != n:
                    problems.append(f"{name}/{key}: missing or not {n} samples")
            if "actions" in demo and (demo["actions"].ndim != 2 or np.abs(demo["actions"][()]).max() > 1.0):
                problems.append(f"{name}/actions: expected (N, A) in [-1, 1]")
            for key in ("rewards", "dones"):
                if key in demo and demo[key].shape != (n,):
                    problems.append(f"{name}/{key}: expected shape ({n},)")
            obs, next_obs = demo.get("obs"), demo.get("next_obs")
            if obs is None or next_obs is None or set(obs) != set(next_obs) or not len(obs):
                problems.append(f"{name}: obs and next_obs must hold the same keys")
            else:
                problems += [f"{name}/obs/{k}: not {n} samples" for k in obs if obs[k].shape[0] != n]
                problems += [f"{name}/next_obs/{k}: shape differs from obs" for k in obs
                             if next_obs[k].shape != obs[k].shape]
        if int(data.attrs.get("total", -1)) != total:
            problems.append(f"data.total {data.attrs.get('total')} != sum of num_samples {total}")
        for split, names in f.get("mask", {}).items():
            unknown = [n.decode() for n in names[()] if n.decode() not in demos]
            if unknown:
                problems.append(f"mask/{split}: unknown demos {unknown}")
    return problems


@pytest.fixture(scope="module")
def exported(session, tmp_path_factory):
    out = tmp_path_factory.mktemp("robomimic") / "session.hdf5"
    assert main(["export", str(session), "--format", "robomimic", "--out", str(out)]) == 0
    return out


def test_the_file_follows_robomimics_layout(exported):
    assert robomimic_layout_problems(exported) == []


def test_the_schema_check_catches_departures(exported, tmp_path):
    broken = tmp_path / "broken.hdf5"
    broken.write_bytes(exported.read_bytes())
    with h5py.File(broken, "r+") as f:
        f["data"].attrs["total"] = 1
        del f["data/demo_1/next_obs/joint_pos"]
        f["data/demo_0/actions"][0, 0] = 3.0
    problems = robomimic_layout_problems(broken)
    assert any("data.total" in p for p in problems)
    assert any("demo_1" in p and "next_obs" in p for p in problems)
    assert any("demo_0/actions" in p for p in problems)


def test_actions_denormalise_to_the_next_state_and_observations_are_the_recording(session, exported):
    recorded = read_session(session)
    with h5py.File(exported, "r") as f:
        data = f["data"]
        low, high = data.attrs["action_min"], data.attrs["action_max"]
        assert len(data) == len(recorded) and data.attrs["total"] == sum(len(r.times) for r in recorded)
        for k, r in enumerate(recorded):
            demo = data[f"demo_{k}"]
            state = np.hstack([r.joint_positions, r.tool_pose_object])
            actions = low + (demo["actions"][()] + 1.0) * (high - low) / 2.0
            moving = high > low
            assert np.allclose(actions[:-1, moving], state[1:, moving], rtol=0, atol=1e-12)
            assert np.array_equal(demo["obs/joint_pos"][()], r.joint_positions)
            assert np.array_equal(demo["next_obs/tool_pos_object"][()][:-1], r.tool_pose_object[1:, :3])
            assert demo["dones"][()].tolist() == [0] * (len(r.times) - 1) + [1]
            assert demo["states"].shape == (len(r.times), 14)
        masks = {k: sorted(v.decode() for v in f["mask"][k][()]) for k in f["mask"]}
    assert masks == {"train": ["demo_0", "demo_1", "demo_2"], "valid": ["demo_3"]}


def test_validation_split_is_one_in_ten_and_never_empty():
    assert validation_demos(1) == [] and validation_demos(2) == [1] and validation_demos(6) == [5]
    assert validation_demos(20) == [9, 19] and len(validation_demos(100)) == 10


def test_an_existing_file_is_refused(session, exported, capsys):
    before = exported.read_bytes()
    assert main(["export", str(session), "--format", "robomimic", "--out", str(exported)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "already exists" in err
    assert exported.read_bytes() == before
