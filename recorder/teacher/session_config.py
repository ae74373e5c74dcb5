"""Scripted teaching sessions (``sessions/*.toml``), typed and validated.

A session is what §5.2.2 describes: one skill, three goal locations taught
with two demonstrations each, and one more location held out for
evaluation. Example (``sessions/scoop.toml``)::

    skill = "scoop"                   # scoop | pour | place
    demo_types = ["trajectory"]       # cycled over the demonstrations
    demos_per_location = 2
    seed = 100                        # world and teacher seeds derive from it
    n_beans = 450                     # beans in the bowl (scoop)
    spoon_load = 84                   # beans in the spoon before pouring (pour)
    settle_time = 1.0                 # s the beans settle when the world is built
    time_step = 0.004166666666666667  # s (1/240)
    teaching_goals = [[0.74, -0.06], [0.78, 0.0], [0.74, 0.06]]   # m, base frame
    evaluation_goal = [0.76, 0.03]

    [teacher]                         # the virtual teacher (recorder.teacher.virtual_teacher.Variation)
    tempo = 1.0                       # > 1 shows the skill faster
    rate_hz = 100.0                   # hand targets per second
    tempo_sd = 0.10                   # log-normal sd of the overall tempo
    duration_sd = 0.08                # ... and of each move's duration
    position_sd = 0.003               # m, per-waypoint offsets
    angle_sd_deg = 2.0
    tremor_position = 0.0008          # m rms, low-pass filtered hand tremor
    tremor_angle_deg = 0.4
    tremor_cutoff_hz = 3.0
    settle_s = [0.4, 0.8]             # keyframe settle time range

    [small]                           # `klfd teach --small`: a fast version for tests
    n_beans = 200
    demos_per_location = 1
    [small.teacher]
    tempo = 2.0

A skill of several objects (``scoop_pour``) places each object on its own
instead of ``teaching_goals`` / ``evaluation_goal``: one table per
demonstration location naming every object of the skill
(``recorder.world.skills.SKILL_OBJECTS``) as ``[x, y, yaw]``, x and y in
metres in the robot base frame, yaw in degrees about the vertical (0: the
object's x axis along the base's x axis; facing the robot is
``atan2(y, x)``)::

    teaching_placements = [
        {bowl = [0.74, -0.10, -8.0], cup = [0.70, 0.16, 13.0]},
        ...
    ]
    evaluation_placement = {bowl = [0.76, -0.12, -9.0], cup = [0.68, 0.20, 16.0]}

The goal object's entry (the bowl) is then the location's goal
(``teaching_goals`` and ``evaluation_goal`` are derived from it, never given).

Seeds (decision): demonstration ``j`` at location ``i`` (both from 0) uses
world seed ``seed + 100·i + j`` and teacher seed ``seed + 100·i + j + 50``, so
every demonstration is reproducible on its own.

Every problem is reported as one line naming the file and the key:
``sessions/x.toml: key 'n_beans': expected an integer >= 0, got 'many'``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from klfd.errors import UserError
from recorder.world.skills import MULTI_OBJECT_SKILLS, SKILL_OBJECTS, SKILLS

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

DEMO_TYPES = ("trajectory", "keyframe", "hybrid")


@dataclass(frozen=True)
class TeacherConfig:
    """The scripted teacher's settings (``recorder.teacher.virtual_teacher.teacher_script``
    and its ``Variation``); angles in degrees here, radians there."""

    tempo: float = 1.0
    rate_hz: float = 100.0
    tempo_sd: float = 0.10
    duration_sd: float = 0.08
    position_sd: float = 0.003
    angle_sd_deg: float = 2.0
    tremor_position: float = 0.0008
    tremor_angle_deg: float = 0.4
    tremor_cutoff_hz: float = 3.0
    settle_s: tuple[float, float] = (0.4, 0.8)

    def variation_kwargs(self) -> dict:
        """Keyword arguments of ``recorder.teacher.virtual_teacher.Variation``."""
        return {
            "tempo_sd": self.tempo_sd, "duration_sd": self.duration_sd, "position_sd": self.position_sd,
            "angle_sd": math.radians(self.angle_sd_deg), "tremor_position": self.tremor_position,
            "tremor_angle": math.radians(self.tremor_angle_deg), "tremor_cutoff_hz": self.tremor_cutoff_hz,
            "settle_s": tuple(self.settle_s),
        }


@dataclass(frozen=True)
class SessionConfig:
    """One scripted session; see the module docstring for every key."""

    skill: str
    demo_types: tuple[str, ...]
    demos_per_location: int
    seed: int
    teaching_goals: tuple[tuple[float, float], ...]
    evaluation_goal: tuple[float, float]
    n_beans: int = 450
    time_step: float = 1.0 / 240.0
    spoon_load: int = 84
    settle_time: float = 1.0
    name: str = ""
    teacher: TeacherConfig = field(default_factory=TeacherConfig)
    source: str = ""
    teaching_placements: tuple[dict, ...] = ()
    evaluation_placement: dict | None = None

    @property
    def objects(self) -> tuple[str, ...]:
        """The skill's objects, the goal object first (``skills.SKILL_OBJECTS``)."""
        return SKILL_OBJECTS[self.skill]

    @property
    def n_demos(self) -> int:
        return len(self.teaching_goals) * self.demos_per_location

    def demo_plan(self) -> list[dict]:
        """Every demonstration in order: location index and goal, demo index
        at the location, demo type, world seed, teacher seed; for a skill of
        several objects also ``object_poses`` ({name: (x m, y m, yaw rad)},
        ``WorldConfig.object_poses``)."""
        plan = []
        for i, goal in enumerate(self.teaching_goals):
            for j in range(self.demos_per_location):
                k = len(plan)
                plan.append({
                    "location": i, "goal_xy": goal, "repeat": j,
                    "demo_type": self.demo_types[k % len(self.demo_types)],
                    "world_seed": self.seed + 100 * i + j, "teacher_seed": self.seed + 100 * i + j + 50,
                })
                if self.teaching_placements:
                    plan[-1]["object_poses"] = placement_poses(self.teaching_placements[i])
        return plan

    def world_config(self, goal_xy=None, seed: int | None = None, object_poses=None):
        """The ``recorder.world.world.WorldConfig`` of one demonstration (default:
        the first teaching goal, its object poses and the first world seed)."""
        from recorder.world.world import WorldConfig

        plan = self.demo_plan()[0]
        placed = {}
        if self.skill in MULTI_OBJECT_SKILLS:
            placed["object_poses"] = dict(object_poses or plan["object_poses"])
        return WorldConfig(
            skill=self.skill, goal_xy=tuple(goal_xy or plan["goal_xy"]), n_beans=self.n_beans,
            time_step=self.time_step, seed=plan["world_seed"] if seed is None else int(seed),
            spoon_load=self.spoon_load, settle_time=self.settle_time, **placed,
        )

    def to_dict(self) -> dict:
        return {
            "name": self.name, "skill": self.skill, "demo_types": list(self.demo_types),
            "demos_per_location": self.demos_per_location, "seed": self.seed, "n_beans": self.n_beans,
            "time_step": self.time_step, "spoon_load": self.spoon_load, "settle_time": self.settle_time,
            "teaching_goals": [list(g) for g in self.teaching_goals],
            "evaluation_goal": list(self.evaluation_goal),
            "teacher": {f.name: _plain(getattr(self.teacher, f.name)) for f in fields(TeacherConfig)},
            "source": self.source,
            **({"teaching_placements": [_plain_placement(pl) for pl in self.teaching_placements],
                "evaluation_placement": _plain_placement(self.evaluation_placement)}
               if self.teaching_placements else {}),
        }


def placement_poses(placement: dict) -> dict:
    """A session placement ({name: (x m, y m, yaw deg)}) as
    ``WorldConfig.object_poses`` ({name: (x m, y m, yaw rad)})."""
    return {name: (float(x), float(y), math.radians(float(yaw))) for name, (x, y, yaw) in placement.items()}


def _plain_placement(placement: dict) -> dict:
    return {name: [float(v) for v in pose] for name, pose in placement.items()}


def _plain(value):
    return list(value) if isinstance(value, tuple) else value


# --------------------------------------------------------------------- checks
def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _goal(v) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_is_number(x) and abs(x) <= 2.0 for x in v)


_CHECKS = {
    # key: (check, expected, converter)
    "skill": (lambda v: v in SKILLS, f"one of {', '.join(SKILLS)}", str),
    "demo_types": (lambda v: isinstance(v, list) and v and all(t in DEMO_TYPES for t in v),
                   f"a non-empty list of {', '.join(DEMO_TYPES)}", tuple),
    "demos_per_location": (lambda v: isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 100,
                           "an integer from 1 to 100", int),
    "seed": (lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**31,
             "an integer >= 0", int),
    "teaching_goals": (lambda v: isinstance(v, list) and v and all(_goal(g) for g in v),
                       "a non-empty list of [x, y] goal locations in metres",
                       lambda v: tuple((float(a), float(b)) for a, b in v)),
    "evaluation_goal": (_goal, "[x, y] in metres", lambda v: (float(v[0]), float(v[1]))),
    "n_beans": (lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 5000,
                "an integer from 0 to 5000", int),
    "time_step": (lambda v: _is_number(v) and 1e-4 <= v <= 0.01, "seconds, 0.0001 <= time_step <= 0.01", float),
    "spoon_load": (lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 500,
                   "an integer from 0 to 500 (beans in the spoon before pouring)", int),
    "settle_time": (lambda v: _is_number(v) and 0 <= v <= 10, "seconds from 0 to 10", float),
    "name": (lambda v: isinstance(v, str) and len(v) <= 100, "a string", str),
    "teaching_placements": (lambda v: isinstance(v, list) and v and all(_placement_problem(pl) is None for pl in v),
                            "a non-empty list of placements {object = [x m, y m, yaw deg], ...}",
                            lambda v: tuple(_placement(pl) for pl in v)),
    "evaluation_placement": (lambda v: _placement_problem(v) is None, "a placement {object = [x m, y m, yaw deg], ...}",
                             lambda v: _placement(v)),
}
PLACEMENT_OBJECTS = sorted({name for skill in MULTI_OBJECT_SKILLS for name in SKILL_OBJECTS[skill]})


def _placement_problem(value) -> str | None:
    """What is wrong with one placement table, or None: a table of object
    names, each ``[x, y, yaw]`` (x, y within 2 m; yaw degrees within ±180)."""
    if not isinstance(value, dict) or not value:
        return f"expected a table {{object = [x m, y m, yaw deg], ...}}, got {value!r}"
    for name, pose in value.items():
        if name not in PLACEMENT_OBJECTS:
            return f"unknown object {name!r} (expected some of: {', '.join(PLACEMENT_OBJECTS)})"
        if not (isinstance(pose, list) and len(pose) == 3 and all(_is_number(v) for v in pose)):
            return f"{name}: expected [x m, y m, yaw deg], three numbers, got {pose!r}"
        if abs(pose[0]) > 2.0 or abs(pose[1]) > 2.0 or abs(pose[2]) > 180.0:
            return f"{name}: expected x, y within 2 m and yaw within ±180 degrees, got {pose!r}"
    return None


def _placement(value: dict) -> dict:
    return {name: (float(x), float(y), float(yaw)) for name, (x, y, yaw) in value.items()}


def _check_placements(source: str, key: str, value) -> None:
    """Raise UserError naming ``key`` and the entry when a placement (or a
    list of them) is malformed: ``teaching_placements[1]: cup: expected ...``."""
    items = list(enumerate(value)) if isinstance(value, list) else [(None, value)]
    if isinstance(value, list) and not value:
        raise UserError(f"{source}: key '{key}': expected a non-empty list of placements "
                        "{object = [x m, y m, yaw deg], ...}")
    for index, placement in items:
        problem = _placement_problem(placement)
        if problem:
            where = key if index is None else f"{key}[{index}]"
            raise UserError(f"{source}: key '{where}': {problem}"[:300])


def _check_objects(source: str, values: dict, prefix: str = "") -> None:
    """The placements of a skill of several objects name exactly its objects;
    a one-object skill has none, and goals are not given beside placements."""
    skill = values["skill"]
    names = sorted(SKILL_OBJECTS[skill])
    if skill not in MULTI_OBJECT_SKILLS:
        for key in ("teaching_placements", "evaluation_placement"):
            if key in values:
                raise UserError(f"{source}: key '{prefix}{key}': only for skills of several objects "
                                f"({', '.join(MULTI_OBJECT_SKILLS)}); the {skill} session gives teaching_goals")
        return
    for key in ("teaching_goals", "evaluation_goal"):
        if key in values:
            raise UserError(f"{source}: key '{prefix}{key}': the {skill} session places each object in "
                            f"teaching_placements and evaluation_placement; the goal is the {names[0]}'s, not given")
    for key in ("teaching_placements", "evaluation_placement"):
        if key not in values:
            raise UserError(f"{source}: missing key '{key}' ({_CHECKS[key][1]})")
    placements = [(f"teaching_placements[{i}]", pl) for i, pl in enumerate(values["teaching_placements"])]
    for where, placement in placements + [("evaluation_placement", values["evaluation_placement"])]:
        if sorted(placement) != names:
            raise UserError(f"{source}: key '{where}': the {skill} session places {', '.join(names)}, "
                            f"got {', '.join(sorted(placement)) or 'nothing'}")
    goal = SKILL_OBJECTS[skill][0]
    values["teaching_goals"] = tuple((pl[goal][0], pl[goal][1]) for pl in values["teaching_placements"])
    values["evaluation_goal"] = (values["evaluation_placement"][goal][0], values["evaluation_placement"][goal][1])
def _fraction_sd(v) -> bool:
    return _is_number(v) and 0 <= v <= 1


_TEACHER_CHECKS = {
    "tempo": (lambda v: _is_number(v) and 0.1 <= v <= 10, "a factor from 0.1 to 10", float),
    "rate_hz": (lambda v: _is_number(v) and 10 <= v <= 1000, "hertz from 10 to 1000", float),
    "tempo_sd": (_fraction_sd, "a log-normal sd from 0 to 1", float),
    "duration_sd": (_fraction_sd, "a log-normal sd from 0 to 1", float),
    "position_sd": (lambda v: _is_number(v) and 0 <= v <= 0.05, "metres from 0 to 0.05", float),
    "angle_sd_deg": (lambda v: _is_number(v) and 0 <= v <= 30, "degrees from 0 to 30", float),
    "tremor_position": (lambda v: _is_number(v) and 0 <= v <= 0.02, "metres from 0 to 0.02", float),
    "tremor_angle_deg": (lambda v: _is_number(v) and 0 <= v <= 10, "degrees from 0 to 10", float),
    "tremor_cutoff_hz": (lambda v: _is_number(v) and 0.1 <= v <= 50, "hertz from 0.1 to 50", float),
    "settle_s": (lambda v: isinstance(v, list) and len(v) == 2 and all(_is_number(x) and 0 <= x <= 10 for x in v)
                 and v[0] <= v[1], "[low, high] seconds, 0 <= low <= high <= 10", lambda v: (float(v[0]), float(v[1]))),
}
_REQUIRED = ("skill", "demo_types", "demos_per_location", "seed", "teaching_goals", "evaluation_goal")


def _checked(source: str, table: dict, checks: dict, prefix: str, allowed_tables=()) -> dict:
    out = {}
    for key, value in table.items():
        if key in allowed_tables:
            continue
        if key not in checks:
            expected = ", ".join(list(checks) + list(allowed_tables))
            raise UserError(f"{source}: unknown key '{prefix}{key}' (expected one of: {expected})")
        check, expected, convert = checks[key]
        if not check(value):
            raise UserError(f"{source}: key '{prefix}{key}': expected {expected}, got {value!r}"[:300])
        out[key] = convert(value)
    return out


def session_fact_problem(facts: dict) -> str | None:
    """What is wrong with session facts as a manifest stores them
    (:meth:`SessionConfig.to_dict`, or a subset of it), or None: the same
    checks as a session file, plus ``source`` (a string)."""
    for key, value in facts.items():
        if key == "source":
            problem = None if isinstance(value, str) else f"key 'source': expected a string, got {value!r}"
        elif key == "teacher":
            if not isinstance(value, dict):
                return f"key 'teacher': expected a table, got {value!r}"
            problem = _problem(value, _TEACHER_CHECKS, "teacher.")
        else:
            problem = _problem({key: value}, _CHECKS, "")
        if problem:
            return problem
    return None


def _problem(table: dict, checks: dict, prefix: str) -> str | None:
    try:
        _checked("", table, checks, prefix)
    except UserError as error:
        return str(error).removeprefix(": ")
    return None


def goal_error(config: SessionConfig, goal_xy, error: Exception) -> UserError:
    """A world that could not be built (or reset) at ``goal_xy`` as a
    one-line error naming the session file and the key that holds the goal."""
    goal = tuple(float(v) for v in goal_xy)
    keys = [f"teaching_goals[{i}]" for i, g in enumerate(config.teaching_goals) if tuple(g) == goal]
    if tuple(config.evaluation_goal) == goal:
        keys.append("evaluation_goal")
    where = f"key '{keys[0]}' {list(goal)}" if keys else f"goal {list(goal)}"
    return UserError(f"{config.source or '<session>'}: {where}: "
                     f"{str(error).splitlines()[0] if str(error) else error!r}"[:400])


def _teacher(source: str, table, base: TeacherConfig, prefix: str) -> TeacherConfig:
    if not isinstance(table, dict):
        raise UserError(f"{source}: key '{prefix}': expected a table")
    return replace(base, **_checked(source, table, _TEACHER_CHECKS, prefix + "."))


def parse_session(data: dict, source: str = "<session>", small: bool = False) -> SessionConfig:
    """Validate a parsed TOML table; ``small`` applies the ``[small]`` overrides."""
    small_table = data.get("small", {})
    if not isinstance(small_table, dict):
        raise UserError(f"{source}: key 'small': expected a table")
    for table, prefix in ((data, ""), (small_table, "small.")):
        for key in ("teaching_placements", "evaluation_placement"):
            if key in table:
                _check_placements(source, prefix + key, table[key])
    values = _checked(source, data, _CHECKS, "", allowed_tables=("teacher", "small"))
    multi = values.get("skill") in MULTI_OBJECT_SKILLS
    missing = [key for key in _REQUIRED if key not in values and not (multi and key.endswith(("_goals", "_goal")))]
    if missing:
        raise UserError(f"{source}: missing key '{missing[0]}' ({_CHECKS[missing[0]][1]})")
    teacher = _teacher(source, data.get("teacher", {}), TeacherConfig(), "teacher")
    small_values = _checked(source, small_table, _CHECKS, "small.", allowed_tables=("teacher",))
    _check_objects(source, dict(values))
    if small:
        values.update(small_values)
        teacher = _teacher(source, small_table.get("teacher", {}), teacher, "small.teacher")
    elif small_values:
        _check_objects(source, {**values, **small_values}, "small.")
    _check_objects(source, values, "small." if small else "")
    values.setdefault("name", Path(source).stem + ("-small" if small else ""))
    return SessionConfig(**values, teacher=teacher, source=str(source))


def load_session(path, small: bool = False) -> SessionConfig:
    """Read and validate a session file (raises UserError with a one-line reason)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise UserError(f"{path}: session file not found") from None
    except OSError as error:
        raise UserError(f"{path}: cannot read ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise UserError(f"{path}: not valid TOML ({error})") from None
    return parse_session(data, str(path), small=small)
