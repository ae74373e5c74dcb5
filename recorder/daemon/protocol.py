"""The teaching daemon's control protocol: newline-delimited JSON.

Every request is one JSON object on one line (at most ``MAX_REQUEST_BYTES``
bytes including the newline), every reply too. A request names a command
in ``"cmd"`` and may carry an ``"id"`` (any JSON scalar) that the reply
echoes::

    {"cmd": "start", "type": "keyframe"}
    {"ok": true, "cmd": "start", "state": "recording", "demo_index": 3, ...}

    {"cmd": "keyframe"}                 (when idle)
    {"ok": false, "cmd": "keyframe", "error": "keyframe: no demonstration is being recorded; send 'start' first"}

Commands and their fields (all other fields are rejected):

========== ==================================================================
start      ``type``: "trajectory" | "keyframe" | "hybrid" (or TD / KD / HD);
           optional ``facts``: {name: string or number} stored in the
           file's metadata as ``client.<name>`` (e.g. the teacher's seed)
keyframe   (mark the latest sample as a keyframe; keyframe / hybrid demos)
segment    ``state``: "on" | "off" (a trajectory part of a hybrid demo)
end        (finish the demonstration; the file is closed and renamed)
discard    optional ``reason`` (string); the file is kept, marked discarded
status     (state, demo, time, tool pose, beans)
hand       ``waypoints``: [[t, px, py, pz, qx, qy, qz, qw], ...] with t in
           seconds after the request begins (strictly increasing, >= 0);
           optional ``frame``: "base" (default) | "object";
           ``interpolation``: "linear" (default; slerp for orientations) |
           "hold" (each waypoint holds until the next one's time);
           ``duration``: seconds to run (default: the last waypoint's t);
           ``pace``: "fast" | "realtime" (default: the daemon's ``--pace``)
settle     ``seconds``: step with the hand off the tool (gravity
           compensation only), e.g. to let beans come to rest
release    (place skill: open the gripper constraint, drop the block)
reset      ``goal_xy``: [x, y] metres; optional ``seed`` (int); rebuilds the
           world with the goal object there (only between demonstrations).
           A world of several objects (scoop_pour) takes ``objects``
           instead: {name: [x m, y m, yaw rad]} for each of its objects
           (base frame; the goal object's x, y are the goal)
shutdown   (close any open demonstration as interrupted, stop the daemon)
========== ==================================================================

Every number must be finite and physical: positions and goal coordinates
within ``WORKSPACE_HALF_WIDTH`` metres, times and durations within
``MAX_SEGMENT_SECONDS``, quaternion components within ±1.5
(docs/bad-input.md); a request is a flat object (deep nesting is refused).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

MAX_REQUEST_BYTES = 1 << 20
"""Largest request line accepted (1 MiB: about 7,000 hand waypoints)."""
MAX_WAYPOINTS = 20_000
MAX_SEGMENT_SECONDS = 600.0
"""Longest motion one hand or settle request may ask for, in simulated seconds."""
MAX_SEED = 2**32
"""World seeds are below this (32 bits)."""
WORKSPACE_HALF_WIDTH = 2.0
"""Metres: every hand waypoint position component (base or object frame)
and every ``reset`` goal coordinate must lie within this of the origin. The
tool frame stays within about 1.5 m of the base and goal objects within
2 m (docs/bad-input.md), so nothing the arm can do lies outside; a target
far beyond it only saturates the hand's force, and a huge one (1e308)
turned the physics into NaN."""

DEMO_TYPES = {"trajectory": "trajectory", "keyframe": "keyframe", "hybrid": "hybrid",
              "td": "trajectory", "kd": "keyframe", "hd": "hybrid"}
COMMANDS: dict[str, dict[str, bool]] = {
    # command -> {field: required}
    "start": {"type": True, "facts": False},
    "keyframe": {},
    "segment": {"state": True},
    "end": {},
    "discard": {"reason": False},
    "status": {},
    "hand": {"waypoints": True, "frame": False, "interpolation": False, "duration": False, "pace": False},
    "settle": {"seconds": True, "pace": False},
    "release": {},
    "reset": {"goal_xy": False, "seed": False, "objects": False},
    "shutdown": {},
}
PACES = ("fast", "realtime")


class ProtocolError(ValueError):
    """A request that cannot be accepted as written (bad JSON, unknown
    command or field, wrong type); the message is one line."""


@dataclass(frozen=True)
class Request:
    cmd: str
    args: dict = field(default_factory=dict)
    id: object = None


def _number(value, what: str, low: float | None = None, high: float | None = None, unit: str = "") -> float:
    """``value`` as a float, finite and (when given) within ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProtocolError(f"{what}: expected a finite number, got {value!r}"[:200])
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range
        raise ProtocolError(f"{what}: expected a finite number, got an integer of {len(str(value))} digits") from None
    if not math.isfinite(number):
        raise ProtocolError(f"{what}: expected a finite number, got {value!r}"[:200])
    if (low is not None and number < low) or (high is not None and number > high):
        raise ProtocolError(f"{what}: expected {low:g} to {high:g}{unit}, got {number:.6g}")
    return number


def _position(value, what: str) -> float:
    return _number(value, what, -WORKSPACE_HALF_WIDTH, WORKSPACE_HALF_WIDTH, " m")


def _check_waypoints(value) -> list[list[float]]:
    if not isinstance(value, list) or not value:
        raise ProtocolError("hand.waypoints: expected a non-empty list of [t, px, py, pz, qx, qy, qz, qw]")
    if len(value) > MAX_WAYPOINTS:
        raise ProtocolError(f"hand.waypoints: at most {MAX_WAYPOINTS} per request, got {len(value)}")
    rows = []
    previous = -1.0
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != 8:
            raise ProtocolError(f"hand.waypoints[{i}]: expected [t, px, py, pz, qx, qy, qz, qw]")
        numbers = [_number(row[0], f"hand.waypoints[{i}] time", 0.0, MAX_SEGMENT_SECONDS, " s")]
        numbers += [_position(x, f"hand.waypoints[{i}] position") for x in row[1:4]]
        numbers += [_number(x, f"hand.waypoints[{i}] quaternion", -1.5, 1.5) for x in row[4:]]
        if numbers[0] <= previous or numbers[0] < 0:
            raise ProtocolError(f"hand.waypoints[{i}]: time {numbers[0]} must be >= 0 and after the previous one")
        norm = math.sqrt(sum(x * x for x in numbers[4:]))
        if not 0.5 < norm < 1.5:
            raise ProtocolError(f"hand.waypoints[{i}]: quaternion norm {norm:.3g} is not close to 1")
        previous = numbers[0]
        rows.append(numbers)
    if previous > MAX_SEGMENT_SECONDS:
        raise ProtocolError(f"hand.waypoints: last time {previous} s exceeds {MAX_SEGMENT_SECONDS} s per request")
    return rows


def _check_args(cmd: str, args: dict) -> dict:
    allowed = COMMANDS[cmd]
    unknown = sorted(set(args) - set(allowed))
    if unknown:
        expected = ", ".join(allowed) or "no fields"
        raise ProtocolError(f"{cmd}: unknown field {unknown[0]!r} (expected {expected})")
    missing = [name for name, required in allowed.items() if required and name not in args]
    if missing:
        raise ProtocolError(f"{cmd}: missing field {missing[0]!r}")
    out = dict(args)
    if cmd == "start":
        kind = args["type"]
        if not isinstance(kind, str) or kind.lower() not in DEMO_TYPES:
            raise ProtocolError(f"start.type: expected trajectory, keyframe or hybrid, got {kind!r}"[:200])
        out["type"] = DEMO_TYPES[kind.lower()]
        facts = args.get("facts", {})
        if not isinstance(facts, dict) or len(facts) > 64 or not all(
            isinstance(k, str) and len(k) <= 64 and isinstance(v, (str, int, float)) and not isinstance(v, bool)
            for k, v in facts.items()
        ):
            raise ProtocolError("start.facts: expected at most 64 {name: string or number} pairs")
        for k, v in facts.items():
            if not (_unicode(k) and _unicode(str(v))):
                raise ProtocolError(f"start.facts: {k[:64]!r}: expected valid Unicode text (a lone surrogate "
                                    "cannot be recorded)")
        out["facts"] = {k: str(v)[:1000] for k, v in facts.items()}
    elif cmd == "segment":
        if args["state"] not in ("on", "off"):
            raise ProtocolError(f"segment.state: expected 'on' or 'off', got {args['state']!r}"[:200])
    elif cmd == "discard":
        if "reason" in args and not isinstance(args["reason"], str):
            raise ProtocolError("discard.reason: expected a string")
        out["reason"] = str(args.get("reason", ""))[:500]
    elif cmd == "hand":
        out["waypoints"] = _check_waypoints(args["waypoints"])
        if args.get("frame", "base") not in ("base", "object"):
            raise ProtocolError(f"hand.frame: expected 'base' or 'object', got {args.get('frame')!r}"[:200])
        out["frame"] = args.get("frame", "base")
        if args.get("interpolation", "linear") not in ("linear", "hold"):
            raise ProtocolError(f"hand.interpolation: expected 'linear' or 'hold', "
                                f"got {args.get('interpolation')!r}"[:200])
        out["interpolation"] = args.get("interpolation", "linear")
        last = out["waypoints"][-1][0]
        duration = _number(args["duration"], "hand.duration") if "duration" in args else last
        if not 0 < duration <= MAX_SEGMENT_SECONDS:
            raise ProtocolError(f"hand.duration: expected 0 < seconds <= {MAX_SEGMENT_SECONDS}, got {duration}")
        out["duration"] = duration
    elif cmd == "settle":
        seconds = _number(args["seconds"], "settle.seconds")
        if not 0 < seconds <= MAX_SEGMENT_SECONDS:
            raise ProtocolError(f"settle.seconds: expected 0 < seconds <= {MAX_SEGMENT_SECONDS}, got {seconds}")
        out["seconds"] = seconds
    elif cmd == "reset":
        if "goal_xy" not in args and "objects" not in args:
            raise ProtocolError("reset: expected goal_xy [x, y] (or objects {name: [x, y, yaw]} for a world of "
                                "several objects)")
        if "goal_xy" in args:
            goal = args["goal_xy"]
            if not isinstance(goal, list) or len(goal) != 2:
                raise ProtocolError("reset.goal_xy: expected [x, y] in metres")
            out["goal_xy"] = [_position(x, "reset.goal_xy") for x in goal]
        if "objects" in args:
            objects = args["objects"]
            if not isinstance(objects, dict) or not objects or len(objects) > 8:
                raise ProtocolError("reset.objects: expected {name: [x m, y m, yaw rad]} for each object")
            placed = {}
            for name, pose in objects.items():
                where = f"reset.objects[{str(name)[:20]!r}]"
                if not isinstance(pose, list) or len(pose) != 3:
                    raise ProtocolError(f"{where}: expected [x m, y m, yaw rad]")
                placed[name] = [_position(pose[0], where), _position(pose[1], where),
                                _number(pose[2], where, -2 * math.pi, 2 * math.pi, " rad")]
            out["objects"] = placed
        seed = args.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < MAX_SEED:
            raise ProtocolError(f"reset.seed: expected an integer from 0 to {MAX_SEED - 1}, got {seed!r}"[:200])
        out["seed"] = seed
    if "pace" in allowed and "pace" in args and args["pace"] not in PACES:
        raise ProtocolError(f"{cmd}.pace: expected 'fast' or 'realtime', got {args['pace']!r}"[:200])
    return out


def parse_request(line: bytes | str) -> Request:
    """Parse and validate one request line; raises ProtocolError."""
    if isinstance(line, str):
        line = line.encode("utf-8")
    if len(line) > MAX_REQUEST_BYTES:
        raise ProtocolError(f"request of {len(line)} bytes exceeds the limit of {MAX_REQUEST_BYTES} bytes")
    try:
        data = json.loads(line)
    except (UnicodeDecodeError, ValueError) as error:
        raise ProtocolError(f"malformed request: not JSON ({str(error)[:120]})") from None
    except RecursionError:
        raise ProtocolError("malformed request: nested too deeply (requests are flat objects)") from None
    if not isinstance(data, dict):
        raise ProtocolError("malformed request: expected a JSON object with a 'cmd' field")
    request_id = data.pop("id", None)
    if request_id is not None and not isinstance(request_id, (str, int, float)):
        raise ProtocolError("malformed request: 'id' must be a string or a number")
    cmd = data.pop("cmd", None)
    if not isinstance(cmd, str):
        raise ProtocolError("malformed request: missing 'cmd' (one of " + ", ".join(COMMANDS) + ")")
    if cmd not in COMMANDS:
        raise ProtocolError(f"unknown command {cmd[:40]!r}; expected one of " + ", ".join(COMMANDS))
    return Request(cmd, _check_args(cmd, data), request_id)


def ok_reply(cmd: str, request_id=None, **fields) -> dict:
    reply = {"ok": True, "cmd": cmd}
    if request_id is not None:
        reply["id"] = request_id
    reply.update(fields)
    return reply


def error_reply(cmd: str | None, message: str, request_id=None) -> dict:
    reply = {"ok": False, "cmd": cmd, "error": message.splitlines()[0] if message else "error"}
    if request_id is not None:
        reply["id"] = request_id
    return reply


def encode_message(message: dict) -> bytes:
    """One reply or request as a JSON line (NaN/inf become null)."""
    return (json.dumps(_finite(message), separators=(",", ":")) + "\n").encode("utf-8")


def _unicode(text: str) -> bool:
    """Whether ``text`` can be written as UTF-8 (JSON's "\\ud800" escapes decode to lone surrogates, which cannot)."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value
