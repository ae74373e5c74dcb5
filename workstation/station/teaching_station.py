"""The teaching station, wired together (``klfd station``): the daemon at
real-time pace, the live teaching recording streamed to the Rerun web
viewer, the hand driver, the in-memory demonstrations and their live
relearning, replay on request, and the page's server (package docstring).

A skill of several objects (``scoop_pour``) is taught at the session's
``teaching_placements``, one at a time: the world starts at the first, the
page's ``placement`` message moves the objects to the next (or to a given
one) by the daemon's ``reset`` with ``objects``, and ``reset`` keeps the
current placement. After every ``end`` the task-parameterised SPD is
relearned with the rest (``live_learning``), and a replay puts the scene
back at a placement (the current one, or one given: a teaching placement's
index or the objects' poses) with fresh beans and plays that model
reproduced there (``replay.replay_path``), reporting the grams in the cup
and the grams scooped (``docs/task-parameters.md``, "Teaching it at the
station").
"""

from __future__ import annotations

import asyncio
import json
import sys
import threading
from pathlib import Path

import numpy as np

from klfd.errors import UserError
from recorder.daemon.protocol import ProtocolError, parse_request
from recorder.daemon.state_machine import CommandRejected
from workstation.station.hand_driver import HandDriver
from workstation.station.hand_target import HandTarget
from workstation.station.input_delay import InputDelay, ViewLag
from workstation.station.live_demonstrations import LiveDemonstrations
from workstation.station.live_learning import LiveLearner
from workstation.station.page_server import PAGE_COMMANDS, StationServer

#: The live stream's budget, what the viewer takes in while it paints (``docs/station-live-view.md``):
#: arm, tool and plots at LIVE_RATE_HZ, bean centres every LIVE_BEAN_PERIOD_S, meshes once (static), sent
#: every LIVE_FLUSH_PERIOD_S simulated seconds (one message per entity each time: the web viewer takes in
#: about 10 ms of messages per frame, so fewer, larger messages keep up at a software renderer's few frames
#: a second); the viewer's data server keeps LIVE_SERVER_MEMORY of it for a tab that (re)connects, newest
#: first, which then follows live.
LIVE_RATE_HZ = 30.0
LIVE_BEAN_PERIOD_S = 0.2
LIVE_FLUSH_PERIOD_S = 1.0
LIVE_SERVER_MEMORY = "256MiB"


def _live_viewer_command(web_port: int, grpc_port: int) -> list[str]:
    from viewer_blueprints import viewer_process as vp

    return vp.live_viewer_command(web_port, grpc_port, server_memory_limit=LIVE_SERVER_MEMORY, newest_first=True)


class Station:
    """One teaching station on ``out_dir`` for ``world_config``
    (``recorder.world.WorldConfig``); ``session`` goes to the manifest.

    ``viewer``: start the Rerun web viewer (False: no 3D view, e.g. for a
    machine without the CPU to spare). ``port``: the page's port (0 = free).
    ``relearn``: learn again after each demonstration (False: record only,
    e.g. to measure what relearning costs the simulation).
    """

    def __init__(self, out_dir, world_config, session=None, port: int = 0, viewer: bool = True, log=None,
                 relearn: bool = True) -> None:
        from recorder.daemon.daemon import TeachingDaemon
        from viewer_blueprints import viewer_process as vp
        from viewer_blueprints.teaching_recording import attach_teaching_recording

        self.log = log or (lambda line: print(line, file=sys.stderr, flush=True))
        self.out_dir = Path(out_dir)
        self.daemon = TeachingDaemon(self.out_dir, world_config, session=session, pace="realtime")
        self._viewer_process = None
        self._viewer_ports: tuple[int, int] | None = None
        self.viewer_proxy = None
        self._state_lock = threading.Lock()
        self.last_demo: dict | None = None
        self.learned: dict | None = None
        self.learning_error: str | None = None
        self.replay_state: dict = {"running": False}
        self.relearn = relearn
        self.placements = teaching_placements(world_config.skill, session)
        self._recorded: dict = {}  # demonstration file -> RecordedDemonstration (replay's reference joints)
        self.input_delay = InputDelay()
        self.view_lag = ViewLag()
        self._closed = False
        try:
            grpc_url = None
            if viewer:
                from workstation.viewer_proxy import ViewerProxy

                # Rerun's servers on ports browsers refuse; the page's frame reaches them through the checked proxy
                self._viewer_process, (web_port, grpc_port) = vp.start_on_blocked_ports(_live_viewer_command, 2,
                                                                                        quiet=True)
                self._viewer_ports = (web_port, grpc_port)
                self.viewer_proxy = ViewerProxy(web_port, grpc_port, log=self.log, report_view_time=True)
                grpc_url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"  # the SDK is no browser: straight to the server
            # the live stream's budget (LIVE_RATE_HZ, LIVE_BEAN_PERIOD_S); the demonstration files keep every step
            self.recording = attach_teaching_recording(self.daemon, viewer_url=grpc_url, rate_hz=LIVE_RATE_HZ,
                                                       bean_period=LIVE_BEAN_PERIOD_S,
                                                       flush_period=LIVE_FLUSH_PERIOD_S)
            self._send_blueprint()
            self._log_goal_object()
            self._log_idle_state()
            self.demos = LiveDemonstrations(self._on_demonstration, lambda: self.daemon.world.object_frame,
                                            self._object_frames, self.daemon.demo_path)
            self.daemon.observers.append(self.demos)
            self.learner = LiveLearner(self.out_dir / "model", on_result=self._on_learned,
                                       on_error=self._on_learning_error)
            self.target = HandTarget(self._tool_pose())
            self.driver = HandDriver(self.daemon, self.target).start()
            self.server = StationServer(self, port=port)
            if self.viewer_proxy is not None:
                from workstation.page_security import own_origins

                self.viewer_proxy.framers = tuple(sorted(own_origins(self.server.port)))
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------ addresses
    @property
    def url(self) -> str:
        return self.server.url

    def viewer_url(self, page_host: str | None = None) -> str | None:
        """The web viewer's page, pointed at the live stream, both through the
        checked proxy (None without a viewer), for a page opened at
        ``page_host`` (its ``Host``): under the other loopback name, so the
        viewer is another site and runs in its own renderer process."""
        from workstation.page_security import other_loopback_name

        return None if self.viewer_proxy is None else self.viewer_proxy.viewer_url(other_loopback_name(page_host))

    def viewer_urls(self) -> dict[str, str]:
        """The viewer's page under each loopback name (empty without a viewer)."""
        from workstation.page_security import LOOPBACK_NAMES

        return {} if self.viewer_proxy is None else {name: self.viewer_proxy.viewer_url(name)
                                                     for name in LOOPBACK_NAMES}

    def viewer_origin(self) -> str:
        """The origins the page may frame (its CSP's ``frame-src``)."""
        return "'none'" if self.viewer_proxy is None else " ".join(self.viewer_proxy.origins)

    def _send_blueprint(self) -> None:
        from viewer_blueprints.robot_model import RobotModel
        from viewer_blueprints.teaching_view import teaching_blueprint

        world = self.daemon.world
        robot = RobotModel(world.urdf_path, list(world.joint_names)).name
        self.recording.rec.send_blueprint(teaching_blueprint(robot, follow_live=True), make_active=True,
                                          make_default=True)

    def _log_idle_state(self) -> None:
        from viewer_blueprints.station_log import log_idle_state

        log_idle_state(self.recording.rec, 0.0)

    def _log_goal_object(self) -> None:
        from viewer_blueprints.station_log import log_goal_object

        log_goal_object(self.recording.rec, self.daemon.world.goal_object_boxes())

    # ------------------------------------------------------------ the page
    async def run(self, function, *args):
        """Run blocking ``function(*args)`` off the server's event loop."""
        return await asyncio.get_running_loop().run_in_executor(None, function, *args)

    def page_message(self, message: dict) -> dict:
        """Carry out one message of the controlling page; the reply (``ok``, ``error``, ...)."""
        op = message.get("op")
        try:
            if op == "move":
                pose = self.target.move(_increment(message, "translation", "m"), _increment(message, "rotation", "rad"))
                self.input_delay.record(message.get("event_ms"))
                return {"ok": True, "target": pose.tolist()}
            if op == "view_time":
                lag = self.view_lag.record(message.get("time_s"), self.recording.session_t)
                return {"ok": lag is not None, **({} if lag is not None else
                                                  {"error": "view_time: field 'time_s': expected seconds"})}
            if op == "grab":
                self.target.grab(self._tool_pose())
                return {"ok": True}
            if op == "let_go":
                self.let_go()
                return {"ok": True}
            if op == "replay":
                return self.start_replay(message.get("placement"), message.get("objects"))
            if op == "placement":
                return self.move_to_placement(message.get("index"), message.get("step"))
            if op == "command":
                return self.command(message.get("request"))
        except (ValueError, TypeError, OverflowError) as error:
            return {"ok": False, "error": f"{op}: {error}"}
        return {"ok": False, "error": f"unknown op {str(op)[:40]!r}; expected command, grab, move, let_go, replay, "
                                      "placement or view_time"}

    def command(self, request) -> dict:
        """One teaching command, a daemon request object (``recorder.daemon.protocol``)."""
        if not isinstance(request, dict) or request.get("cmd") not in PAGE_COMMANDS:
            return {"ok": False, "error": f"command: expected a request with cmd one of {', '.join(PAGE_COMMANDS)}"}
        request = dict(request)
        if request["cmd"] == "reset":
            placed = self.daemon.world.config.object_poses
            if placed is None:
                request.setdefault("goal_xy", list(self.daemon.world.config.goal_xy))
            elif "objects" not in request and "goal_xy" not in request:  # several objects: where they stand now
                request["objects"] = {name: list(pose) for name, pose in placed.items()}
            request.setdefault("seed", int(self.daemon.world.config.seed))
        try:
            parsed = parse_request(json.dumps(request))
        except ProtocolError as error:
            return {"ok": False, "cmd": request.get("cmd"), "error": str(error)}
        if parsed.cmd == "reset":
            if self.replay_state.get("running"):
                return {"ok": False, "cmd": "reset", "error": "reset: a replay is running"}
            with self.driver.paused():
                reply = self.daemon.handle(parsed)
                if reply.get("ok"):
                    self.target.let_go(self._tool_pose())
                    self._log_goal_object()
                    self._log_task_reproduction()
            return reply
        return self.daemon.handle(parsed)

    # ------------------------------------------------------------ placements (several objects)
    def _object_frames(self) -> dict | None:
        """Every object's frame now ({name: (position (3,), quaternion (4,))}), None for one object."""
        world = self.daemon.world
        return dict(world.object_frames) if world.config.object_poses is not None else None

    def placement_index(self) -> int | None:
        """Which teaching placement the objects stand at now (None: another, or one object)."""
        placed = self.daemon.world.config.object_poses
        if placed is None:
            return None
        return next((k for k, placement in enumerate(self.placements) if _same_placement(placement, placed)), None)

    def placement_status(self) -> dict | None:
        """What the page shows of the placement: ``index`` (from 0, None for
        one not taught), ``count``, ``objects`` {name: [x m, y m, yaw deg]}
        and ``label``; None for a world of one object."""
        placed = self.daemon.world.config.object_poses
        if placed is None:
            return None
        index = self.placement_index()
        where = "not a teaching placement" if index is None else f"{index + 1} of {len(self.placements)}"
        return {"index": index, "count": len(self.placements),
                "objects": {name: [x, y, float(np.degrees(yaw))] for name, (x, y, yaw) in placed.items()},
                "label": f"{where}: {describe_placement(placed)}"}

    def move_to_placement(self, index=None, step=None) -> dict:
        """Put the objects at teaching placement ``index`` (from 0), or
        ``step`` placements on from the current one (wrapping; from the
        first when they stand elsewhere), by the daemon's ``reset``."""
        if not self.placements:
            return {"ok": False, "error": f"placement: the {self.daemon.world.config.skill} world has one object and "
                                          "no teaching placements"}
        count = len(self.placements)
        if index is None:
            if isinstance(step, bool) or not isinstance(step, int):
                return {"ok": False, "error": "placement: expected index (0 to "
                                              f"{count - 1}) or step (an integer, 1 for the next)"}
            current = self.placement_index()
            index = 0 if current is None else (current + step) % count
        elif isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < count:
            return {"ok": False, "error": f"placement: field 'index': expected 0 to {count - 1}, got {str(index)[:20]}"}
        objects = {name: list(pose) for name, pose in self.placements[index].items()}
        reply = self.command({"cmd": "reset", "objects": objects})
        if reply.get("ok"):
            reply["placement"] = self.placement_status()
        elif str(reply.get("error", "")).startswith("reset:"):
            reply["error"] = "placement: " + reply["error"]
        return reply

    def let_go(self) -> None:
        self.target.let_go(self._tool_pose())

    def _tool_pose(self) -> np.ndarray:
        return np.asarray(self.daemon.world.state(count_beans=False).tool_pose_base, dtype=float)

    # ------------------------------------------------------------ replay
    def start_replay(self, placement=None, objects=None) -> dict:
        """Play the latest learned skill on the arm in the background. A world
        of several objects plays the task-parameterised SPD at a placement:
        the current one, teaching placement ``placement`` (from 0), or
        ``objects`` ({name: [x m, y m, yaw rad]}), the scene reset there first."""
        latest = self.learner.latest
        if latest is None:
            return {"ok": False, "error": "replay: nothing learned yet; record and end a demonstration first"}
        if self.daemon.machine.demo is not None:
            return {"ok": False, "error": "replay: a demonstration is being recorded; end or discard it first"}
        placed = self.daemon.world.config.object_poses
        if placed is None and (placement is not None or objects is not None):
            return {"ok": False, "error": f"replay: the {self.daemon.world.config.skill} world has one object; "
                                          "give no placement or objects"}
        if placed is not None:
            if latest.task_model is None:
                return {"ok": False, "error": "replay: no task-parameterised model learned yet"}
            if placement is not None and objects is not None:
                return {"ok": False, "error": "replay: give placement or objects, not both"}
            if placement is not None:
                if isinstance(placement, bool) or not isinstance(placement, int) \
                        or not 0 <= placement < len(self.placements):
                    return {"ok": False, "error": f"replay: field 'placement': expected 0 to "
                                                  f"{len(self.placements) - 1}, got {str(placement)[:20]}"}
                objects = {name: list(pose) for name, pose in self.placements[placement].items()}
            elif objects is None:
                objects = {name: list(pose) for name, pose in placed.items()}
            problem = _placement_problem(objects, tuple(placed))
            if problem:
                return {"ok": False, "error": f"replay: field 'objects': {problem}"}
        with self._state_lock:
            if self.replay_state.get("running"):
                return {"ok": False, "error": "replay: already playing"}
            self.replay_state = {"running": True}
        threading.Thread(target=self._replay, args=(latest, objects), name="klfd-station-replay", daemon=True).start()
        return {"ok": True, "replaying": True}

    def _replay(self, latest, objects=None) -> None:
        from workstation.station.replay import replay_skill

        state: dict = {"running": False}
        try:
            with self.driver.paused():
                if objects is None:
                    state["result"] = replay_skill(self.daemon, latest.spd, should_stop=lambda: self._closed)
                else:
                    state["result"] = self._replay_placed(latest, objects)
                self.target.let_go(self._tool_pose())
        except (CommandRejected, ValueError, InterruptedError, UserError) as error:
            state["error"] = str(error)
        except Exception as error:  # noqa: BLE001 - the station keeps teaching
            state["error"] = f"replay: internal error {type(error).__name__}: {error}"
        self.replay_state = state

    def _replay_placed(self, latest, objects: dict) -> dict:
        """The task-parameterised SPD of ``latest`` replayed at ``objects``
        ({name: [x, y, yaw rad]}) after a reset there (called with the hand
        driver paused); raises ValueError with the reset's or the replay's reason."""
        from evaluation.session_plan import placed_path, reference_joints
        from workstation.station.replay import replay_path

        reply = self.daemon.handle(parse_request(json.dumps({"cmd": "reset", "objects": objects,
                                                             "seed": int(self.daemon.world.config.seed)})))
        if not reply.get("ok"):
            raise ValueError(f"replay: {reply.get('error')}")
        self.target.let_go(self._tool_pose())
        self._log_goal_object()
        placed = dict(self.daemon.world.config.object_poses)
        path = placed_path(latest.task_model, "klfd_task", placed, source="the station's klfd_task")
        self._log_task_reproduction(latest)
        q_reference = reference_joints(path.t, path.x, placed, self._recorded_demonstrations())
        result = replay_path(self.daemon, path.t, path.x, q_reference, should_stop=lambda: self._closed)
        index = self.placement_index()
        where = "a placement not taught" if index is None else f"placement {index + 1} of {len(self.placements)}"
        result.update(method="klfd_task", demonstrations=latest.demonstrations,
                      placement=f"{where}: {describe_placement(placed)} (scene reset there, fresh beans)")
        return result

    def _recorded_demonstrations(self) -> list:
        """This station's finished demonstrations as read from their files
        (``recorder.files.session_reader``: joints among them), each read once."""
        from recorder.files.session_reader import DemoFileError, read_demo_file

        recorded = []
        for live in self.demos.finished:
            if live.path is None:
                continue
            if live.path not in self._recorded:
                try:
                    self._recorded[live.path] = read_demo_file(live.path, check_facts=False)
                except (DemoFileError, OSError) as error:
                    self.log(f"klfd station: replay: {error}")
                    continue
            recorded.append(self._recorded[live.path])
        return recorded

    # ------------------------------------------------------------ learning
    def _on_demonstration(self, live) -> None:
        from viewer_blueprints.station_log import log_demonstration_path

        self.last_demo = {"index": live.index, "type": live.demo_type, "duration_s": live.duration,
                          "grams_in_spoon": live.grams_in_spoon, "grams_in_cup": live.grams_in_cup,
                          "samples": int(live.path_base.shape[0])}
        log_demonstration_path(self.recording.rec, live.index, live.path_base)
        if self.relearn:
            self.learner.submit(live)

    def _on_learned(self, result) -> None:
        from recorder.world.poses import compose
        from viewer_blueprints.station_log import log_reproduction

        frame = self.daemon.world.object_frame
        for method, poses in (("klfd", result.reproduction), ("gmm_gmr", result.gmm_reproduction)):
            positions = None if poses is None else compose(frame, (poses[:, :3], poses[:, 3:]))[0]
            log_reproduction(self.recording.rec, method, positions)
        self._log_task_reproduction(result)
        self.learned = result.summary()
        self.learning_error = None

    def _log_task_reproduction(self, result=None) -> None:
        """Show the task-parameterised SPD (of ``result``, else the latest)
        reproduced where the objects stand now, in place of the one-frame
        model's path (which pours where the cup stood relative to the bowl)."""
        from evaluation.session_plan import placed_path
        from viewer_blueprints.station_log import log_reproduction

        result = result or self.learner.latest
        placed = self.daemon.world.config.object_poses
        if result is None or result.task_model is None or placed is None:
            return
        path = placed_path(result.task_model, "klfd_task", dict(placed))
        position, _ = _compose_goal(self.daemon.world.object_frame, path.x)
        log_reproduction(self.recording.rec, "klfd", position)

    def _on_learning_error(self, message: str) -> None:
        self.learning_error = message
        self.log(f"klfd station: {message}")

    # ------------------------------------------------------------ status
    def status(self) -> dict:
        """Everything the page shows."""
        reply = self.daemon.handle(parse_request('{"cmd": "status"}'))
        return {"daemon": reply, "speed": self.driver.speed(), "hand_error": self.driver.last_error,
                "grabbed": self.target.grabbed, "target": self.target.pose().tolist(),
                "last_demo": self.last_demo, "learned": self.learned, "learning_error": self.learning_error,
                "baseline": self.learner.baseline_status(),
                "replay": self.replay_state, "out_dir": str(self.out_dir), "skill": self.daemon.world.config.skill,
                "input_delay": self.input_delay.summary(), "view_lag": self.view_lag.summary(),
                "placement": self.placement_status()}

    # ------------------------------------------------------------ closing
    def close(self) -> None:
        """Stop serving, close an open demonstration (interrupted), the
        recording and the viewer."""
        from viewer_blueprints.viewer_process import stop_group

        self._closed = True
        for part in ("server", "driver", "viewer_proxy"):
            component = getattr(self, part, None)
            if component is not None:
                (component.stop if part == "driver" else component.close)()
        learner = getattr(self, "learner", None)
        if learner is not None:
            learner.close()
        self.daemon.close("station closed")
        if self._viewer_process is not None:
            stop_group(self._viewer_process)


def teaching_placements(skill: str, session: dict | None) -> list[dict]:
    """The session's teaching placements of a skill of several objects as
    ``WorldConfig.object_poses`` ({name: (x m, y m, yaw rad)}, the skill's
    objects in order), from its ``teaching_placements`` (yaw in degrees,
    ``SessionConfig.to_dict``); empty for a skill of one object or a session
    that gives none."""
    from recorder.teacher.session_config import placement_poses
    from recorder.world.skills import SKILL_OBJECTS

    placements = (session or {}).get("teaching_placements") or []
    return [{name: poses[name] for name in SKILL_OBJECTS[skill]}
            for poses in (placement_poses(placement) for placement in placements)]


def describe_placement(objects: dict) -> str:
    """'bowl (0.740, -0.100) -14°, cup (0.700, 0.160) 13°' of {name: (x m, y m, yaw rad)}."""
    return ", ".join(f"{name} ({x:.3f}, {y:.3f}) {np.degrees(yaw):.0f}°" for name, (x, y, yaw) in objects.items())


def _placement_problem(objects, names: tuple[str, ...]) -> str:
    """What is wrong with ``objects`` as a placement of ``names`` ({name:
    [x m, y m, yaw rad]}, the daemon's ``reset`` checks), or ''."""
    if not isinstance(objects, dict) or sorted(objects) != sorted(names):
        return f"expected {{name: [x m, y m, yaw rad]}} for {', '.join(names)}"
    try:
        parse_request(json.dumps({"cmd": "reset", "objects": objects}))
    except ProtocolError as error:
        return str(error)
    return ""


def _same_placement(a: dict, b: dict) -> bool:
    return sorted(a) == sorted(b) and all(np.allclose(a[name], b[name], atol=1e-9, rtol=0) for name in a)


def _compose_goal(frame, poses: np.ndarray):
    """Poses (n, 7) in the goal object's ``frame`` → base-frame (positions (n, 3), quaternions (n, 4))."""
    from recorder.world.poses import compose

    return compose(frame, (poses[:, :3], poses[:, 3:]))


def _increment(message: dict, field: str, unit: str) -> list[float]:
    """``message[field]`` (default zeros) as 3 floats; ValueError naming the field otherwise."""
    value = message.get(field, [0, 0, 0])
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise ValueError(f"field {field!r}: expected 3 numbers ({unit}, base frame)")
    try:
        numbers = [float(v) for v in value]
    except OverflowError:
        raise ValueError(f"field {field!r}: expected 3 finite numbers ({unit}), "
                         "got an integer beyond the float range") from None
    if not all(np.isfinite(numbers)):
        raise ValueError(f"field {field!r}: expected 3 finite numbers ({unit})")
    return numbers
