"""The meat-hook task on a physically simulated UR5: the arm driven by its joint motors, the meat a free body.

The kinematic UR5 (:mod:`~irl_course.robot.envs.meat_hook_ur5`) sets its joints by inverse kinematics and
carries a meat welded to the flange, so it succeeds wherever the TCP simulation does. Here nothing is set:

* **The arm** is moved by PyBullet's joint motors (``POSITION_CONTROL``) with ``stepSimulation`` at
  240 Hz. Each env step, the 0.02 m TCP target is solved by ``tool_down_ik`` (the meat hanging down) and the
  joint targets are ramped from the last command to the new one over the step's ``STEP_SECONDS`` (0.1 s,
  24 substeps: 0.2 m/s at the TCP), the ramp's joint speed capped at the URDF's velocity limit and each
  motor's torque at its effort limit (:func:`motor_limits`). What the arm really reached is read back from
  its joint sensors: the TCP is the forward kinematics of the measured joints (it trails the command by
  about one substep's travel: 0.2 m/s / 240 Hz = 0.8 mm).
* **The meat** (:class:`LoopedMeat`) is a dynamic slice whose hanging loop is the hole through its middle.
  It lies on a block at the table edge with its hanging point at the episode's start, and is picked by a
  fixed constraint (``createConstraint``) made when the tool centre point comes within ``GRASP_RADIUS``
  (1 cm) of that point. At the end of the path (or the episode) the constraint is removed: the meat is
  released and falls under gravity.
* **The hook** (:func:`hooked_tree`) is the meat-hook scene's tree with an upturned tip: the goal hook's bar
  ends in a vertical pin (``PIN_HEIGHT``, 6 cm) whose top is the goal, so the tree stands 6 cm lower than
  in the kinematic scene. The demonstrations come down the last 5 cm vertically onto the tip; lowering a
  loop onto a hook only threads it if the tip points up, as a butcher's hook's point does.

**Success** (:meth:`PhysicalMeatHookUR5.outcome`), ``SETTLE_SECONDS`` (2 s) after the release, all of:

1. *the loop is on the hook*: the hook passes through the loop - its centre line (:meth:`~PhysicalMeatHookUR5.hook_line`:
   the bar from the post to the foot of the upturned tip, then the tip) crosses the loop's mid-plane inside
   the hole (in the meat's own frame, where the hole is the square ``|x|, |y| < hole / 2`` about the
   hanging point's axis). A closed loop the hook passes through encloses the hook's tip: it can leave the
   hook only over the tip. Lowered over the tip and released, the slice slides down the tip onto the bar
   and tips over until it hangs from the bar, which then passes through the loop;
2. *at rest*: the fastest point of the meat moves slower than ``REST_SPEED`` (1 cm/s), bounded by
   ``|v_com| + |omega| r`` with r the meat's half diagonal;
3. *not fallen*: it touches neither the table nor the floor (nor the block it was picked from).

An episode whose physics explodes - a NaN in the state, or the meat leaving the world (more than
``WORLD_RADIUS`` from the base, or under the floor) - ends there and is a failure with that reason.

The pieces: :class:`PhysicalMeatHookUR5` (the arm, the scene, the meat, the success test);
:class:`PhysicalMeatHookEnv` (TCP actions and the observation of ``irl_course/UR5MeatHook-v0``);
:class:`PhysicalJointMeatHookEnv` (the joint actions of ``irl_course/UR5MeatHookJoint-v0``, tracked by the
motors with no IK); :func:`physical_episode` (pick, carry, hang, wait, test: one dict).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from irl_course.robot.envs.core import Workspace
from irl_course.robot.envs.meat_hook_env import MeatHookEnv
from irl_course.robot.envs.meat_hook_task import GOAL, MAX_STEPS, NOMINAL_START, MeatHookTask
from irl_course.robot.envs.meat_hook_ur5 import _start_configuration, meat_hook_tree, tool_down_ik, tool_frames
from irl_course.robot.envs.ur5_joint_env import UR5MeatHookJointEnv, hanging_point
from irl_course.robot.envs.ur5_pybullet import FLOOR_Z, ChristmasTree, PyBulletUR5

SIM_HZ = 240                 # PyBullet's default time step, 1/240 s
STEP_SECONDS = 0.1           # one env step (a 0.02 m move) lasts 24 substeps: 0.2 m/s at the TCP
SETTLE_SECONDS = 2.0         # the success test is made this long after the release
GRASP_RADIUS = 0.01          # the tool picks the meat when within 1 cm of its hanging point
REST_SPEED = 0.01            # m/s: "at rest" below this
PIN_HEIGHT = 0.06            # the upturned tip of the goal hook rises 6 cm from the bar
PIN_HALF_WIDTH = 0.005       # a 1 cm square pin
WORLD_RADIUS = 3.0           # m from the base: the meat has left the world
HANG_OFFSET = 0.03           # the hanging point is 3 cm below the flange (the gripper), as on the kinematic UR5
# The UR5 data sheet: 150 N m on base, shoulder and elbow, 28 N m on the three wrists, pi rad/s on every joint.
UR5_EFFORT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
UR5_VELOCITY = (math.pi,) * 6
POSITION_GAIN = 0.3          # PyBullet's motor: it drives kp (q* - q) + kd (qdot* - qdot) to zero
VELOCITY_GAIN = 1.0
# Meat is soft: a rigid slab would swing on the hook for long, real meat's own friction stops it. PyBullet's
# damping torque -k I omega (and force -k m v) with k = 4 /s (0.5 /s): a free swing's speed decays as e^(-4 t).
MEAT_ANGULAR_DAMPING = 4.0
MEAT_LINEAR_DAMPING = 0.5
PARKED = [2.5, 2.5, -0.5]    # where the meat and the block wait between episodes: off the table, above the floor


@dataclass(frozen=True)
class LoopedMeat:
    """A slice of meat (``size`` m, ``mass`` kg) whose hanging loop is a square hole (``hole`` m wide) through
    its middle; the hanging point is the centre of the hole on the top face.

    * the hole (6 cm) is wider than the success test's approach cylinder (2 cm radius about the tip) plus
      the pin (1 cm), so a path the task counts as coming down onto the tip threads the loop over it;
    * the slice is 1.5 cm thick and 10 x 8 cm: the planner's paths rise onto the tip from under its
      height, and at 2.5-6.4 cm from the tip (where the slice, not its hole, can be over the pin) they
      pass a median 2 cm above it (on 60 of them, 3 seeds x 20 starts: 5 % lower than 1.1 cm, the lowest
      0.3 cm; the demonstrations and the ProMP at least 4.7 cm). A thicker or larger piece strikes the tip
      on the way in: a 14 x 10 x 3 cm one hung the meat on 35 % of the planner's paths of seed 0;
    * 70 g: the slice's volume at meat's density, about 1.05 g/cm^3."""

    size: tuple = (0.10, 0.08, 0.015)
    hole: float = 0.06
    mass: float = 0.07

    @property
    def half_diagonal(self) -> float:
        return 0.5 * math.sqrt(sum(s * s for s in self.size))

    def bars(self) -> list[tuple[list, list]]:
        """The slice as four boxes around the hole: (half extents, centre) in the meat's frame (origin at the
        slice's centre, z up)."""
        sx, sy, sz = (s / 2 for s in self.size)
        h = self.hole / 2
        if not (0 < h < min(sx, sy)):
            raise ValueError(f"the hole ({self.hole} m) must be narrower than the meat ({self.size[:2]} m)")
        side = (sx - h) / 2
        return [([side, sy, sz], [h + side, 0, 0]), ([side, sy, sz], [-h - side, 0, 0]),
                ([h, (sy - h) / 2, sz], [0, (sy + h) / 2, 0]), ([h, (sy - h) / 2, sz], [0, -(sy + h) / 2, 0])]

    def build(self, cid: int) -> int:
        bars = self.bars()
        shape = pb.createCollisionShapeArray([pb.GEOM_BOX] * 4, halfExtents=[b[0] for b in bars],
                                             collisionFramePositions=[b[1] for b in bars], physicsClientId=cid)
        visual = pb.createVisualShapeArray([pb.GEOM_BOX] * 4, halfExtents=[b[0] for b in bars],
                                           visualFramePositions=[b[1] for b in bars],
                                           rgbaColors=[[0.85, 0.45, 0.45, 1]] * 4, physicsClientId=cid)
        body = pb.createMultiBody(self.mass, shape, visual, PARKED, physicsClientId=cid)
        pb.changeDynamics(body, -1, lateralFriction=0.8, linearDamping=MEAT_LINEAR_DAMPING,
                          angularDamping=MEAT_ANGULAR_DAMPING, physicsClientId=cid)
        return body


def hooked_tree(goal=GOAL) -> ChristmasTree:
    """The meat-hook scene's tree (:func:`~irl_course.robot.envs.meat_hook_ur5.meat_hook_tree`) lowered by
    ``PIN_HEIGHT``: the goal hook's bar ends ``PIN_HEIGHT`` under the goal, where the upturned tip starts."""
    return meat_hook_tree(np.asarray(goal, dtype=float) - [0.0, 0.0, PIN_HEIGHT])


def motor_limits(cid: int, robot: int) -> tuple[np.ndarray, np.ndarray]:
    """(effort N m, velocity rad/s) per joint: the URDF's limits (``getJointInfo``), capped at the UR5 data
    sheet's (the course's URDF gives every joint 150 N m; the real wrists have 28 N m)."""
    info = [pb.getJointInfo(robot, j, physicsClientId=cid) for j in range(6)]
    effort = np.minimum([i[10] for i in info], UR5_EFFORT)
    velocity = np.minimum([i[11] for i in info], UR5_VELOCITY)
    return effort, velocity


class PhysicalMeatHookUR5(PyBulletUR5):
    """The UR5 driven by its motors in a scene with the hooked tree, the block at the table edge and the
    looped meat: the robot part of :class:`PhysicalMeatHookEnv` (see the module docstring).

    ``reset(start, goal)`` puts the arm (still) above the start and the meat under its tool, and picks it;
    ``move(target)`` tracks one TCP target for ``step_seconds``; :meth:`release`, :meth:`settle` and
    :meth:`outcome` finish an episode. ``failure`` holds why the physics gave up (NaN, the meat left the
    world), or None."""

    def __init__(self, workspace: Workspace, *, goal=GOAL, meat: LoopedMeat = LoopedMeat(),
                 step_seconds: float = STEP_SECONDS, gui: bool = False, ik_tol: float = 1e-5):
        self._args = (workspace, dict(goal=goal, meat=meat, step_seconds=step_seconds, gui=gui, ik_tol=ik_tol))
        self.meat_shape = meat
        self.goal_tip = np.asarray(goal, dtype=float).copy()
        super().__init__(workspace, gui=gui, ik_tol=ik_tol, tree=hooked_tree(goal), tool="")
        cid = self.cid
        pb.setTimeStep(1.0 / SIM_HZ, physicsClientId=cid)
        self.substeps = max(1, int(round(step_seconds * SIM_HZ)))
        self.effort, self.velocity = motor_limits(cid, self.robot)
        self.scene["pin"] = self._build_pin()
        self.scene["block"] = self._build_block()
        self.meat = meat.build(cid)
        self.q_start = np.array(_start_configuration(tuple(float(c) for c in NOMINAL_START), HANG_OFFSET))
        self.grasp = None
        self.failure = None
        self.contact_steps = 0

    # -- the scene --------------------------------------------------------------------------------------
    def _build_pin(self) -> int:
        """The goal hook's upturned tip: a static square pin from the bar's end up to the goal."""
        he = [PIN_HALF_WIDTH, PIN_HALF_WIDTH, PIN_HEIGHT / 2]
        centre = self.goal_tip - [0.0, 0.0, PIN_HEIGHT / 2]
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=he, physicsClientId=self.cid)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=he, rgbaColor=[0.8, 0.8, 0.85, 1], physicsClientId=self.cid)
        return pb.createMultiBody(0, shape, vis, centre.tolist(), physicsClientId=self.cid)

    def _build_block(self) -> int:
        """The block at the table edge the meat lies on (static; moved under each episode's start)."""
        he = [self.meat_shape.size[0] / 2, self.meat_shape.size[1] / 2, 0.05]
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=he, physicsClientId=self.cid)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=he, rgbaColor=[0.55, 0.55, 0.6, 1], physicsClientId=self.cid)
        return pb.createMultiBody(0, shape, vis, [-PARKED[0], PARKED[1], PARKED[2]], physicsClientId=self.cid)

    # -- kinematics of the tool -------------------------------------------------------------------------
    def hanging_point(self, q) -> np.ndarray:
        """The tool centre point at joints ``q``: flange + ``HANG_OFFSET`` along the tool axis."""
        _, _, p, r = tool_frames(q)
        return np.array(p) + HANG_OFFSET * np.array(r)

    def solve(self, target, q0) -> tuple[np.ndarray, float]:
        """(q, hanging-point error in m) for a hanging-point ``target``, the tool pointing down."""
        tx, ty, tz = (float(c) for c in target)
        q, p, r, _ = tool_down_ik((tx, ty, tz + HANG_OFFSET), q0, tol=self.ik_tol)
        hp = [p[k] + HANG_OFFSET * r[k] for k in range(3)]
        return q, math.dist(hp, (tx, ty, tz))

    def meat_grasp_point(self) -> np.ndarray:
        """The meat's hanging point (the hole's centre on its top face) in the world."""
        pos, orn = pb.getBasePositionAndOrientation(self.meat, physicsClientId=self.cid)
        up = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]
        return np.array(pos) + self.meat_shape.size[2] / 2 * up

    # -- an episode -------------------------------------------------------------------------------------
    def reset(self, start, goal):
        start = np.asarray(start, dtype=float)
        if np.linalg.norm(np.asarray(goal, dtype=float) - self.goal_tip) > 1e-9:
            raise ValueError(f"this scene's hook tip is {np.round(self.goal_tip, 4).tolist()}; make a new "
                             f"PhysicalMeatHookUR5 for the goal {np.round(goal, 4).tolist()}")
        q, err = self.solve(start, self.q_start)
        if err > 1e-3:
            raise ValueError(f"the start {np.round(start, 4).tolist()} is unreachable by the UR5 with the meat "
                             f"hanging down (IK error {err:.3g} m)")
        if self.failure is not None:      # a NaN can stay in the solver's caches: start from a fresh world
            self.close()
            self.__init__(self._args[0], **self._args[1])
        cid = self.cid
        self.release()
        # the meat and its block out of the way first, then the arm: never a joint set into a penetrating pose
        pb.resetBasePositionAndOrientation(self.meat, PARKED, [0, 0, 0, 1], physicsClientId=cid)
        pb.resetBasePositionAndOrientation(self.scene["block"], [-PARKED[0], PARKED[1], PARKED[2]], [0, 0, 0, 1],
                                           physicsClientId=cid)
        self._set_joints(q)
        hits = self.contacts()
        if hits:
            raise ValueError(f"the start {np.round(start, 4).tolist()} puts the UR5 in contact: {hits[:3]}")
        # the meat: flat on the block, its hanging point at the start, turned like the tool (meat z = -tool z)
        sz = self.meat_shape.size[2]
        flange = pb.getLinkState(self.robot, 6, computeForwardKinematics=True, physicsClientId=cid)
        yaw = pb.getEulerFromQuaternion(pb.multiplyTransforms([0, 0, 0], flange[5], [0, 0, 0],
                                                              pb.getQuaternionFromEuler([math.pi, 0, 0]))[1])[2]
        meat_orn = pb.getQuaternionFromEuler([0, 0, yaw])
        pb.resetBasePositionAndOrientation(self.meat, (start - [0, 0, sz / 2]).tolist(), meat_orn, physicsClientId=cid)
        pb.resetBaseVelocity(self.meat, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        block_top = start[2] - sz
        pb.resetBasePositionAndOrientation(self.scene["block"], [start[0], start[1], block_top - 0.05], meat_orn,
                                           physicsClientId=cid)
        self.q, self.q_safe, self.q_cmd = q, q.copy(), q.copy()
        self._hold(q)
        self.failure, self.contact_steps = None, 0
        self.try_grasp()
        return self.hanging_point(q)

    def _hold(self, q, qdot=None) -> None:
        pb.setJointMotorControlArray(self.robot, range(6), pb.POSITION_CONTROL, targetPositions=list(q),
                                     targetVelocities=[0.0] * 6 if qdot is None else list(qdot),
                                     forces=self.effort.tolist(), positionGains=[POSITION_GAIN] * 6,
                                     velocityGains=[VELOCITY_GAIN] * 6, physicsClientId=self.cid)

    def try_grasp(self) -> bool:
        """Pick the meat by a fixed constraint if the tool centre point is within ``GRASP_RADIUS`` of the
        meat's hanging point, keeping their relative pose as it is (no snap)."""
        if self.grasp is not None:
            return True
        tcp = self.hanging_point(self.joint_positions())
        if np.linalg.norm(tcp - self.meat_grasp_point()) > GRASP_RADIUS:
            return False
        cid = self.cid
        link = pb.getLinkState(self.robot, 6, computeForwardKinematics=True, physicsClientId=cid)
        meat_pos, meat_orn = pb.getBasePositionAndOrientation(self.meat, physicsClientId=cid)
        inv_pos, inv_orn = pb.invertTransform(link[0], link[1])      # T_rel = T_flange^-1 T_meat
        rel_pos, rel_orn = pb.multiplyTransforms(inv_pos, inv_orn, meat_pos, meat_orn)
        self.grasp = pb.createConstraint(self.robot, 6, self.meat, -1, pb.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0],
                                         rel_orn, [0, 0, 0, 1], physicsClientId=cid)
        pb.changeConstraint(self.grasp, maxForce=500, physicsClientId=cid)
        return True

    def release(self) -> None:
        """Let go of the meat (the constraint removed); the arm holds where it is."""
        if self.grasp is not None:
            pb.removeConstraint(self.grasp, physicsClientId=self.cid)
            self.grasp = None

    def _check(self) -> bool:
        """Record why the physics gave up (``failure``), if it did: NaN, or the meat out of the world."""
        if self.failure is None:
            pos, _ = pb.getBasePositionAndOrientation(self.meat, physicsClientId=self.cid)
            vel, ang = pb.getBaseVelocity(self.meat, physicsClientId=self.cid)
            q = self.joint_positions()
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.all(np.isfinite(ang))
                    and np.all(np.isfinite(q))):
                self.failure = "the simulation exploded (NaN in the state)"
            elif np.linalg.norm(pos) > WORLD_RADIUS or pos[2] < FLOOR_Z - 0.1:
                self.failure = f"the meat left the world (at {np.round(pos, 2).tolist()} m)"
        return self.failure is None

    def move(self, target):
        """Track the TCP ``target`` for one env step: IK from the last command, then :meth:`track`. Returns
        (the TCP of the measured joints, info: ``contact``, ``tracking_error`` m - measured TCP to
        ``target`` -, ``ik_error`` m, ``grasped``, ``failure``)."""
        target = np.asarray(target, dtype=float)
        if self.failure is not None:                    # the physics gave up: hold still, report it
            return self.hanging_point(self.q), self._info(target, [], 0.0)
        q_goal, ik_err = self.solve(target, self.q_cmd)
        hits = self.track(q_goal)
        return self.hanging_point(self.q), self._info(target, hits, ik_err)

    def track(self, q_goal) -> list:
        """One env step of the motors: the joint targets ramped from the last command to ``q_goal`` over the
        substeps (the ramp's speed at most the velocity limit), followed by POSITION_CONTROL at 240 Hz; the
        joints then read back (``self.q``). Returns the contacts at the end of the step."""
        n, dt = self.substeps, 1.0 / SIM_HZ
        dq = np.clip(np.asarray(q_goal, dtype=float) - self.q_cmd, -self.velocity * n * dt, self.velocity * n * dt)
        q_from, hits = self.q_cmd, []
        for k in range(1, n + 1):
            self._hold(q_from + dq * (k / n), dq / (n * dt))
            pb.stepSimulation(physicsClientId=self.cid)
            if self.grasp is None:
                self.try_grasp()
        self.q_cmd = q_from + dq
        if self._check():
            hits = self.touching()
            self.q = self.joint_positions()
        if hits:
            self.contact_steps += 1
        return hits

    def _info(self, target, hits, ik_err) -> dict:
        tcp = self.hanging_point(self.q)
        return {"contact": bool(hits), "contact_pairs": hits, "ik_error": float(ik_err),
                "tracking_error": float(np.linalg.norm(tcp - target)), "grasped": self.grasp is not None,
                "failure": self.failure}

    def touching(self) -> list[tuple[str, str]]:
        """The contacts now, as (what, with what): the arm with anything, the meat with anything but the block
        it lies on and the tool holding it."""
        pb.performCollisionDetection(physicsClientId=self.cid)
        names = {self.robot: "robot", self.meat: "meat", **{v: k for k, v in self.scene.items()}}
        out = []
        for body, label in ((self.robot, "arm"), (self.meat, "meat")):
            for c in pb.getContactPoints(bodyA=body, physicsClientId=self.cid):
                other = names.get(c[2], str(c[2]))
                if c[8] > 0.0 or (label == "meat" and other in ("block", "robot")) or (label, other) == ("arm", "meat"):
                    continue
                out.append((label if label == "meat" else f"arm link {c[3]}", "tree" if other == "rack" else other))
        return sorted(set(out))

    def settle(self, seconds: float = SETTLE_SECONDS) -> None:
        """Run the simulation for ``seconds`` with the arm holding still (checked every 0.1 s)."""
        self._hold(self.q_cmd)
        chunk = max(1, SIM_HZ // 10)
        for _ in range(int(round(seconds * SIM_HZ / chunk))):
            for _ in range(chunk):
                pb.stepSimulation(physicsClientId=self.cid)
            if not self._check():
                return

    # -- the success test -------------------------------------------------------------------------------
    def hook_line(self) -> np.ndarray:
        """The goal hook's centre line as a polyline (3, 3): the bar from the post to the tip's foot, then up
        the upturned tip to the goal."""
        tree = self.tree
        tips = tree.hook_tips()
        foot = self.goal_tip - [0.0, 0.0, PIN_HEIGHT]
        k = int(np.argmin(np.linalg.norm(tips - foot, axis=1)))
        out = (tips[k, :2] - tree.position) / np.linalg.norm(tips[k, :2] - tree.position)
        root = np.array([*(np.asarray(tree.position) + tree.post_radius * out), foot[2]])
        return np.stack([root, foot, self.goal_tip])

    def loop_on_hook(self) -> bool:
        """Rule 1 of the module docstring: a segment of :meth:`hook_line` crosses the loop's mid-plane inside
        the hole, in the meat's frame (origin at the slice's centre, z normal to it)."""
        pos, orn = pb.getBasePositionAndOrientation(self.meat, physicsClientId=self.cid)
        R = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        line = (self.hook_line() - pos) @ R                          # p_meat = R^T (p - pos), row by row
        h = self.meat_shape.hole / 2
        for a, b in zip(line[:-1], line[1:]):
            if a[2] * b[2] > 0 or a[2] == b[2]:                      # both ends on one side of the plane
                continue
            x, y = a[:2] + a[2] / (a[2] - b[2]) * (b[:2] - a[:2])    # where the segment crosses z = 0
            if abs(x) < h and abs(y) < h:
                return True
        return False

    def meat_speed(self) -> float:
        """An upper bound on the speed of the meat's fastest point: |v_com| + |omega| r (m/s)."""
        vel, ang = pb.getBaseVelocity(self.meat, physicsClientId=self.cid)
        return float(np.linalg.norm(vel) + np.linalg.norm(ang) * self.meat_shape.half_diagonal)

    def outcome(self) -> dict:
        """The physical success test (module docstring) now: ``physical_success`` and ``reason`` (None on
        success, else the first rule broken), with the measures behind it."""
        if self.failure is not None:
            return {"physical_success": False, "reason": self.failure, "meat_speed": float("nan"),
                    "meat_position": [float("nan")] * 3}
        pb.performCollisionDetection(physicsClientId=self.cid)
        on = [key for key in ("table", "floor", "block")
              if pb.getContactPoints(bodyA=self.meat, bodyB=self.scene[key], physicsClientId=self.cid)]
        speed = self.meat_speed()
        pos = np.array(pb.getBasePositionAndOrientation(self.meat, physicsClientId=self.cid)[0])
        reason = None
        if on:
            reason = f"the meat is on the {on[0]}, not on the hook"
        elif not self.loop_on_hook():
            reason = "the loop is not on the hook (the hook does not pass through it)"
        elif speed >= REST_SPEED:
            reason = f"the meat still moves ({100 * speed:.1f} cm/s)"
        return {"physical_success": reason is None, "reason": reason, "meat_speed": speed,
                "meat_position": pos.tolist()}

    def render(self, tcp, goal, width: int = 320, height: int = 240) -> np.ndarray:
        view = pb.computeViewMatrix([0.75, 1.45, 0.95], [-0.35, 0.3, 0.2], [0, 0, 1], physicsClientId=self.cid)
        proj = pb.computeProjectionMatrixFOV(55, width / height, 0.05, 6.0, physicsClientId=self.cid)
        img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.cid)
        return np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)[..., :3].copy()


class PhysicalMeatHookEnv(MeatHookEnv):
    """The meat-hook task (observation, action, reward, the kinematic success test of
    :mod:`~irl_course.robot.envs.meat_hook_task`) on :class:`PhysicalMeatHookUR5`: the observation is built
    from the TCP of the measured joints. An episode whose physics gives up is truncated
    (``info["failure"]``). :meth:`finish` releases the meat, lets it settle and returns the physical
    outcome."""

    def __init__(self, *, viapoints=2, weights=None, random_start: bool = True, demonstrations=None,
                 max_steps: int = MAX_STEPS, meat: LoopedMeat = LoopedMeat(), step_seconds: float = STEP_SECONDS,
                 gui: bool = False, render_mode: str | None = None):
        task = MeatHookTask(viapoints, weights=weights, demonstrations=demonstrations, random_start=random_start,
                            max_steps=max_steps)
        robot = PhysicalMeatHookUR5(task.workspace, goal=task.goal, meat=meat, step_seconds=step_seconds, gui=gui)
        super().__init__(robot, task, render_mode=render_mode)

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        if info.get("failure"):
            truncated = not terminated
        return obs, reward, terminated, truncated, info

    def finish(self, seconds: float = SETTLE_SECONDS) -> dict:
        """Release the meat, run ``seconds`` of physics, and test where it is (:meth:`PhysicalMeatHookUR5.outcome`)."""
        self.robot.release()
        self.robot.settle(seconds)
        return self.robot.outcome()


class PhysicalJointMeatHookEnv(UR5MeatHookJointEnv):
    """``UR5MeatHookJoint-v0`` (its task, joint actions and observation) on :class:`PhysicalMeatHookUR5`: each
    joint move is a target the motors track for one env step (:meth:`PhysicalMeatHookUR5.track`, no IK),
    and the TCP is the forward kinematics of the measured joints. The actions add to the commanded joints
    (which the joint observation holds); ``info["tracking_error"]`` is the commanded TCP to the measured one."""

    def __init__(self, *, viapoints=2, weights=None, random_start: bool = True, demonstrations=None,
                 max_steps: int = MAX_STEPS, joint_observation: bool = False, meat: LoopedMeat = LoopedMeat(),
                 step_seconds: float = STEP_SECONDS, gui: bool = False):
        super().__init__(viapoints=viapoints, weights=weights, random_start=random_start,
                         demonstrations=demonstrations, max_steps=max_steps, joint_observation=joint_observation)
        self.robot = PhysicalMeatHookUR5(self.task.workspace, goal=self.task.goal, meat=meat,
                                         step_seconds=step_seconds, gui=gui)

    def _place(self, start) -> np.ndarray:
        self.robot.reset(start, self.task.goal)
        return self.robot.q.copy()

    def _move(self, q, reset: bool = False) -> tuple[np.ndarray, dict]:
        robot = self.robot
        if reset:
            return robot.hanging_point(robot.q), {}
        hits = robot.track(q) if robot.failure is None else []
        tcp = robot.hanging_point(robot.q)
        return tcp, {"contact": bool(hits), "contact_pairs": hits, "grasped": robot.grasp is not None,
                     "tracking_error": float(np.linalg.norm(tcp - hanging_point(q)[0])), "failure": robot.failure}

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        if info.get("failure"):
            truncated = not terminated
        return obs, reward, terminated, truncated, info

    finish = PhysicalMeatHookEnv.finish

    def close(self):
        self.robot.close()


# -- one episode -----------------------------------------------------------------------------------------
def physical_episode(path_or_policy, start=None, *, viapoints=2,
                     env: PhysicalMeatHookEnv | PhysicalJointMeatHookEnv | None = None,
                     settle_seconds: float = SETTLE_SECONDS, disturb=None, keep_path: bool = False,
                     record_every: int = 0) -> dict:
    """One physical episode: the UR5 picks the meat at ``start``, tracks a TCP path (T, 3) - each next point
    one env step, :class:`~irl_course.robot.envs.meat_hook_env.ExpertReplay` - or runs an ``obs -> action``
    policy, releases the meat at the path's end or the episode's (success or 75 steps), and
    ``settle_seconds`` later tests it (:meth:`PhysicalMeatHookUR5.outcome`).

    ``start``: default the path's first point (or, for a policy, the human mean); a start outside the
    workspace raises ``ValueError``. ``env``: a :class:`PhysicalMeatHookEnv` to reuse (default: a new one,
    closed after), or a :class:`PhysicalJointMeatHookEnv` for a joint-space policy. ``disturb(robot, t)``, if given, is called after every env step (tests use it to break
    the physics). Returns ``physical_success``, ``reason`` (None on success), ``kinematic_success`` (the
    task's own test on the measured TCP), ``tracking_error_mm`` (mean over steps of |commanded - measured
    TCP| at the end of each step), ``max_tracking_error_mm``, ``contacts`` (steps with a contact), ``grasped``,
    ``steps``, ``final_distance`` (m, TCP to the tip at the release), ``sim_seconds``, ``seconds`` (wall
    clock), ``meat_position``; with ``keep_path``, the measured TCP path under ``tcp_path``; with
    ``record_every`` = k > 0, ``frames``: an RGB image (``env.render``) every k env steps and every k / 10 s
    of the settling (the material of an animation).
    A physics that explodes is a failure with its reason, not an exception."""
    import time

    from irl_course.robot.envs.meat_hook_env import ExpertReplay
    from irl_course.robot.envs.meat_hook_task import check_paths

    own = env is None
    env = PhysicalMeatHookEnv(viapoints=viapoints) if own else env
    try:
        ws = env.task.workspace
        if callable(path_or_policy):
            policy, n_steps = path_or_policy, env.task.max_steps
            start = env.task.spread.mean if start is None else start
        elif not isinstance(env, PhysicalMeatHookEnv):
            raise ValueError("a TCP path is tracked in TCP steps: use a PhysicalMeatHookEnv, not a joint-space env")
        else:
            path = check_paths([path_or_policy], workspace=ws)[0]
            policy, n_steps = ExpertReplay(path, env.task.max_steps), len(path) - 1
            start = ws.project(path[0]) if start is None else start
        start = env.task.check_point(start, "start")
        t0 = time.perf_counter()
        obs, info = env.reset(options={"start": start})
        if hasattr(policy, "reset"):
            policy.reset()
        tcp, errors, done, trunc = [env.tcp.copy()], [], False, False
        frames = [env.robot.render(env.tcp, env.task.goal)] if record_every else []
        while not (done or trunc) and env.steps < n_steps:
            obs, _, done, trunc, info = env.step(policy(obs))
            tcp.append(env.tcp.copy())
            errors.append(info["tracking_error"])
            if record_every and env.steps % record_every == 0:
                frames.append(env.robot.render(env.tcp, env.task.goal))
            if disturb is not None:
                disturb(env.robot, env.steps)
                env.robot._check()
            if env.robot.failure:
                break
        grasped = env.robot.grasp is not None
        final_distance = float(np.linalg.norm(env.tcp - env.task.goal))
        if record_every:                       # the settling in slices, a frame after each
            env.robot.release()
            for _ in range(int(round(settle_seconds * 10 / record_every))):
                env.robot.settle(record_every / 10)
                frames.append(env.robot.render(env.tcp, env.task.goal))
            out = env.robot.outcome()
        else:
            out = env.finish(settle_seconds)
        if not grasped and not out["physical_success"] and env.robot.failure is None:
            out["reason"] = "the tool never picked the meat (never within 1 cm of its hanging point)"
        out.update(kinematic_success=bool(done), tracking_error_mm=1e3 * float(np.mean(errors)) if errors else 0.0,
                   max_tracking_error_mm=1e3 * float(np.max(errors)) if errors else 0.0,
                   contacts=int(env.robot.contact_steps), grasped=grasped, steps=int(env.steps),
                   final_distance=final_distance,
                   sim_seconds=env.steps * env.robot.substeps / SIM_HZ + settle_seconds,
                   seconds=time.perf_counter() - t0)
        if keep_path:
            out["tcp_path"] = np.stack(tcp)
        if record_every:
            out["frames"] = frames
        return out
    finally:
        if own:
            env.close()
