"""What a recording or blueprint file holds, read back with
``rerun.chunk.RrdReader`` (for tests and ``klfd inspect``).

- :func:`entity_rows`: rows per entity (summed over chunks), static and per
  timeline;
- :func:`column_values`: one component's values of one entity, in time order;
- :func:`timeline_names`: every timeline in the file;
- :func:`blueprint_views`: the views a ``.rbl`` (or an ``.rrd``'s embedded
  blueprint) defines: kind, name, origin, contents.

Reading chunk by chunk keeps every logged row (a dataframe query merges
rows logged at the same time on one entity).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

STATIC = "<static>"


def _recording_chunks(path: str | Path):
    reader = RrdReader(str(path))
    return reader.stream().to_chunks()


def entity_rows(path: str | Path, timeline: str | None = None) -> dict[str, int]:
    """Rows per entity path. ``timeline`` None counts every chunk; a name
    counts only chunks indexed by that timeline; :data:`STATIC` only static
    chunks."""
    rows: dict[str, int] = defaultdict(int)
    for chunk in _recording_chunks(path):
        if timeline == STATIC and not chunk.is_static:
            continue
        if timeline not in (None, STATIC) and timeline not in chunk.timeline_names:
            continue
        rows[chunk.entity_path] += chunk.num_rows
    return dict(rows)


def timeline_names(path: str | Path) -> set[str]:
    """Names of every timeline some chunk is indexed by."""
    names: set[str] = set()
    for chunk in _recording_chunks(path):
        names.update(chunk.timeline_names)
    return names


def column_values(path: str | Path, entity: str, component: str,
                  timeline: str | None = None) -> tuple[np.ndarray | None, list]:
    """Values of ``component`` (e.g. ``"Scalars:scalars"``) on ``entity``.

    Returns ``(times, values)``: ``times`` is a float array of seconds (for
    duration timelines) or integers (sequence timelines) in increasing
    order, None for static data (``timeline`` None); ``values`` a list with
    one entry per row (each the row's list of instances, as Python values).
    """
    times: list = []
    values: list = []
    for chunk in _recording_chunks(path):
        if chunk.entity_path != entity:
            continue
        if timeline is None and not chunk.is_static:
            continue
        if timeline is not None and timeline not in chunk.timeline_names:
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        column = batch.column(component).to_pylist()
        if timeline is not None:
            index = batch.column(timeline)
            if pa.types.is_duration(index.type):
                stamps = index.cast(pa.int64()).to_numpy(zero_copy_only=False) / 1e9
            else:
                stamps = index.cast(pa.int64()).to_numpy(zero_copy_only=False)
            times.extend(stamps.tolist())
        values.extend(column)
    if timeline is None:
        return None, values
    order = np.argsort(np.asarray(times), kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


def blueprint_views(path: str | Path) -> list[dict]:
    """Views defined by the blueprint in ``path``: one dict per view with
    ``kind`` ("3D", "TimeSeries", "TextLog", ...), ``name`` (or None),
    ``origin`` and ``contents`` (list of entity-path expressions), plus the
    application id under ``application_id``."""
    reader = RrdReader(str(path))
    stores = reader.blueprints()
    if not stores:
        raise ValueError(f"{path}: holds no blueprint")
    views: dict[str, dict] = defaultdict(dict)
    for chunk in reader.stream(store=stores[0]).to_chunks():
        entity = chunk.entity_path
        if not entity.startswith("/view/"):
            continue
        view_id = entity.split("/")[2]
        for row in chunk.to_record_batch().to_pylist():
            for key, value in row.items():
                if key == "ViewBlueprint:class_identifier":
                    views[view_id]["kind"] = value[0]
                elif key == "ViewBlueprint:display_name":
                    views[view_id]["name"] = value[0]
                elif key == "ViewBlueprint:space_origin":
                    views[view_id]["origin"] = value[0]
                elif key == "ViewContents:query":
                    views[view_id]["contents"] = list(value)
    out = []
    for view in views.values():
        if "kind" not in view:
            continue
        view.setdefault("name", None)
        view.setdefault("contents", [])
        view["application_id"] = stores[0].application_id
        out.append(view)
    return sorted(out, key=lambda v: (v["name"] or "", v["kind"]))


def blueprint_timeline(path: str | Path) -> str | None:
    """The timeline a blueprint's time panel selects, or None."""
    reader = RrdReader(str(path))
    stores = reader.blueprints()
    if not stores:
        raise ValueError(f"{path}: holds no blueprint")
    for chunk in reader.stream(store=stores[0]).to_chunks():
        if chunk.entity_path != "/time_panel":
            continue
        batch = chunk.to_record_batch()
        if "TimePanelBlueprint:timeline" in batch.schema.names:
            value = batch.column("TimePanelBlueprint:timeline").to_pylist()[-1]
            return value[0] if value else None
    return None
