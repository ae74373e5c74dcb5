"""A LeRobot dataset v3.0 directory read back into ``klfd.Demonstration``
objects (``klfd learn DATASET --out DIR``), made the way the session reader
makes them (``recorder.files.session_reader.demonstration_from_marks``).

Per episode (``meta/episodes/*/*.parquet``, frames from ``data/*/*.parquet``
in ``frame_index`` order):

- poses: 7 values ``[px, py, pz, qx, qy, qz, qw]`` of ``pose_column``
  starting at entry ``pose_start`` (default ``observation.tool_pose_object``
  from 0, what ``klfd export`` writes: already in the goal object's frame);
- object frame: with ``object_column`` (7 values per frame, in the poses'
  frame) the poses are expressed in the object's pose at the episode's first
  frame, ``T_object⁻¹ · T_tool``; without it they are taken as they are;
- times (s): ``sample_time_ns`` · 1e-9 where the dataset has it (the
  recording's exact clock, as ``klfd export`` writes it), else ``timestamp``;
- kind: the episode column ``klfd/demo_type`` where present, else
  ``trajectory``; keyframe demonstrations take the frames marked in the
  bool column ``keyframe``, hybrid ones those too and the runs of ``segment``.

A dataset exported from a session thus gives the session's demonstrations
bit for bit (float64 columns, exact clock), hence the same models. A missing
file or column is a one-line ``ValueError`` naming it; an episode that
cannot make a demonstration is skipped with a warning naming it.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from klfd.demonstration import Demonstration
from recorder.files.session_reader import DemoFileError, demonstration_from_marks
from recorder.world.poses import compose, inverse

DEFAULT_POSE_COLUMN = "observation.tool_pose_object"
DEMO_TYPE_COLUMN = "klfd/demo_type"


@dataclass
class DatasetDemonstration:
    """One episode of a dataset as learning uses it (the attributes of a
    ``RecordedDemonstration`` that ``klfd learn`` reads): ``path`` names the
    episode (``DATASET/episode_000003``), ``index`` its episode index,
    ``demo_type``, ``demonstration``, ``times`` (n,) s, ``tool_pose_object``
    (n, 7); no robot model (``attachments`` empty, ``joint_positions`` (0, 7))."""

    path: Path
    index: int
    demo_type: str
    demonstration: Demonstration
    times: np.ndarray
    tool_pose_object: np.ndarray
    skill: str = ""
    attachments: dict = field(default_factory=dict)
    joint_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    object_frame: tuple | None = None


def is_lerobot_dataset(directory) -> bool:
    """True for a directory with ``meta/info.json`` (a LeRobot dataset)."""
    return (Path(directory) / "meta" / "info.json").is_file()


def _info(root: Path) -> dict:
    path = root / "meta" / "info.json"
    if not path.is_file():
        raise ValueError(f"{path}: missing; not a LeRobot dataset")
    try:
        info = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: not readable JSON ({error})") from None
    version = str(info.get("codebase_version", ""))
    if not version.startswith("v3"):
        raise ValueError(f"{path}: codebase_version {version or 'missing'}; expected a LeRobot dataset v3.x")
    if not isinstance(info.get("features"), dict):
        raise ValueError(f"{path}: no 'features' object")
    return info


def _parquet_files(root: Path, folder: str) -> list[Path]:
    files = sorted((root / folder).glob("*/*.parquet"))
    if not files:
        raise ValueError(f"{root / folder}: no chunk-*/file-*.parquet files")
    return files


def _numpy(column, name: str) -> np.ndarray:
    """A null-free numeric or bool arrow column (chunked, or lists of
    numbers, flattened) as numpy, read from its buffers: ``to_numpy`` would
    import pandas (1-2 s, more than reading a session)."""
    import pyarrow as pa

    array = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    if pa.types.is_list(array.type) or pa.types.is_large_list(array.type) or pa.types.is_fixed_size_list(array.type):
        array = array.flatten()
    kind = array.type
    if array.null_count:
        raise ValueError(f"column {name!r}: {array.null_count} missing values")
    if len(array) == 0:
        return np.zeros(0)
    buffer = array.buffers()[1]
    if pa.types.is_boolean(kind):
        bits = np.unpackbits(np.frombuffer(buffer, dtype=np.uint8), bitorder="little")
        return bits[array.offset: array.offset + len(array)].astype(bool)
    if pa.types.is_floating(kind) or pa.types.is_integer(kind):
        code = "f" if pa.types.is_floating(kind) else ("i" if pa.types.is_signed_integer(kind) else "u")
        return np.frombuffer(buffer, dtype=np.dtype(f"<{code}{kind.bit_width // 8}"), count=len(array),
                             offset=array.offset * kind.bit_width // 8)
    raise ValueError(f"column {name!r}: {kind} values; expected numbers")


def _matrix(column, name: str) -> np.ndarray:
    """(n, k) float64 of a list, fixed-size-list or scalar arrow column of n rows."""
    rows = len(column)
    values = _numpy(column, name).astype(np.float64)
    if rows == 0 or values.size % rows:
        raise ValueError(f"column {name!r}: {values.size} values in {rows} rows; expected the same count per row")
    return values.reshape(rows, -1)


def _read_columns(files: list[Path], wanted: list[str], optional: list[str], what: dict[str, str]) -> dict:
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = []
    for path in files:
        parquet = pq.ParquetFile(path)  # read_table would import pandas
        names = parquet.schema_arrow.names
        for column in wanted:
            if column not in names:
                raise ValueError(f"{path}: no column {column!r} ({what.get(column, 'needed')}); "
                                 f"columns: {', '.join(names)}")
        tables.append(parquet.read(columns=wanted + [c for c in optional if c in names]))
    columns = sorted(set.intersection(*(set(t.column_names) for t in tables)))
    table = pa.concat_tables([t.select(columns) for t in tables])
    return {name: table.column(name) for name in columns}


def _episode_kinds(root: Path) -> dict[int, str]:
    columns = _read_columns(_parquet_files(root, "meta/episodes"), ["episode_index"], [DEMO_TYPE_COLUMN],
                            {"episode_index": "the episode's index"})
    indices = _numpy(columns["episode_index"], "episode_index").astype(np.int64)
    kinds = _strings(columns[DEMO_TYPE_COLUMN]) if DEMO_TYPE_COLUMN in columns else ["trajectory"] * len(indices)
    return dict(zip(indices.tolist(), kinds))


def _strings(column) -> list[str]:
    """A string column as Python strings (``to_pylist`` needs no pandas)."""
    return [str(v) for v in column.to_pylist()]


def _runs(marked: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of every run of True."""
    edges = np.diff(np.concatenate([[0], marked.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), (np.flatnonzero(edges == -1) - 1).tolist()))


def read_lerobot(root, pose_column: str = DEFAULT_POSE_COLUMN, pose_start: int = 0,
                 object_column: str | None = None) -> list[DatasetDemonstration]:
    """Every episode of the dataset in ``root`` that makes a demonstration,
    in episode order (module docstring); skipped episodes are warned about."""
    root = Path(root)
    info = _info(root)
    features = info["features"]
    for column, role in ((pose_column, "--pose-column"), (object_column, "--object-column")):
        if column is None:
            continue
        if column not in features:
            raise ValueError(f"{root / 'meta/info.json'}: no feature {column!r} ({role}); "
                             f"features: {', '.join(features)}")
    width = int(np.prod(features[pose_column].get("shape", [1])))
    if pose_start < 0 or pose_start + 7 > width:
        raise ValueError(f"{pose_column}: {width} values; --pose-start {pose_start} needs 7 from there "
                         f"([px, py, pz, qx, qy, qz, qw])")
    kinds = _episode_kinds(root)
    wanted = ["episode_index", "frame_index", pose_column] + ([object_column] if object_column else [])
    optional = ["timestamp", "sample_time_ns", "keyframe", "segment"]
    columns = _read_columns(_parquet_files(root, "data"), wanted, optional,
                            {pose_column: "--pose-column", object_column: "--object-column",
                             "episode_index": "the frame's episode", "frame_index": "the frame's place in it"})
    if "sample_time_ns" not in columns and "timestamp" not in columns:
        raise ValueError(f"{root / 'data'}: neither 'sample_time_ns' nor 'timestamp' columns; no clock for the frames")
    try:
        episode = _numpy(columns["episode_index"], "episode_index").astype(np.int64)
        order = np.lexsort((_numpy(columns["frame_index"], "frame_index").astype(np.int64), episode))
        poses = _matrix(columns[pose_column], pose_column)
        if "sample_time_ns" in columns:
            times = _numpy(columns["sample_time_ns"], "sample_time_ns").astype(np.int64) * 1e-9
        else:
            times = _numpy(columns["timestamp"], "timestamp").astype(np.float64)
        flags = {name: _numpy(columns[name], name).astype(bool) if name in columns
                 else np.zeros(len(episode), dtype=bool) for name in ("keyframe", "segment")}
        objects = _matrix(columns[object_column], object_column) if object_column else None
    except ValueError as error:
        raise ValueError(f"{root / 'data'}: {error}") from None
    if poses.shape[1] < pose_start + 7 or (objects is not None and objects.shape[1] < 7):
        raise ValueError(f"{root / 'data'}: {pose_column} has {poses.shape[1]} values per frame; "
                         f"--pose-start {pose_start} needs 7 from there")
    poses = poses[:, pose_start:pose_start + 7]
    objects = objects[:, :7] if objects is not None else None
    out = []
    for index in sorted(set(episode.tolist())):
        rows = order[episode[order] == index]
        name = root / f"episode_{index:06d}"
        demo_type = kinds.get(index, "trajectory")
        episode_poses = poses[rows]
        frame = None
        if objects is not None:
            start = objects[rows[0]]
            frame = (start[:3], start[3:])
            position, quaternion = compose(inverse(frame), (episode_poses[:, :3], episode_poses[:, 3:]))
            episode_poses = np.hstack([position, quaternion])
        keyframes = np.flatnonzero(flags["keyframe"][rows]).tolist()
        segments = _runs(flags["segment"][rows])
        try:
            if not np.isfinite(episode_poses).all():
                raise DemoFileError(f"{name}: non-finite poses in {pose_column}; not a usable demonstration")
            demonstration = demonstration_from_marks(name, demo_type, times[rows], episode_poses, keyframes, segments)
        except DemoFileError as error:
            warnings.warn(f"{error}; skipped", stacklevel=2)
            continue
        out.append(DatasetDemonstration(path=name, index=index, demo_type=demo_type, demonstration=demonstration,
                                        times=times[rows], tool_pose_object=episode_poses, object_frame=frame))
    return out
