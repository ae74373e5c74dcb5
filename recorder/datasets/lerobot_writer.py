"""A session's usable demonstrations as a LeRobot dataset v3.0 directory
(``klfd export DIR --format lerobot --out OUT``; layout and features in
``docs/datasets.md``, from LeRobot's ``docs/source/lerobot-dataset-v3.mdx``
and ``lerobot/datasets/utils.py``)::

    OUT/meta/info.json                              codebase_version v3.0, fps, totals, path templates, features
    OUT/meta/stats.json                             per feature: min, max, mean, std, count
    OUT/meta/tasks.parquet                          the skill's task string, task_index 0
    OUT/meta/episodes/chunk-000/file-000.parquet    one row per episode: length, tasks, data and video offsets
    OUT/data/chunk-000/file-000.parquet             one row per frame, all episodes
    OUT/videos/observation.images.<camera>/chunk-000/file-NNN.mp4   with --video: one per episode

One episode per demonstration, in index order; one frame per recorded
physics step (``recorder.datasets.episode_frames``), so ``fps`` is the
recordings' rate (240 for a 1/240 s time step). Every value is float64
except the standard ``timestamp`` (float32, s since the episode's start), the
integer indices and counts (int64) and the marks (bool); ``sample_time_ns``
keeps the exact sample clock, so reading the dataset back gives the
session reader's demonstrations bit for bit (``recorder.datasets.lerobot_reader``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from recorder.datasets.camera_frames import video_file
from recorder.datasets.episode_frames import POSE_NAMES, TASKS, EpisodeFrames, frames_rate

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_FILE = "meta/episodes/chunk-000/file-000.parquet"
ROBOT_TYPE = "kuka_lbr_iiwa_7"
BEAN_NAMES = ("in_spoon", "in_cup")
EPISODE_COLUMNS = ("klfd/demo_type", "klfd/source", "klfd/demo_index")
"""This project's own episode columns: the demonstration's type (how the
frames' keyframe and segment marks make a ``klfd.Demonstration``), its
file, its index in the session."""


@dataclass(frozen=True)
class Feature:
    """A frame column: its key, LeRobot dtype, names (one per entry) and the
    (n, k) or (n,) values of an episode."""

    key: str
    dtype: str
    names: tuple[str, ...] | None
    values: object  # EpisodeFrames -> np.ndarray


def _done(e: EpisodeFrames) -> np.ndarray:
    done = np.zeros(e.n_frames, dtype=bool)
    done[-1] = True
    return done


FEATURES = (
    Feature("observation.state", "float64", None, lambda e: e.state),
    Feature("action", "float64", None, lambda e: e.action),
    Feature("observation.tool_pose_object", "float64", POSE_NAMES, lambda e: e.tool_pose_object),
    Feature("observation.tool_pose_base", "float64", POSE_NAMES, lambda e: e.tool_pose_base),
    Feature("observation.object_pose_base", "float64", POSE_NAMES, lambda e: e.object_pose_base),
    Feature("observation.beans", "int64", BEAN_NAMES, lambda e: e.beans),
    Feature("observation.bean_grams", "float64", BEAN_NAMES, lambda e: e.bean_grams),
    Feature("keyframe", "bool", None, lambda e: e.keyframe),
    Feature("segment", "bool", None, lambda e: e.segment),
    Feature("sample_time_ns", "int64", None, lambda e: e.sample_time_ns),
    Feature("next.done", "bool", None, _done),
)
"""The data columns beside LeRobot's five default ones (``docs/datasets.md``);
``observation.state`` and ``action`` take the episode's state names."""
DEFAULT_FEATURES = ("timestamp", "frame_index", "episode_index", "index", "task_index")


@dataclass
class LeRobotExport:
    """What :func:`write_lerobot` wrote."""

    out: Path
    fps: int
    episodes: int
    frames: int
    task: str
    cameras: list[str] = field(default_factory=list)
    seconds: dict = field(default_factory=dict)


def _feature_names(feature: Feature, names: list[str]) -> list[str] | None:
    if feature.key in ("observation.state", "action"):
        return list(names)
    return list(feature.names) if feature.names else None


def _info_features(state_names: list[str], video_shape=None, cameras=(), fps=0) -> dict:
    features = {}
    for feature in FEATURES:
        names = _feature_names(feature, state_names)
        features[feature.key] = {"dtype": feature.dtype, "shape": [len(names)] if names else [1], "names": names}
    for camera in cameras:
        height, width = video_shape
        features[camera] = {
            "dtype": "video", "shape": [height, width, 3], "names": ["height", "width", "channels"],
            "info": {"video.height": height, "video.width": width, "video.codec": "av1",
                     "video.pix_fmt": "yuv420p", "video.is_depth_map": False, "video.fps": fps,
                     "video.channels": 3, "has_audio": False}}
    features["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    for key in ("frame_index", "episode_index", "index", "task_index"):
        features[key] = {"dtype": "int64", "shape": [1], "names": None}
    return features


def arrow_array(values: np.ndarray, dtype: str):
    """A flat arrow array of ``values`` (n,) as ``dtype`` ("float64", "float32",
    "int64", "int32", "bool"), built from its buffer: ``pyarrow.array`` of a numpy
    array would import pandas (1-2 s, more than the whole export)."""
    import pyarrow as pa

    if dtype == "bool":
        bits = np.packbits(np.asarray(values, dtype=bool), bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), len(values), [None, pa.py_buffer(bits.tobytes())])
    arrow = {"float64": pa.float64(), "float32": pa.float32(), "int64": pa.int64(), "int32": pa.int32()}[dtype]
    data = np.ascontiguousarray(values, dtype=np.dtype(dtype))
    return pa.Array.from_buffers(arrow, len(data), [None, pa.py_buffer(data.tobytes())])


def arrow_strings(texts: list[str]):
    """A flat arrow string array, from its buffers (see :func:`arrow_array`)."""
    import pyarrow as pa

    encoded = [text.encode() for text in texts]
    offsets = np.cumsum([0] + [len(b) for b in encoded]).astype(np.int32)
    return pa.Array.from_buffers(pa.string(), len(texts),
                                 [None, pa.py_buffer(offsets.tobytes()), pa.py_buffer(b"".join(encoded))])


def _column(values: np.ndarray, dtype: str):
    import pyarrow as pa

    if values.ndim == 1:
        return arrow_array(values, dtype)
    return pa.FixedSizeListArray.from_arrays(arrow_array(values.reshape(-1), dtype), values.shape[1])


def _stats(values: np.ndarray) -> dict:
    """LeRobot's per-feature statistics of (n, k) or (n,) values, as lists of k."""
    data = values.reshape(len(values), -1).astype(np.float64)
    return {"min": data.min(axis=0).tolist(), "max": data.max(axis=0).tolist(),
            "mean": data.mean(axis=0).tolist(), "std": data.std(axis=0).tolist(), "count": [len(data)]}


def _frame_columns(episodes: list[EpisodeFrames]) -> dict[str, np.ndarray]:
    columns = {f.key: np.concatenate([np.asarray(f.values(e)) for e in episodes]) for f in FEATURES}
    columns["timestamp"] = np.concatenate([e.times for e in episodes]).astype(np.float32)
    columns["frame_index"] = np.concatenate([np.arange(e.n_frames, dtype=np.int64) for e in episodes])
    columns["episode_index"] = np.concatenate([np.full(e.n_frames, k, dtype=np.int64) for k, e in enumerate(episodes)])
    columns["index"] = np.arange(sum(e.n_frames for e in episodes), dtype=np.int64)
    columns["task_index"] = np.zeros(len(columns["index"]), dtype=np.int64)
    return columns


def _write_data(root: Path, columns: dict[str, np.ndarray], features: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_arrays([_column(values, features[key]["dtype"]) for key, values in columns.items()],
                                 names=list(columns))
    path = root / DATA_PATH.format(chunk_index=0, file_index=0)
    path.parent.mkdir(parents=True)
    pq.write_table(table, path)


def _write_episodes(root: Path, episodes: list[EpisodeFrames], task: str, fps: int, cameras) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    lengths = np.array([e.n_frames for e in episodes], dtype=np.int64)
    ends = np.cumsum(lengths)
    starts = ends - lengths
    n = len(episodes)
    zeros = arrow_array(np.zeros(n, dtype=np.int64), "int64")
    columns = {
        "episode_index": arrow_array(np.arange(n), "int64"),
        "tasks": pa.ListArray.from_arrays(arrow_array(np.arange(n + 1), "int32"), arrow_strings([task] * n)),
        "length": arrow_array(lengths, "int64"),
        "data/chunk_index": zeros, "data/file_index": zeros,
        "dataset_from_index": arrow_array(starts, "int64"), "dataset_to_index": arrow_array(ends, "int64"),
    }
    files = np.array([video_file(k) for k in range(n)], dtype=np.int64).reshape(n, 2)
    for camera in cameras:  # one file per episode (recorder.datasets.camera_frames)
        columns[f"videos/{camera}/chunk_index"] = arrow_array(files[:, 0], "int64")
        columns[f"videos/{camera}/file_index"] = arrow_array(files[:, 1], "int64")
        columns[f"videos/{camera}/from_timestamp"] = arrow_array(np.zeros(n), "float64")
        columns[f"videos/{camera}/to_timestamp"] = arrow_array(lengths / fps, "float64")
    columns["meta/episodes/chunk_index"] = zeros
    columns["meta/episodes/file_index"] = zeros
    columns["klfd/demo_type"] = arrow_strings([e.demo_type for e in episodes])
    columns["klfd/source"] = arrow_strings([e.source.name for e in episodes])
    columns["klfd/demo_index"] = arrow_array(np.array([e.index for e in episodes]), "int64")
    path = root / EPISODES_FILE
    path.parent.mkdir(parents=True)
    pq.write_table(pa.Table.from_arrays(list(columns.values()), names=list(columns)), path)


def _write_tasks(root: Path, task: str) -> None:
    """LeRobot's tasks frame as pandas writes it: the task strings as the
    (unnamed) index column ``__index_level_0__``, beside ``task_index``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    pandas_metadata = {
        "index_columns": ["__index_level_0__"],
        "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode", "numpy_type": "object",
                            "metadata": {"encoding": "UTF-8"}}],
        "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64",
                     "metadata": None},
                    {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode",
                     "numpy_type": "object", "metadata": None}],
        "attributes": {}, "creator": {"library": "pyarrow", "version": pa.__version__},
    }
    table = pa.Table.from_arrays([arrow_array(np.array([0]), "int64"), arrow_strings([task])],
                                 names=["task_index", "__index_level_0__"])
    table = table.replace_schema_metadata({"pandas": json.dumps(pandas_metadata)})
    pq.write_table(table, root / "meta" / "tasks.parquet")


def write_lerobot(episodes: list[EpisodeFrames], root: Path, video=None) -> LeRobotExport:
    """Write the dataset of ``episodes`` into the (new, empty) directory
    ``root``. ``video``: None, or a ``recorder.datasets.camera_frames.CameraVideos``
    that renders and encodes the camera features. Raises ``ValueError`` for
    episodes of different skills or rates, or of fewer than two frames."""
    import time

    if not episodes:
        raise ValueError("no usable demonstrations to export")
    skills = sorted({e.skill for e in episodes})
    if len(skills) != 1:
        raise ValueError(f"demonstrations of several skills ({', '.join(skills)}); a dataset holds one task")
    short = [e.source.name for e in episodes if e.n_frames < 2]
    if short:
        raise ValueError(f"{', '.join(short)}: fewer than two samples; an episode needs at least two frames")
    fps = frames_rate(episodes)
    task = TASKS.get(skills[0], skills[0])
    clock = time.perf_counter()
    seconds = {}
    cameras = list(video.keys) if video is not None else []
    features = _info_features(episodes[0].state_names, video.shape if video is not None else None, cameras, fps)
    columns = _frame_columns(episodes)
    (root / "meta").mkdir(parents=True, exist_ok=True)
    _write_data(root, columns, features)
    _write_episodes(root, episodes, task, fps, cameras)
    _write_tasks(root, task)
    stats = {key: _stats(values) for key, values in columns.items()}
    seconds["tables"] = time.perf_counter() - clock
    if video is not None:
        clock = time.perf_counter()
        stats.update(video.write(episodes, root, VIDEO_PATH, fps))
        seconds["video"] = time.perf_counter() - clock
    total = int(sum(e.n_frames for e in episodes))
    info = {
        "codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE,
        "total_episodes": len(episodes), "total_frames": total, "total_tasks": 1,
        "chunks_size": CHUNKS_SIZE, "data_files_size_in_mb": 100, "video_files_size_in_mb": 200,
        "fps": fps, "splits": {"train": f"0:{len(episodes)}"},
        "data_path": DATA_PATH, "video_path": VIDEO_PATH if cameras else None,
        "features": features,
    }
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=4) + "\n")
    (root / "meta" / "stats.json").write_text(json.dumps(stats, indent=4) + "\n")
    return LeRobotExport(out=root, fps=fps, episodes=len(episodes), frames=total, task=task, cameras=cameras,
                         seconds=seconds)
