"""Recording files (viewer_blueprints/recording_files.py): fixed application
ids per stage, blueprint names beside the recording, files appear under
their final name only when complete."""

from __future__ import annotations

import pytest
import rerun as rr
import rerun.blueprint as rrb

from viewer_blueprints.recording_files import (
    APPLICATION_IDS,
    application_id,
    blueprint_path,
    finish,
    new_recording,
    partial_path,
    save_blueprints,
)
from viewer_blueprints.rrd_contents import blueprint_views, entity_rows, timeline_names


def test_each_stage_has_its_own_application_id():
    assert len(set(APPLICATION_IDS.values())) == len(APPLICATION_IDS)
    assert application_id("learn") == "klfd_learn"
    with pytest.raises(ValueError, match="unknown recording stage 'lern'"):
        application_id("lern")


def test_a_sessions_recordings_are_named_by_its_skill_and_name(tmp_path):
    import json

    from viewer_blueprints.recording_files import session_application_id

    assert application_id("learn", "scoop", "morning") == "klfd_learn-scoop-morning"
    assert application_id("learn", "scoop", "run 2/b.c") == "klfd_learn-scoop-run_2_b_c"  # ids Rerun keeps as they are
    assert session_application_id("learn", tmp_path) == "klfd_learn"  # no manifest
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "klfd.session_manifest", "version": 1, "demos": [],
                                                        "session": {"name": "scoop-small", "skill": "scoop"}}))
    assert session_application_id("teach", tmp_path) == "klfd_teach-scoop-scoop-small"
    rec = new_recording("teach", app_id=session_application_id("teach", tmp_path))
    rec.save(str(tmp_path / "teach.rrd"))
    rec.flush()
    rec.disconnect()
    from rerun.chunk import RrdReader

    assert ([r.application_id for r in RrdReader(str(tmp_path / "teach.rrd")).recordings()]
            == ["klfd_teach-scoop-scoop-small"])


def test_blueprint_names_beside_the_recording(tmp_path):
    rrd = tmp_path / "learn.rrd"
    assert blueprint_path(rrd) == tmp_path / "learn.rbl"
    assert blueprint_path(rrd, "alignment") == tmp_path / "learn.alignment.rbl"
    assert partial_path(rrd) == tmp_path / "learn.rrd.part"


def test_recording_is_renamed_only_when_finished_and_has_no_wall_clock(tmp_path):
    final = tmp_path / "learn.rrd"
    rec = new_recording("learn", "fixed-id")
    rec.save(str(partial_path(final)))
    rec.log("/x", rr.Points3D([[1.0, 2.0, 3.0]]))
    assert not final.exists()
    finish(rec, partial_path(final), final)
    assert final.is_file() and not partial_path(final).exists()
    assert entity_rows(final)["/x"] == 1
    assert not {"log_time", "log_tick"} & timeline_names(final)


def test_blueprints_carry_the_application_id(tmp_path):
    rrd = tmp_path / "evaluate.rrd"
    bp = rrb.Blueprint(rrb.TextLogView(name="log", origin="/trials"))
    written = save_blueprints(rrd, application_id("evaluate"), bp, {"log": bp})
    assert [p.name for p in written] == ["evaluate.rbl", "evaluate.log.rbl"]
    assert blueprint_views(written[1])[0]["application_id"] == "klfd_evaluate"
    assert not list(tmp_path.glob("*.part"))
