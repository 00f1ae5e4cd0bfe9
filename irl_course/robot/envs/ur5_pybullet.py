"""The UR5 reach task in PyBullet: ``irl_course/UR5Reach-v0`` and ``irl_course/UR5ReachContinuous-v0``.

This is the course's stand-in for the thesis's Gazebo + MoveIt simulation (thesis §7.2): the same task,
actions and observation as the TCP simulation (:mod:`~irl_course.robot.envs.core`), but the TCP is moved by
a UR5 whose joints come from inverse kinematics, in a scene with the aluminium table, the "Christmas tree"
hook rack and a floor, and every step checks for self- and environment collisions.

Scene (built from primitives, no third-party meshes; the URDF is generated at run time from the DH table in
:mod:`~irl_course.robot.envs.ur5_kinematics`, with Universal Robots' published link masses):

* URDF link i (i = 1..6, PyBullet link index i - 1) has the frame DH frame (i-1) . Rot_z(q_i); the DH offset
  Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i) becomes the origin of joint i + 1, and a fixed joint adds the
  tool-flange frame (PyBullet link index 6 = DH frame 6). So the numpy FK and PyBullet agree to round-off;
  the tests check 1e-6 m.
* Each link is a cylinder along its DH segments (z by d_i, then x by a_i).
* The table top is the plane z = 0 (the robot's base on it), the floor 0.75 m below, and the hook rack (the
  "Christmas tree", :class:`ChristmasTree`): a post with tiers of hooks. Its pose is a scene parameter
  (``PyBulletUR5(tree=...)``); the reach envs keep it at (0.45, -0.45) m, out of the way of their task, and
  the meat-hook env (:mod:`~irl_course.robot.envs.meat_hook_ur5`) places it so that one hook's tip is the goal.

A step: target = TCP + action (clipped into the workspace) -> damped-least-squares IK from the previous joint
solution (error <= 1e-5 m where reachable; ``info["ik_error"]``) -> the joints are set to the solution (a
kinematic "jump", as the thesis's fast reset did in Gazebo, §7.2.1) -> ``performCollisionDetection`` ->
contacts with the robot (self or scene) are reported in ``info["collision"]``/``info["contacts"]``, the reward
gets ``-collision_penalty`` (default 1) and, instead of respawning the robot (the thesis's Gazebo fix that
made time per step grow, §7.2.2), the last collision-free joint state is restored. ``terminate_on_collision``
ends the episode instead. ``substeps`` > 0 additionally runs that many ``stepSimulation`` calls (240 Hz)
holding the joints with position motors, to pay the cost of a dynamics step like a physics sim would.

DIRECT mode by default (``gui=True`` for a window); ``render_mode="rgb_array"`` renders 320 x 240 headless
with the tiny renderer. Each env owns its physics client; ``close()`` disconnects it.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from irl_course.robot.envs.core import MAX_STEPS, STEP_SIZE, ReachEnv, ReachTask, Workspace
from irl_course.robot.envs.ur5_kinematics import (
    ALPHA,
    HOME,
    JOINT_LIMITS,
    LINK_MASSES,
    A,
    D,
    inverse_kinematics,
    tcp_position,
)

LINK_RADII = (0.06, 0.05, 0.04, 0.035, 0.035, 0.035)
RACK_POSITION = np.array([0.45, -0.45])
TABLE_HALF = (0.9, 0.9, 0.375)
FLOOR_Z = -0.75


def _rpy_of_rx(alpha: float) -> str:
    return f"{alpha:.17g} 0 0"


def _cylinder(xyz, rpy, length, radius, colour):
    geom = f'<geometry><cylinder length="{length:.17g}" radius="{radius}"/></geometry>'
    origin = f'<origin xyz="{xyz}" rpy="{rpy}"/>'
    return (f'<visual>{origin}{geom}<material name="m{colour}"><color rgba="{colour}"/></material></visual>'
            f'<collision>{origin}{geom}</collision>')


def _inertial(mass, xyz="0 0 0", size=0.05):
    i = mass * size**2 / 6
    return (f'<inertial><origin xyz="{xyz}" rpy="0 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{i:.6g}" iyy="{i:.6g}" izz="{i:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>')


def ur5_urdf(tool: str = "") -> str:
    """The UR5 as a URDF string, generated from the DH table (see the module docstring). ``tool`` is extra
    URDF (links and the joints that fix them to ``tool0``, the flange) inserted before ``</robot>``."""
    grey, blue = "0.7 0.7 0.72 1", "0.25 0.45 0.75 1"
    parts = ['<?xml version="1.0"?>', '<robot name="ur5_dh">']
    parts.append('<link name="base_link">' + _inertial(LINK_MASSES[0], "0 0 0.01")
                 + _cylinder("0 0 0.01", "0 0 0", 0.02, 0.075, grey) + "</link>")
    for i in range(6):
        d, a, r = D[i], A[i], LINK_RADII[i]
        body = ""
        if d > 0:  # the z segment of link i + 1
            body += _cylinder(f"0 0 {d / 2:.17g}", "0 0 0", d, r, blue if i % 2 else grey)
        if a != 0:  # the x segment
            body += _cylinder(f"{a / 2:.17g} 0 {d:.17g}", f"0 {np.pi / 2:.17g} 0", abs(a), r, grey)
        com = f"{a / 2:.6g} 0 {d / 2:.6g}"
        parts.append(f'<link name="link{i + 1}">' + _inertial(LINK_MASSES[i + 1], com) + body + "</link>")
        if i == 0:
            origin = '<origin xyz="0 0 0" rpy="0 0 0"/>'
        else:  # joint i + 1 sits at DH frame i = link i's frame . Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i)
            origin = f'<origin xyz="{A[i - 1]:.17g} 0 {D[i - 1]:.17g}" rpy="{_rpy_of_rx(ALPHA[i - 1])}"/>'
        parent = "base_link" if i == 0 else f"link{i}"
        lo, hi = JOINT_LIMITS[i]
        parts.append(f'<joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/>'
                     f'<child link="link{i + 1}"/>{origin}<axis xyz="0 0 1"/>'
                     f'<limit lower="{lo:.17g}" upper="{hi:.17g}" effort="150" velocity="3.15"/></joint>')
    parts.append('<link name="tool0">' + _inertial(0.001) + "</link>")
    parts.append(f'<joint name="flange" type="fixed"><parent link="link6"/><child link="tool0"/>'
                 f'<origin xyz="{A[5]:.17g} 0 {D[5]:.17g}" rpy="{_rpy_of_rx(ALPHA[5])}"/></joint>')
    if tool:
        parts.append(tool)
    parts.append("</robot>")
    return "\n".join(parts)


@dataclass(frozen=True)
class ChristmasTree:
    """The hook rack (the DMRI "Christmas tree", thesis §4.6 Fig. 4.4b and §6.1 Fig. 6.4): a vertical post
    standing on the table top with tiers of horizontal hooks, shorter towards the top.

    ``position`` is the post's axis (x, y) in the robot base frame (m); ``yaw`` (rad) turns every hook about
    it. ``tiers`` lists (height of the hooks above the table, half length of a hook) per tier; each tier has
    ``hooks_per_tier`` hooks spread evenly, tier i turned by i pi / 4 against the one below. Hook ``(tier,
    k)`` is link ``tier * hooks_per_tier + k`` of the rack body, and its tip (:meth:`hook_tips`) is the
    outer end of its centre line. The defaults are the reach envs' rack of chapter 10.
    """

    position: tuple = (float(RACK_POSITION[0]), float(RACK_POSITION[1]))
    yaw: float = 0.0
    post_height: float = 0.9
    post_radius: float = 0.02
    tiers: tuple = ((0.25, 0.12), (0.45, 0.09), (0.65, 0.06))
    hooks_per_tier: int = 4
    hook_half_width: float = 0.006

    def hook_angle(self, tier: int, k: int) -> float:
        """Direction (rad, about z) in which hook ``(tier, k)`` points away from the post."""
        return k * 2 * np.pi / self.hooks_per_tier + tier * np.pi / 4 + self.yaw

    def hook_tips(self) -> np.ndarray:
        """The tip of every hook, (n_hooks, 3) in the base frame, in link order."""
        tips = []
        for tier, (z, half_len) in enumerate(self.tiers):
            for k in range(self.hooks_per_tier):
                ang = self.hook_angle(tier, k)
                reach = self.post_radius + 2 * half_len
                tips.append([self.position[0] + reach * np.cos(ang), self.position[1] + reach * np.sin(ang), z])
        return np.array(tips)

    @classmethod
    def with_tip_at(cls, tip, *, tier: int = -1, k: int = 0, facing=(0.0, 0.0), **geometry) -> "ChristmasTree":
        """The tree (``geometry``: the other fields) placed so that hook ``(tier, k)`` has its tip at ``tip``
        and points towards the point ``facing`` (x, y), by default the robot's base axis."""
        shape = cls(**geometry)
        tier = tier % len(shape.tiers)
        z, half_len = shape.tiers[tier]
        tip = np.asarray(tip, dtype=float)
        if abs(tip[2] - z) > 1e-12:
            raise ValueError(f"hook tier {tier} is at z = {z} m but the tip should be at z = {tip[2]:.4f} m; "
                             "give tiers whose height matches the tip")
        towards = np.asarray(facing, dtype=float) - tip[:2]
        ang = float(np.arctan2(towards[1], towards[0]))
        reach = shape.post_radius + 2 * half_len
        post = tip[:2] - reach * np.array([np.cos(ang), np.sin(ang)])
        yaw = ang - (k * 2 * np.pi / shape.hooks_per_tier + tier * np.pi / 4)
        return cls(position=(float(post[0]), float(post[1])), yaw=float(yaw), **geometry)

    def build(self, cid: int) -> int:
        """Create the rack in PyBullet client ``cid`` (static: mass 0); returns its body id."""
        post_h = self.post_height
        shapes, visuals, positions = [], [], []
        brown = [0.45, 0.35, 0.25, 1]
        post = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=self.post_radius, height=post_h, physicsClientId=cid)
        post_v = pb.createVisualShape(pb.GEOM_CYLINDER, radius=self.post_radius, length=post_h, rgbaColor=brown,
                                      physicsClientId=cid)
        for tier, (z, half_len) in enumerate(self.tiers):
            for k in range(self.hooks_per_tier):
                ang = self.hook_angle(tier, k)
                he = [half_len, self.hook_half_width, self.hook_half_width]
                shapes.append(pb.createCollisionShape(pb.GEOM_BOX, halfExtents=he, physicsClientId=cid))
                visuals.append(pb.createVisualShape(pb.GEOM_BOX, halfExtents=he, rgbaColor=[0.8, 0.8, 0.85, 1],
                                                    physicsClientId=cid))
                centre = half_len + self.post_radius
                positions.append(([np.cos(ang) * centre, np.sin(ang) * centre, z - post_h / 2],
                                  pb.getQuaternionFromEuler([0, 0, ang])))
        n = len(shapes)
        return pb.createMultiBody(
            0, post, post_v, [self.position[0], self.position[1], post_h / 2],
            linkMasses=[0] * n, linkCollisionShapeIndices=shapes, linkVisualShapeIndices=visuals,
            linkPositions=[p for p, _ in positions], linkOrientations=[o for _, o in positions],
            linkInertialFramePositions=[[0, 0, 0]] * n, linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
            linkParentIndices=[0] * n, linkJointTypes=[pb.JOINT_FIXED] * n, linkJointAxis=[[0, 0, 1]] * n,
            physicsClientId=cid)


class PyBulletUR5:
    """The UR5 and its scene in one PyBullet client: the robot part of :class:`UR5ReachEnv`.

    ``tree`` places the hook rack (default: the reach envs' :class:`ChristmasTree`); ``tool`` is extra URDF
    fixed to the flange (see :func:`ur5_urdf`), e.g. the meat of the meat-hook task."""

    def __init__(self, workspace: Workspace, *, gui: bool = False, substeps: int = 0, ik_tol: float = 1e-5,
                 tree: ChristmasTree | None = None, tool: str = ""):
        self.workspace, self.substeps, self.ik_tol = workspace, int(substeps), ik_tol
        self.tree = ChristmasTree() if tree is None else tree
        self.cid = pb.connect(pb.GUI if gui else pb.DIRECT)
        cid = self.cid
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        fd, path = tempfile.mkstemp(suffix=".urdf")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(ur5_urdf(tool))
            flags = pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
            self.robot = pb.loadURDF(path, [0, 0, 0], useFixedBase=True, flags=flags, physicsClientId=cid)
        finally:
            os.remove(path)
        self.scene = self._build_scene()
        for link in (-1, 0):  # the base and shoulder stand on the table: not a collision
            pb.setCollisionFilterPair(self.robot, self.scene["table"], link, -1, 0, physicsClientId=cid)
        self.goal_marker = pb.createMultiBody(
            baseVisualShapeIndex=pb.createVisualShape(pb.GEOM_SPHERE, radius=0.02, rgbaColor=[0.4, 0.4, 0.4, 0.8],
                                                      physicsClientId=cid), physicsClientId=cid)
        self.q = HOME.copy()
        self.q_safe = HOME.copy()
        self._set_joints(self.q)

    def _build_scene(self) -> dict:
        cid = self.cid
        box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=TABLE_HALF, physicsClientId=cid)
        box_v = pb.createVisualShape(pb.GEOM_BOX, halfExtents=TABLE_HALF, rgbaColor=[0.78, 0.8, 0.82, 1],
                                     physicsClientId=cid)
        table = pb.createMultiBody(0, box, box_v, [0, 0, -TABLE_HALF[2] - 1e-3], physicsClientId=cid)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
        floor = pb.createMultiBody(0, plane, -1, [0, 0, FLOOR_Z], physicsClientId=cid)
        rack = self.tree.build(cid)  # the "Christmas tree": a post and tiers of hooks
        return {"table": table, "floor": floor, "rack": rack}

    # -- joints, poses, contacts ------------------------------------------------------------------------
    def _set_joints(self, q) -> None:
        for j in range(6):
            pb.resetJointState(self.robot, j, float(q[j]), 0.0, physicsClientId=self.cid)

    def joint_positions(self) -> np.ndarray:
        return np.array([s[0] for s in pb.getJointStates(self.robot, range(6), physicsClientId=self.cid)])

    def link_positions(self) -> np.ndarray:
        """PyBullet's world positions of the 7 link frames (6 joints + flange), shape (7, 3)."""
        states = pb.getLinkStates(self.robot, range(7), computeForwardKinematics=True, physicsClientId=self.cid)
        return np.array([s[4] for s in states])

    def flange_orientation(self) -> np.ndarray:
        """The flange rotation matrix (3, 3) from PyBullet."""
        quat = pb.getLinkState(self.robot, 6, computeForwardKinematics=True, physicsClientId=self.cid)[5]
        return np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)

    def contacts(self) -> list[tuple[str, int, str, int]]:
        """Penetrating contacts of the robot: (robot, link, other body, other link); self-contacts included."""
        pb.performCollisionDetection(physicsClientId=self.cid)
        names = {self.robot: "robot", **{v: k for k, v in self.scene.items()}}
        out = []
        for c in pb.getContactPoints(bodyA=self.robot, physicsClientId=self.cid):
            if c[8] <= 0.0:
                out.append(("robot", c[3], names.get(c[2], str(c[2])), c[4]))
        return out

    # -- the robot interface of ReachEnv ---------------------------------------------------------------
    def solve(self, target, q0) -> tuple[np.ndarray, float]:
        return inverse_kinematics(target, q0, tol=self.ik_tol)

    def reset(self, start, goal):
        q, err = self.solve(start, HOME)
        if err > 1e-3:
            raise ValueError(f"the start {np.round(start, 4).tolist()} is unreachable by the UR5 "
                             f"(IK error {err:.3g} m)")
        _, gerr = self.solve(goal, q)
        if gerr > 1e-3:
            raise ValueError(f"the goal {np.round(goal, 4).tolist()} is unreachable by the UR5 (IK error {gerr:.3g} m)")
        self._set_joints(q)
        hits = self.contacts()
        if hits:
            raise ValueError(f"the start {np.round(start, 4).tolist()} puts the UR5 in collision: {hits[:3]}")
        self.q, self.q_safe = q, q.copy()
        pb.resetBasePositionAndOrientation(self.goal_marker, list(goal), [0, 0, 0, 1], physicsClientId=self.cid)
        return tcp_position(q)

    def move(self, target):
        """Solve the IK for ``target``, set the joints (and with ``substeps``, let the position controller
        settle), then undo the step on a contact. Subclasses change what the TCP is (:meth:`tcp_point`), what
        counts as a contact (:meth:`touching`) and how it is reported (:meth:`step_info`)."""
        q, err = self.solve(target, self.q)
        self._set_joints(q)
        if self.substeps:
            pb.setJointMotorControlArray(self.robot, range(6), pb.POSITION_CONTROL, targetPositions=list(q),
                                         physicsClientId=self.cid)
            for _ in range(self.substeps):
                pb.stepSimulation(physicsClientId=self.cid)
            q = self.joint_positions()
        hits = self.touching()
        if hits:  # recover: back to the last collision-free joint state (no respawn)
            q = self.q_safe.copy()
            self._set_joints(q)
        else:
            self.q_safe = q.copy()
        self.q = q
        return self.tcp_point(q), self.step_info(hits, err)

    def tcp_point(self, q) -> np.ndarray:
        """The point the env moves, at joints ``q``: the tool centre point."""
        return tcp_position(q)

    def touching(self) -> list:
        """The contacts that undo a step."""
        return self.contacts()

    def step_info(self, hits, ik_error: float) -> dict:
        return {"collision": bool(hits), "contacts": hits, "ik_error": ik_error}

    def render(self, tcp, goal, width: int = 320, height: int = 240) -> np.ndarray:
        view = pb.computeViewMatrix([1.5, 1.3, 1.1], [0.0, 0.0, 0.25], [0, 0, 1], physicsClientId=self.cid)
        proj = pb.computeProjectionMatrixFOV(50, width / height, 0.05, 6.0, physicsClientId=self.cid)
        img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.cid)
        return np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)[..., :3].copy()

    @property
    def cid(self) -> int:
        """The PyBullet client id; a clear error once :meth:`close` has run (it was a TypeError from PyBullet)."""
        if self._cid is None:
            raise RuntimeError("this PyBullet simulation was closed (env.close()); make a new environment to go on")
        return self._cid

    @cid.setter
    def cid(self, value) -> None:
        self._cid = value

    def close(self):
        if getattr(self, "_cid", None) is not None and pb.isConnected(self._cid):
            pb.disconnect(self._cid)
        self._cid = None


class UR5ReachEnv(ReachEnv):
    """The reach task on the PyBullet UR5. Same arguments as ``TCPReachEnv`` plus ``collision_penalty`` (1.0),
    ``terminate_on_collision`` (False), ``substeps`` (0 dynamics steps per env step), ``gui`` (False)."""

    def __init__(self, *, continuous: bool = False, random_start: bool = False, random_goal: bool = False,
                 start=None, goal=None, tolerance: float = 0.02, step_size: float = STEP_SIZE,
                 max_steps: int = MAX_STEPS, collision_penalty: float = 1.0, terminate_on_collision: bool = False,
                 substeps: int = 0, gui: bool = False, render_mode: str | None = None):
        task = ReachTask(random_start=random_start, random_goal=random_goal, tolerance=tolerance)
        if start is not None:
            task.start = task.check_point(start, "start")
        if goal is not None:
            task.goal = task.check_point(goal, "goal")
        robot = PyBulletUR5(task.workspace, gui=gui, substeps=substeps)
        super().__init__(robot, task, continuous=continuous, step_size=step_size, max_steps=max_steps,
                         collision_penalty=collision_penalty, terminate_on_collision=terminate_on_collision,
                         render_mode=render_mode)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if not (self.task.random_start or self.task.random_goal):
            return super().reset(seed=seed, options=options)
        for attempt in range(20):  # random starts may land in the rack: draw again
            try:
                return super().reset(seed=seed if attempt == 0 else None, options=options)
            except ValueError:
                if options and ("start" in options or "goal" in options):
                    raise
        raise RuntimeError("no collision-free random start/goal found in 20 draws")
