"""The simulated teaching world (§5.2): a gravity-compensated 7-DoF arm that
moves only when something pushes it, its tool, the goal object, and beans.

Scene per skill (goal object at ``goal_xy`` defines the object frame, see
``recorder.world.objects``):
- ``scoop``: spoon on the flange, a bowl with ``n_beans`` beans;
- ``pour``: spoon holding the fixed initial load (``spoon_load`` beans asked,
  ``recorder.world.beans.spoon_load_positions``), a cup;
- ``place``: a block held under the flange by a fixed constraint (released
  by ``release_block()``), a target area;
- ``scoop_pour``: the empty spoon, the bowl with ``n_beans`` beans and the
  cup, each at its own ``WorldConfig.object_poses`` entry; the object frame
  is the bowl's (the goal object, ``skills.SKILL_OBJECTS``), the cup's
  frame is ``object_frames["cup"]`` (the beans in it are counted there).

Control, every ``step`` (decisions, the paper's Simon arm is gravity
compensated, nothing more is said):
- gravity compensation and damping in one inverse-dynamics call,
  ``tau = ID(q, 0, -c·qd) = g(q) - c·M(q)·qd`` (``damping`` = c, 1/s): the
  damping is the full mass matrix times c, so every joint's velocity decays
  at the same rate c whatever the arm's posture (stable for c·dt << 2;
  the URDF's own joint damping is set to 0). While the block is held its
  weight is compensated too (Jacobian transpose at the block's centre).
- ``mode="teach"``: each joint also has a velocity motor with target 0 and a
  ``friction_torque`` force limit, acting as joint friction (makes the arm
  stay where it is let go). ``mode="replay"``: no friction, so a replay
  controller's model is exact.
- ``joint_torque`` given: applied as is (no compensation added).
- The virtual teacher's hand (``recorder.world.hand``) pulls the tool frame
  towards ``hand_target`` with a capped spring-damper force and torque.

Determinism: ``fixedTimeStep`` and ``deterministicOverlappingPairs=1``; the
same config and seed give bit-identical states (``docs/simulation.md``). The seed enters only the
bean drop positions.

Frames: the base frame is the arm's ``lbr_iiwa_link_0`` and coincides with
the world frame. The object frame is ``(goal_x, goal_y, 0)`` turned by
``object_yaw`` (None: ``atan2(goal_y, goal_x)``, the object faces the
robot). The skill frame (``skill_frame``: the start pose and where replays
are placed) is the object frame turned by ``skill_turn`` about its vertical
axis (0 by default: the same frame). The tool frame is defined in ``recorder.world.assets``.

Speed: beans and static objects are maximal-coordinate rigid bodies (half
the cost of one-link multibodies); the arm's Python per step is one
``getJointStates``, one inverse dynamics, one torque command and, with a
hand, one ``getLinkState`` and two external wrenches
(``benchmarks/bench_world.py``).

``state()`` reads the joints and the tool once and does its pose arithmetic
on plain floats (``recorder.world.poses.*_scalar``); bean counts come from
``recorder.world.bean_counting`` (only the beans near the spoon or cup are read),
and ``state(count_beans=False)`` skips them (the daemon counts only for the
steps whose counts are recorded).

Beyond ``reset`` / ``step`` / ``state`` (what every user of the world needs): ``WorldState.block_held``,
``block_orientation``, ``beans_counted_at``; ``state(count_beans=...)``;
``TeachingWorld.rest_pose`` / ``rest_q`` (the episode's start tool pose in
the base frame and its joint angles), ``solve_ik``, ``tool_pose``,
``hand`` (``VirtualHand``), ``link_names``, ``base_link_name``, the body
ids ``ground``, ``bowl``, ``cup``, ``target``, ``block`` (None when
absent); ``release_block()`` returns whether a block was let go.
``WorldConfig.spoon_load`` etc. as documented there.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pybullet as p

from recorder.world import assets, beans, objects
from recorder.world.bean_counting import BeanCounter
from recorder.world.hand import HandConfig, VirtualHand
from recorder.world.inverse_kinematics import InverseKinematics, UnreachablePose
from recorder.world.poses import compose, compose_scalar, inverse, inverse_scalar, quaternion_from_euler, yaw_quaternion
from recorder.world.resting_beans import RestingBeans
from recorder.world.skills import SKILL_OBJECTS
from recorder.world.world_config import MODES, SKILLS, WorldConfig  # noqa: F401 - re-exported
from recorder.world.world_state import PACKED_SLICES as _PACKED
from recorder.world.world_state import WorldState

__all__ = ["HandConfig", "REST_POSE_OBJECT", "TeachingWorld", "WorldConfig", "WorldState"]

N_ARM_JOINTS = 7
GRAVITY = 9.81

REST_POSE_OBJECT = {
    "scoop": (np.array([-0.04, 0.0, 0.15]), quaternion_from_euler(0.0, 0.0, 0.0)),
    "pour": (np.array([-0.02, 0.0, 0.22]), quaternion_from_euler(0.0, math.radians(-10.0), 0.0)),
    "place": (np.array([-0.10, 0.0, 0.16]), quaternion_from_euler(0.0, math.pi, 0.0)),
}
REST_POSE_OBJECT["scoop_pour"] = REST_POSE_OBJECT["scoop"]  # it starts as the scoop does, above the bowl
"""Tool pose (position (3,) m, quaternion (4,)) in the object frame where
every episode starts (in the skill frame, which is the object frame unless
``WorldConfig.skill_turn`` turns it); the arm is put there by inverse kinematics at reset.
Scoop: level scoop above the back of the bowl. Pour: loaded scoop tipped
10° back, above the cup. Place: block 10 cm behind the target, 16 cm up,
flange pointing down (tool x towards the robot). The bent spoon keeps the
wrist about 23 cm behind and 20 cm above a level scoop; poses closer to the
base hit the elbow limit."""

IK_SEED_POSTURE = {
    "spoon": (0.0, 0.6, 0.0, -1.5, 0.0, 1.0, math.pi / 2),
    "holder": (0.0, 0.6, 0.0, -1.5, 0.0, 1.0, 0.0),
}
"""Joint angles (rad) inverse kinematics starts from, per tool: the arm in
the vertical plane through the goal, elbow up; for the spoon the flange is
turned 90° so the scoop's width lies across that plane."""


SPOON_LOAD_JITTER = 1e-5
"""m, standard deviation of the seeded offset of each bean of the pour's spoon
load. The load is the same beans in the same settled arrangement every time
(§5.2.1: "the initial content of the spoon is always the same"); pouring is
chaotic, so this hundredth of a millimetre is enough for each trial's seed to
give its own, reproducible outcome."""


class TeachingWorld:
    """One pybullet DIRECT simulation of the arm, its tool and the goal object.

    Attributes: ``time`` (s since reset), ``time_step`` (s), ``urdf_path``
    (str, arm + tool URDF with absolute mesh paths), ``description_urdf``
    (str, the same robot as the recordings carry it:
    ``assets.description_urdf_text``), ``joint_names`` (7),
    ``object_frame`` (position (3,), quaternion (4,)) in the base frame,
    ``skill_frame`` (the same, turned by ``config.skill_turn``), ``object_frames``
    ({object name: (position (3,), quaternion (4,))}, base frame: the goal
    object's is ``object_frame``; ``scoop_pour`` adds the cup's),
    ``object_yaw`` (rad), ``client``, ``arm`` (body id), ``tool_link`` (link
    index of the tool frame), ``config``.
    """

    def __init__(self, config: WorldConfig | None = None):
        self.config = config or WorldConfig()
        self.time_step = float(self.config.time_step)
        self.urdf_path = str(assets.robot_urdf_path(self.config.tool))
        self.description_urdf = assets.description_urdf_text(self.config.tool)
        self.client = p.connect(p.DIRECT)
        self._closed = False
        self.reset(self.config.seed)

    # ------------------------------------------------------------------ setup
    def reset(self, seed: int | None = None) -> None:
        """Rebuild the scene from scratch (bit-identical for equal seeds),
        put the arm at the skill's rest pose and let the beans settle."""
        if seed is not None and seed != self.config.seed:
            self.config = replace(self.config, seed=int(seed))
        cfg, c = self.config, self.client
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        # 10 iterations, cone friction off and 1 mm contact breaking: a quarter off a bean step, grams
        # within one sd of 20 / on / 2 mm; contactERP ∝ step² (WorldConfig.contact_erp) (docs/bean-world-speed.md)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.time_step, numSolverIterations=cfg.solver_iterations,
            deterministicOverlappingPairs=1, contactBreakingThreshold=cfg.contact_breaking_threshold,
            enableConeFriction=int(cfg.cone_friction), contactERP=cfg.contact_erp, physicsClientId=c,
        )
        # a thick box, not GEOM_PLANE: a yawed box resting on a plane sank 2 mm and crept
        ground = p.createCollisionShape(p.GEOM_BOX, halfExtents=[3.0, 3.0, 0.05], physicsClientId=c)
        self.ground = p.createMultiBody(0.0, ground, -1, [0.0, 0.0, -0.05], useMaximalCoordinates=True,
                                        physicsClientId=c)
        p.changeDynamics(self.ground, -1, lateralFriction=objects.OBJECT_FRICTION, physicsClientId=c)

        self.arm = p.loadURDF(self.urdf_path, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                              physicsClientId=c)
        n = p.getNumJoints(self.arm, physicsClientId=c)
        infos = [p.getJointInfo(self.arm, j, physicsClientId=c) for j in range(n)]
        self.joint_names = [i[1].decode() for i in infos if i[2] == p.JOINT_REVOLUTE]
        self._joints = [i[0] for i in infos if i[2] == p.JOINT_REVOLUTE]
        assert len(self._joints) == N_ARM_JOINTS
        self.link_names = [i[12].decode() for i in infos]
        self._link_parents = [i[16] for i in infos]
        self.base_link_name = p.getBodyInfo(self.arm, physicsClientId=c)[0].decode()
        self.tool_link = self.link_names.index("tool")
        # the start pose exactly (1e-7), reached within 1 mm / 0.01 rad: the spoon load and the block are
        # placed at the nominal pose, so the tool must be there
        self._ik = InverseKinematics(client=c, body=self.arm, tool_link=self.tool_link, converge_tolerance_m=1e-7,
                                     converge_tolerance_rad=1e-7, max_rounds=100, residual_threshold=1e-9,
                                     reach_tolerance_m=1e-3, reach_tolerance_rad=0.01)
        for j in range(-1, n):
            p.changeDynamics(self.arm, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             physicsClientId=c)

        yaw = cfg.object_yaw if cfg.object_yaw is not None else math.atan2(cfg.goal_xy[1], cfg.goal_xy[0])
        self.object_yaw = float(yaw)
        self.object_frame = (np.array([cfg.goal_xy[0], cfg.goal_xy[1], 0.0]), yaw_quaternion(yaw))
        self.object_frames = {SKILL_OBJECTS[cfg.skill][0]: self.object_frame}
        for name, (x, y, object_yaw) in (cfg.object_poses or {}).items():
            self.object_frames[name] = (np.array([x, y, 0.0]), yaw_quaternion(object_yaw))
        self._cup_frame = self.object_frames.get("cup")
        self._object_inverse = inverse_scalar((tuple(self.object_frame[0].tolist()),
                                               tuple(self.object_frame[1].tolist())))
        self.skill_frame = (self.object_frame[0].copy(), yaw_quaternion(yaw + float(cfg.skill_turn)))
        self.rest_pose = compose(self.skill_frame, REST_POSE_OBJECT[cfg.skill])
        try:
            self.rest_q = self.solve_ik(*self.rest_pose)
        except UnreachablePose as error:
            raise UnreachablePose(f"the {cfg.skill}'s start pose at goal ({cfg.goal_xy[0]:.3f}, "
                                  f"{cfg.goal_xy[1]:.3f}): {error}") from None
        for j, qj in zip(self._joints, self.rest_q):
            p.resetJointState(self.arm, j, qj, 0.0, physicsClientId=c)
        friction = cfg.friction_torque if cfg.mode == "teach" else 0.0
        p.setJointMotorControlArray(self.arm, self._joints, p.VELOCITY_CONTROL, targetVelocities=[0.0] * 7,
                                    forces=[friction] * 7, physicsClientId=c)

        pos, orn = self.object_frame
        self.bowl = self.cup = self.target = self.block = None
        self._block_constraint = None
        self._bean_ids: list[int] = []
        rng = np.random.default_rng(cfg.seed)
        if cfg.skill in ("scoop", "scoop_pour"):
            self.bowl = objects.create_bowl(c, pos, orn)
            if cfg.skill == "scoop_pour":
                self.cup = objects.create_cup(c, *self.object_frames["cup"])
            local = beans.grid_in_box(cfg.n_beans, objects.BOWL_INNER, beans.BEAN_RADIUS + 0.001, rng)
            self._bean_ids = beans.create_beans(c, compose(self.object_frame, (local, orn))[0])
        elif cfg.skill == "pour":
            self.cup = objects.create_cup(c, pos, orn)
            rest_local_q = tuple(float(v) for v in REST_POSE_OBJECT["pour"][1])
            load = beans.spoon_load_positions(cfg.spoon_load, rest_local_q, self.time_step, cfg.solver_iterations,
                                              contact_erp=cfg.contact_erp,
                                              contact_breaking_threshold=cfg.contact_breaking_threshold,
                                              cone_friction=cfg.cone_friction)
            load = load + rng.normal(0.0, SPOON_LOAD_JITTER, load.shape)
            self._bean_ids = beans.create_beans(c, compose(self.rest_pose, (load, self.rest_pose[1]))[0])
        else:
            self.target = objects.create_target(c, pos, orn)
            self.block = objects.create_block(c, *self.rest_pose)
            for link in (self.tool_link, self.link_names.index("holder")):
                p.setCollisionFilterPair(self.arm, self.block, link, -1, 0, physicsClientId=c)
            self._block_constraint = p.createConstraint(
                self.arm, self.tool_link, self.block, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 0],
                physicsClientId=c)
            p.changeConstraint(self._block_constraint, maxForce=500.0, physicsClientId=c)

        self._counter = BeanCounter(c, self._bean_ids) if self._bean_ids else None
        self._resting = None
        if self._bean_ids and cfg.resting_beans:
            tool_links = [(self.arm, self.link_names.index(name)) for name in ("tool", "spoon_handle")
                          if name in self.link_names]
            self._resting = RestingBeans(c, self._bean_ids, tool_links, self.time_step)
        self._zero = [0.0] * N_ARM_JOINTS
        self._effort = tuple(self._zero)
        self.hand = VirtualHand(cfg.hand, c, self.arm, self.tool_link)
        self.time = 0.0
        hold = (tuple(self.rest_pose[0]), tuple(self.rest_pose[1]))
        for _ in range(int(round(cfg.settle_time / self.time_step))):
            self.step(hand_target=hold)
        self.time = 0.0
        self.hand.let_go()
        self._count_beans(self.tool_pose())

    def solve_ik(self, position, quaternion, seed_q=None) -> np.ndarray:
        """Joint angles (7,) rad putting the tool frame at the pose (base frame).

        The project's one limit-aware IK (``recorder.world.inverse_kinematics``) on
        this world's arm, from ``seed_q`` (default: ``IK_SEED_POSTURE`` of the
        tool, its first joint turned towards the target), converged to 1e-7
        m and rad (a start pose is solved once, exactly, so equal configs give
        equal worlds) and accepted within 1 mm / 0.01 rad. Raises ``UnreachablePose`` naming the pose, the joint
        that blocks it and its limit. Leaves the arm's joint states at the
        solution (zero velocity)."""
        if seed_q is None:
            seed_q = list(IK_SEED_POSTURE[self.config.tool])
            seed_q[0] = math.atan2(float(position[1]), float(position[0]))
        return self._ik.solve_pose(position, quaternion, np.asarray(seed_q, dtype=float))

    # ------------------------------------------------------------------- step
    def step(self, hand_target=None, joint_torque=None) -> None:
        """Advance one ``time_step``.

        hand_target: (position (3,), quaternion (4,)) base frame, or None (no
        hand). joint_torque: (7,) N m applied as given, or None for gravity
        compensation + damping."""
        c, arm = self.client, self.arm
        if joint_torque is None:
            states = p.getJointStates(arm, self._joints, physicsClientId=c)
            k = -self.config.damping
            q = [s[0] for s in states]
            tau = p.calculateInverseDynamics(arm, q, self._zero, [k * s[1] for s in states], physicsClientId=c)
            if self._block_constraint is not None:
                lin = p.calculateJacobian(arm, self.tool_link, [0.0, 0.0, 0.0], q, self._zero, self._zero,
                                          physicsClientId=c)[0]
                w = objects.BLOCK_MASS * GRAVITY
                tau = [t + w * jz for t, jz in zip(tau, lin[2])]
        else:
            tau = [float(t) for t in joint_torque]
        p.setJointMotorControlArray(arm, self._joints, p.TORQUE_CONTROL, forces=tau, physicsClientId=c)
        self._effort = tau
        if hand_target is not None:
            self.hand.pull(hand_target, self.time)
        elif self.hand.target is not None:
            self.hand.let_go()
        p.stepSimulation(physicsClientId=c)
        if self._resting is not None:
            self._resting.after_step()
        self.time += self.time_step

    # ------------------------------------------------------------------ queries
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), shape (7,) each, rad: the arm's URDF joint stops in
        ``joint_names`` order (as the world's inverse kinematics reads them)."""
        return self._ik.urdf_lower.copy(), self._ik.urdf_upper.copy()

    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Tool frame pose (position (3,), quaternion (4,)) in the base frame."""
        ls = p.getLinkState(self.arm, self.tool_link, computeForwardKinematics=1, physicsClientId=self.client)
        return np.array(ls[4]), np.array(ls[5])

    def bean_positions(self) -> np.ndarray:
        """Bean centres (N, 3) m in the base frame."""
        return beans.positions_of(self.client, self._bean_ids)

    def state(self, count_beans: bool = True) -> WorldState:
        """A snapshot of the world at ``time`` (see ``WorldState``).

        count_beans: count the beans in the spoon and in the cup now (the
        costly part with many beans); False repeats the last counts
        (``WorldState.beans_counted_at`` is when they were taken), for steps
        whose counts nobody reads."""
        c = self.client
        states = p.getJointStates(self.arm, self._joints, physicsClientId=c)
        ls = p.getLinkState(self.arm, self.tool_link, computeForwardKinematics=1, physicsClientId=c)
        tool = (ls[4], ls[5])
        if count_beans:
            self._count_beans(tool)
        in_spoon, in_cup, counted_at = self._bean_counts
        object_p, object_q = compose_scalar(self._object_inverse, tool)
        # one array (WorldState.packed), fields are views: numpy's per-call cost dominates arrays this small
        values = [s[0] for s in states]
        values += [s[1] for s in states]
        values += self._effort
        values += ls[4]
        values += ls[5]
        values += object_p
        values += object_q
        values += self.hand.wrench
        values = np.array(values, dtype=float)
        block = block_orientation = None
        if self.block is not None:
            bp, bq = p.getBasePositionAndOrientation(self.block, physicsClientId=c)
            block, block_orientation = np.array(bp), np.array(bq)
        target = self.hand.target
        grams = beans.BEAN_MASS * 1000.0
        return WorldState(
            t=self.time,
            q=values[_PACKED["q"]],
            qd=values[_PACKED["qd"]],
            effort=values[_PACKED["effort"]],
            tool_pose_base=values[_PACKED["tool_pose_base"]],
            tool_pose_object=values[_PACKED["tool_pose_object"]],
            hand_wrench=values[_PACKED["hand_wrench"]],
            hand_target=None if target is None else np.array(target[0] + target[1]),
            beans_in_spoon=in_spoon,
            beans_in_cup=in_cup,
            grams_in_spoon=in_spoon * grams,
            grams_in_cup=in_cup * grams,
            block_position=block,
            block_held=self._block_constraint is not None,
            block_orientation=block_orientation,
            beans_counted_at=counted_at,
            packed=values,
        )

    def _count_beans(self, tool) -> None:
        """Count the beans in the spoon (tool frame pose ``tool``) and the cup now."""
        in_spoon = in_cup = 0
        if self._counter is not None:
            if self.config.tool == "spoon":
                in_spoon = self._counter.count(tool, objects.SPOON_REGION)
            if self.cup is not None:
                in_cup = self._counter.count(self._cup_frame, objects.CUP_REGION)
        self._bean_counts = (in_spoon, in_cup, self.time)

    def link_poses(self) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
        """Transforms for /tf: ``(child, parent, position (3,), quaternion (4,))``
        of every arm link relative to its parent link (the base link relative
        to ``"world"``), plus ``"object"`` (the object frame) and, if present,
        ``"block"``, both relative to ``"world"``."""
        c, arm = self.client, self.arm
        n = len(self.link_names)
        world = [p.getLinkState(arm, j, computeForwardKinematics=1, physicsClientId=c)[4:6] for j in range(n)]
        base = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
        out = [(self.base_link_name, "world", base[0], base[1])]
        for j in range(n):
            parent = self._link_parents[j]
            parent_pose = base if parent < 0 else (np.array(world[parent][0]), np.array(world[parent][1]))
            name = self.base_link_name if parent < 0 else self.link_names[parent]
            rel = compose(inverse(parent_pose), (np.array(world[j][0]), np.array(world[j][1])))
            out.append((self.link_names[j], name, rel[0], rel[1]))
        out.append(("object", "world", self.object_frame[0].copy(), self.object_frame[1].copy()))
        if self.block is not None:
            bp, bq = p.getBasePositionAndOrientation(self.block, physicsClientId=c)
            out.append(("block", "world", np.array(bp), np.array(bq)))
        return out

    # ----------------------------------------------------------------- actions
    def release_block(self) -> bool:
        """Let go of the block (place skill). Returns False, changing nothing,
        if no block is held."""
        if self._block_constraint is None:
            return False
        p.removeConstraint(self._block_constraint, physicsClientId=self.client)
        self._block_constraint = None
        return True

    def goal_object_boxes(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """The objects' visual boxes (bowl walls, cup walls or the target
        area; both the bowl's and the cup's for ``scoop_pour``) as (centre (3,)
        m, half sizes (3,) m, quaternion (4,) x-y-z-w, colour RGBA (4,) 0-1),
        base frame, for a viewer to draw."""
        boxes = []
        for body in (b for b in (self.bowl, self.cup, self.target) if b is not None):
            base = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
            for shape in p.getVisualShapeData(body, physicsClientId=self.client):
                if shape[2] != p.GEOM_BOX:
                    continue
                centre, quaternion = compose((np.array(base[0]), np.array(base[1])),
                                             (np.array(shape[5]), np.array(shape[6])))
                boxes.append((centre, np.array(shape[3]) / 2.0, quaternion, np.array(shape[7])))
        return boxes

    def set_joint_friction(self, on: bool) -> None:
        """Turn the teach mode's joint friction motors on (``friction_torque``
        per joint) or off; a replay on a teaching world turns them off so the
        replay controller's model is exact. No effect in replay mode."""
        friction = self.config.friction_torque if on and self.config.mode == "teach" else 0.0
        p.setJointMotorControlArray(self.arm, self._joints, p.VELOCITY_CONTROL, targetVelocities=[0.0] * 7,
                                    forces=[friction] * 7, physicsClientId=self.client)

    def close(self) -> None:
        """Disconnect the simulation (idempotent)."""
        if not self._closed:
            p.disconnect(self.client)
            self._closed = True

    def __enter__(self) -> TeachingWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
