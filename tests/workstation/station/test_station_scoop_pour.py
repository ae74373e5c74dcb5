"""The two-object skill taught at the station (issue 22, item 1): the page
moves the bowl and the cup between the session's teaching placements, every
demonstration's file records both objects' poses, the task-parameterised SPD
is relearned after each ``end`` (the model ``klfd learn`` learns from the
same files), and a replay at a placement reports grams in the cup and grams
scooped. A real station (small ``scoop_pour`` session, real daemon and
pybullet, no 3D view) driven through its page's WebSocket; the hand moves as
the scripted teacher's (the daemon's ``hand`` requests the hand driver sends)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from tests.workstation.station.conftest import PageClient, small_station


class ScriptThroughPage:
    """A ``recorder.teacher.teach_session.play_script`` client: teaching
    commands through the page (``op: command``), the hand's ``hand`` and
    ``settle`` requests to the station's daemon, as its hand driver sends them."""

    def __init__(self, station, page: PageClient) -> None:
        self.station, self.page = station, page

    def call(self, cmd: str, **fields) -> dict:
        from recorder.daemon.protocol import parse_request

        if cmd in ("hand", "settle"):
            reply = self.station.daemon.handle(parse_request(json.dumps({"cmd": cmd, **fields})))
        else:
            reply = self.page.reply(json.dumps({"op": "command", "id": cmd, "request": {"cmd": cmd, **fields}}))
        assert reply["ok"], reply
        return reply


def _teach_one(station, page, session, teacher_seed: int) -> dict:
    """One scripted hybrid demonstration where the objects stand now; the ``end`` reply."""
    from recorder.teacher.teach_session import play_script
    from recorder.teacher.virtual_teacher import Variation, teacher_script

    status = page.reply(json.dumps({"op": "command", "id": "s", "request": {"cmd": "status"}}))
    frames = {name: (np.array(p), np.array(q)) for name, (p, q) in status["object_frames"].items()}
    goal = (np.array(status["object_frame"][0]), np.array(status["object_frame"][1]))
    script = teacher_script("scoop_pour", "hybrid", goal, teacher_seed, rate_hz=session.teacher.rate_hz,
                            variation=Variation(**session.teacher.variation_kwargs()), tempo=session.teacher.tempo,
                            object_frames=frames)
    with station.driver.paused():
        return play_script(ScriptThroughPage(station, page), script, status["time_step"], {})


def _assert_same_document(live, batch, where: str = "") -> None:
    """The same JSON document, numbers equal to 1e-6 absolute or relative
    (the live means differ from the batch ones by 2e-9 m, accelerations by 3e-7 m/s²)."""
    assert type(live) is type(batch) or {type(live), type(batch)} <= {int, float}, where
    if isinstance(live, dict):
        assert sorted(live) == sorted(batch), where
        for key in live:
            _assert_same_document(live[key], batch[key], f"{where}/{key}")
    elif isinstance(live, list):
        assert len(live) == len(batch), where
        for k, (a, b) in enumerate(zip(live, batch)):
            _assert_same_document(a, b, f"{where}[{k}]")
    elif isinstance(live, float):
        assert live == pytest.approx(batch, rel=1e-6, abs=1e-6), where
    else:
        assert live == batch, where


@pytest.fixture(scope="module")
def scoop_pour_station(tmp_path_factory):
    running = small_station(tmp_path_factory, "scoop_pour.toml", viewer=False)
    yield running
    running.close()


@pytest.mark.slow
def test_the_station_teaches_scoop_pour_at_two_placements_relearns_and_replays_with_grams(scoop_pour_station,
                                                                                          tmp_path):
    from klfd.task_learning import learn_task_stages
    from recorder.files.session_reader import read_demo_file
    from workstation.learn_session import LearnSettings, read_usable, task_frames_of

    station, session = scoop_pour_station, scoop_pour_station.session_config
    page = PageClient(station)
    try:
        placement = page.hello["status"]["placement"]
        assert placement["index"] == 0 and placement["count"] == 3, placement
        assert placement["objects"]["bowl"] == pytest.approx([0.74, -0.10, -14.0])
        # the page's reset keeps the objects where they stand (it used to give the bowl's goal alone, refused)
        reset = page.reply(json.dumps({"op": "command", "id": "r", "request": {"cmd": "reset"}}))
        assert reset["ok"], reset
        assert reset["objects"]["cup"][:2] == pytest.approx([0.70, 0.16])

        ends = [_teach_one(station, page, session, teacher_seed=4050)]
        moved = page.reply(json.dumps({"op": "placement", "id": "n", "step": 1}))
        assert moved["ok"], moved
        assert moved["placement"]["index"] == 1 and moved["placement"]["label"].startswith("2 of 3: bowl (0.770, ")
        ends.append(_teach_one(station, page, session, teacher_seed=4150))
        assert [end["status"] for end in ends] == ["complete", "complete"], ends
        assert station.learner.wait_idle(120)

        # both objects' poses in each file, as placed
        for end, placed in zip(ends, session.demo_plan()[:2]):
            recorded = read_demo_file(end["file"])
            for name, (x, y, yaw) in placed["object_poses"].items():
                position, quaternion = recorded.object_frames[name]
                assert position[:2] == pytest.approx([x, y], abs=1e-9), (end["file"], name)
                assert 2 * np.arctan2(quaternion[2], quaternion[3]) == pytest.approx(yaw, abs=1e-9)

        learned = station.status()["learned"]
        assert learned["demonstrations"] == 2 and learned["task_frames"] == ["base", "bowl", "cup"], learned
        assert learned["milliseconds"]["klfd"] > 0 and learned["milliseconds"]["klfd_task"] > 0, learned
        task_file = station.out_dir / "model" / "klfd.task_spd.json"
        assert str(task_file) in learned["files"] and (station.out_dir / "model" / "klfd_cup.spd.json").is_file()
        # the live model is the one klfd learn learns from the two files (whose times are whole nanoseconds)
        used, _ = read_usable(station.out_dir)
        config = LearnSettings().learning
        batch = learn_task_stages(*task_frames_of(used, config), config).model
        _assert_same_document(json.loads(task_file.read_text()),
                              json.loads(batch.save(tmp_path / "batch.task_spd.json").read_text()))

        # a replay at the third placement, never taught: grams in the cup and scooped, the scene reset there
        assert page.reply(json.dumps({"op": "replay", "id": "bad", "placement": 3}))["error"].startswith(
            "replay: field 'placement': expected 0 to 2")
        reply = page.reply(json.dumps({"op": "replay", "id": "p", "placement": 2}))
        assert reply["ok"], reply
        deadline = time.monotonic() + 300
        while station.replay_state.get("running"):
            assert time.monotonic() < deadline, "the replay did not finish within 300 s"
            time.sleep(0.5)
        state = station.replay_state
        assert "error" not in state, state
        result = state["result"]
        assert result["method"] == "klfd_task" and result["placement"].startswith("placement 3 of 3: bowl (0.760, ")
        assert np.isfinite(result["grams"]) and result["grams"] >= 0 and result["grams_scooped"] >= 0, result
        assert result["why"] == "" if result["grams"] > 0 else result["why"], result
        assert station.status()["placement"]["index"] == 2
    finally:
        page.close()


def test_a_station_of_one_object_refuses_placements(page):
    reply = page.reply(json.dumps({"op": "placement", "id": 1, "step": 1}))
    assert not reply["ok"] and "has one object and no teaching placements" in reply["error"], reply
    reply = page.reply(json.dumps({"op": "replay", "id": 2, "placement": 0}))
    assert not reply["ok"] and reply["error"].startswith("replay: "), reply


@pytest.mark.slow
def test_the_page_shows_the_placement_and_moves_to_the_next(scoop_pour_station, browser):
    station = scoop_pour_station
    page = browser.new_page(viewport={"width": 1280, "height": 720})
    try:
        page.goto(station.url + "?noviewer")
        page.wait_for_function("document.getElementById('state').textContent === 'idle'", timeout=60000)
        page.wait_for_function("document.getElementById('placement').textContent.includes(' of 3: bowl (')",
                               timeout=60000)
        now = station.placement_index()
        following = 0 if now is None else (now + 1) % 3
        page.click("#next-placement")
        page.wait_for_function(f"document.getElementById('placement').textContent.startsWith('{following + 1} of 3')",
                               timeout=60000)
        assert station.placement_index() == following
        label = page.inner_text("#placement")
        x, y, _ = station.placements[following]["cup"]
        assert f"cup ({x:.3f}, {y:.3f})" in label, label
    finally:
        page.close()


def test_a_replay_at_objects_not_naming_the_bowl_and_the_cup_is_refused_at_once(scoop_pour_station):
    from workstation.station.live_learning import LearnedSkill

    station = scoop_pour_station
    if station.learner.latest is None:  # run alone: any task model will do, it is never played
        station.learner.latest = LearnedSkill(0, [], 0, None, np.zeros(0), np.zeros((0, 7)), task_model=object())
    for objects, expected in (({"bowl": [0.74, -0.1, 0.0]}, "expected {name: [x m, y m, yaw rad]} for bowl, cup"),
                              ({"bowl": [0.74, -0.1, 0.0], "cup": [0.7, "x", 0.0]}, "reset.objects['cup']")):
        reply = station.page_message({"op": "replay", "objects": objects})
        assert not reply["ok"] and reply["error"].startswith("replay: field 'objects': "), reply
        assert expected in reply["error"], reply
    assert not station.replay_state.get("running")
