"""The meat-hook task on the PyBullet UR5 (thesis §7.4, §8.2): ``irl_course/UR5MeatHook-v0``.

:class:`MeatHookUR5` is the robot, :class:`UR5MeatHookEnv` the env. The meat (:class:`Meat`, a 14 x 10 x 6 cm box of 0.5 kg) is a link
fixed to the flange, carried tool-down; the tree (:func:`meat_hook_tree`) stands on the table with its post
at (-0.863, 0.014) m so that the robot-facing hook of its top tier has its tip exactly at the goal, which
is where the demonstrations end (tested). Contacts of the arm or the meat with the tree, the table or the
arm itself are counted (``info["contacts"]``, steps with a contact this episode), undone without a
respawn, and cost ``contact_penalty`` (default 0, so the reward stays ``w . phi``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pybullet as pb

from irl_course.robot.envs.core import Workspace
from irl_course.robot.envs.meat_hook_env import MeatHookEnv
from irl_course.robot.envs.meat_hook_task import GOAL, MAX_STEPS, NOMINAL_START, MeatHookTask
from irl_course.robot.envs.ur5_kinematics import ALPHA, HOME, JOINT_LIMITS, A, D
from irl_course.robot.envs.ur5_pybullet import ChristmasTree, PyBulletUR5


# -- the UR5 in PyBullet: the tree at the goal, the meat at the flange ----------------------------------
def meat_hook_tree(goal=GOAL):
    """The Christmas tree of the meat-hook scene: a post on the table with two tiers of hooks, placed so
    that the top tier's hook that points at the robot has its tip exactly at ``goal`` (the thesis's goal,
    §7.2.2, is the hook: "the top hook of the Christmas tree", §8.2)."""
    z = float(np.asarray(goal, dtype=float)[2])
    return ChristmasTree.with_tip_at(goal, tier=-1, k=0, post_height=z + 0.115,
                                     tiers=((z - 0.2, 0.11), (z, 0.08)))


@dataclass(frozen=True)
class Meat:
    """The piece of meat, a box held under the flange (the gripper between them is drawn, not collided).

    The flange points down; the meat's top face is ``hang_offset`` (3 cm) below the flange, and the centre
    of that top face - not the box's centre, which is another ``size[2] / 2`` lower - is the hanging
    point, the hole the hook goes through, the UR5's tool centre point in this task
    (:meth:`MeatHookUR5.hanging_point`: flange + ``hang_offset`` along the tool axis)."""

    size: tuple = (0.14, 0.10, 0.06)   # m, along the tool's x, y, z
    mass: float = 0.5                  # kg
    hang_offset: float = 0.03          # m below the flange

    def urdf(self) -> str:
        sx, sy, sz = self.size
        h = self.hang_offset
        box = f'<geometry><box size="{sx} {sy} {sz}"/></geometry>'
        at = f'<origin xyz="0 0 {h + sz / 2:.6g}" rpy="0 0 0"/>'
        grip = (f'<visual><origin xyz="0 0 {h / 2:.6g}" rpy="0 0 0"/><geometry><cylinder length="{h}" '
                f'radius="0.02"/></geometry><material name="grip"><color rgba="0.3 0.3 0.3 1"/></material></visual>')
        i = self.mass * (sx**2 + sy**2 + sz**2) / 12
        return (f'<link name="meat"><inertial>{at}<mass value="{self.mass}"/><inertia ixx="{i:.6g}" iyy="{i:.6g}" '
                f'izz="{i:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>'
                f'<visual>{at}{box}<material name="meat"><color rgba="0.85 0.45 0.45 1"/></material></visual>'
                f'{grip}<collision>{at}{box}</collision></link>'
                '<joint name="grip" type="fixed"><parent link="tool0"/><child link="meat"/>'
                '<origin xyz="0 0 0" rpy="0 0 0"/></joint>')


_COS_ALPHA, _SIN_ALPHA, _A, _D = np.cos(ALPHA).tolist(), np.sin(ALPHA).tolist(), A.tolist(), D.tolist()
_DAMPED = 1e-3**2 * np.eye(6)


def tool_frames(q) -> tuple[list, list, list, list]:
    """The frames the IK needs, in plain floats: joint axes z_{i-1} and origins o_{i-1} (i = 1..6, lists of
    6 3-lists), the flange position p and the tool axis r. The product of the DH transforms of
    :mod:`~irl_course.robot.envs.ur5_kinematics` column by column (R Rz(theta_i) Rx(alpha_i), p + R Rz (a_i,
    0, d_i)); the tests check it against ``link_frames`` (3x faster than it for one configuration)."""
    c0, c1, c2, p = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]
    z, o = [], []
    for i in range(6):
        z.append(c2)
        o.append(p)
        ct, st = math.cos(q[i]), math.sin(q[i])
        ca, sa, a, d = _COS_ALPHA[i], _SIN_ALPHA[i], _A[i], _D[i]
        x = [ct * c0[k] + st * c1[k] for k in range(3)]             # R Rz(theta): x and y columns
        y = [ct * c1[k] - st * c0[k] for k in range(3)]
        p = [p[k] + a * x[k] + d * c2[k] for k in range(3)]
        c0, c1, c2 = x, [ca * y[k] + sa * c2[k] for k in range(3)], [ca * c2[k] - sa * y[k] for k in range(3)]
    return z, o, p, c2


def tool_down_ik(target, q0, *, tol: float = 1e-5, angle_tol: float = 1e-4, max_iters: int = 50,
                 limits=JOINT_LIMITS) -> tuple[np.ndarray, list, list, float]:
    """Joint angles that put the flange at ``target`` with the tool axis pointing straight down.

    Five constraints on six joints (the turn about the vertical is left free): damped least squares
    (damping 1e-3) on the stacked error e = [target - p; r x (-z)] (p the flange, r the tool axis) with the
    Jacobian J = [J_v; (I - r r^T) J_w], the angular rows with their component about r removed - that
    component is the free turn: dq = J^T (J J^T + lambda^2 I)^-1 e. Steps clipped to 0.5 rad, joints to
    their limits; no random restarts (a jump to another IK branch would sweep the arm through the scene).
    Returns ``(q, p, r, flange position error in m)`` of the last iterate (p, r as lists)."""
    lo, hi = limits[:, 0].tolist(), limits[:, 1].tolist()
    q = [min(max(v, lo[i]), hi[i]) for i, v in enumerate(np.asarray(q0, dtype=float).tolist())]
    tx, ty, tz = (float(c) for c in target)
    for iteration in range(max_iters + 1):
        z, o, p, r = tool_frames(q)
        e = [tx - p[0], ty - p[1], tz - p[2], -r[1], r[0], 0.0]          # r x (0, 0, -1) = (-r_y, r_x, 0)
        err = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        if (err < tol and e[3] * e[3] + e[4] * e[4] < angle_tol**2) or iteration == max_iters:
            break
        cols = []
        for zi, oi in zip(z, o):                                          # column i of J
            v = (p[0] - oi[0], p[1] - oi[1], p[2] - oi[2])                # joint -> flange
            rz = r[0] * zi[0] + r[1] * zi[1] + r[2] * zi[2]
            cols.append((zi[1] * v[2] - zi[2] * v[1], zi[2] * v[0] - zi[0] * v[2], zi[0] * v[1] - zi[1] * v[0],
                         zi[0] - rz * r[0], zi[1] - rz * r[1], zi[2] - rz * r[2]))   # z x v; (I - r r^T) z
        Jt = np.array(cols)                                               # J^T, (6 joints, 6 rows)
        dq = (Jt @ np.linalg.solve(Jt.T @ Jt + _DAMPED, e)).tolist()
        scale = max(abs(v) for v in dq) / 0.5
        if scale > 1.0:
            dq = [v / scale for v in dq]
        q = [min(max(q[i] + dq[i], lo[i]), hi[i]) for i in range(6)]
    return np.array(q), p, r, err


@lru_cache(maxsize=4)
def _start_configuration(start: tuple, hang_offset: float) -> np.ndarray:
    """A tool-down, elbow-up configuration at ``start`` (the hanging point), reached from HOME in small
    steps so that the solution stays on HOME's IK branch."""
    q = HOME.copy()
    flange = np.array(start) + [0.0, 0.0, hang_offset]
    p0 = np.array(tool_frames(q)[2])
    for s in np.linspace(0.0, 1.0, 41)[1:]:
        q, _, _, err = tool_down_ik(p0 + s * (flange - p0), q, max_iters=100)
    if err > 1e-4:
        raise RuntimeError(f"no tool-down configuration at {np.round(start, 4).tolist()} (IK error {err:.3g} m)")
    q.setflags(write=False)
    return q


class MeatHookUR5(PyBulletUR5):
    """The UR5 of chapter 10 carrying :class:`Meat` in the meat-hook scene: the robot part of
    :class:`UR5MeatHookEnv`.

    * the tree is :func:`meat_hook_tree` (one hook's tip at the goal); the meat is a link fixed to the
      flange (URDF link 7), so PyBullet moves it with the arm and reports its contacts as the arm's;
    * the TCP is the meat's hanging point; every target is solved by :func:`tool_down_ik` (the meat hangs
      below the flange all the way), from the previous joint solution. Along the demonstrations the IK
      error stays below 0.1 mm (tested); towards the workspace's upper rim (high and far out) the arm
      cannot keep the meat hanging down there and stops short, by the ``info["ik_error"]`` it reports;
    * the goal hook is meant to go through the meat, which rigid bodies cannot do, so the meat's contacts
      with that hook are switched off; its contacts with the post, the other hooks and the table, and
      every contact of the arm (itself included), count. On a contact the step is undone: the joints go
      back to the last contact-free state (no respawn, the thesis's §7.2.2 lesson) and ``info["contact"]``
      is True with the pairs in ``info["contact_pairs"]``.
    """

    MEAT_LINK = 7

    def __init__(self, workspace: Workspace, *, goal=GOAL, meat: Meat = Meat(), tree: ChristmasTree | None = None,
                 gui: bool = False, substeps: int = 0, ik_tol: float = 1e-5):
        self.meat = meat
        tree = meat_hook_tree(goal) if tree is None else tree
        super().__init__(workspace, gui=gui, substeps=substeps, ik_tol=ik_tol, tree=tree, tool=meat.urdf())
        self.goal_hook = int(np.argmin(np.linalg.norm(tree.hook_tips() - np.asarray(goal, dtype=float), axis=1)))
        pb.setCollisionFilterPair(self.robot, self.scene["rack"], self.MEAT_LINK, self.goal_hook, 0,
                                  physicsClientId=self.cid)
        self.q_start = np.array(_start_configuration(tuple(float(c) for c in NOMINAL_START), meat.hang_offset))
        self.q, self.q_safe = self.q_start.copy(), self.q_start.copy()
        self._set_joints(self.q)

    def hanging_point(self, q) -> np.ndarray:
        """The meat's hanging point at joints ``q``: flange + hang_offset * tool axis."""
        _, _, p, r = tool_frames(q)
        return np.array(p) + self.meat.hang_offset * np.array(r)

    def solve(self, target, q0) -> tuple[np.ndarray, float]:
        """(q, the hanging point's error in m) for a hanging-point ``target``."""
        tx, ty, tz = (float(c) for c in target)
        h = self.meat.hang_offset
        q, p, r, _ = tool_down_ik((tx, ty, tz + h), q0, tol=self.ik_tol)
        hp = (p[0] + h * r[0], p[1] + h * r[1], p[2] + h * r[2])
        return q, math.sqrt((hp[0] - tx) ** 2 + (hp[1] - ty) ** 2 + (hp[2] - tz) ** 2)

    def contact_pairs(self) -> list[tuple[str, str]]:
        """The contacts now, as (part of the robot, what it touches): "meat" or "arm link i" against "table",
        "tree", "floor" or "robot" (itself)."""
        names = {"rack": "tree"}
        return [("meat" if link == self.MEAT_LINK else f"arm link {link}", names.get(other, other))
                for _, link, other, _ in self.contacts()]

    def reset(self, start, goal):
        q, err = self.solve(start, self.q_start)
        if err > 1e-3:
            raise ValueError(f"the start {np.round(start, 4).tolist()} is unreachable by the UR5 with the meat "
                             f"hanging down (IK error {err:.3g} m)")
        self._set_joints(q)
        hits = self.contact_pairs()
        if hits:
            raise ValueError(f"the start {np.round(start, 4).tolist()} puts the UR5 or the meat in contact: {hits[:3]}")
        self.q, self.q_safe = q, q.copy()
        pb.resetBasePositionAndOrientation(self.goal_marker, list(goal), [0, 0, 0, 1], physicsClientId=self.cid)
        return self.hanging_point(q)

    # -- the hooks of PyBulletUR5.move: the hanging point is the TCP, contacts are named pairs ----------------
    def tcp_point(self, q) -> np.ndarray:
        return self.hanging_point(q)

    def touching(self) -> list[tuple[str, str]]:
        return self.contact_pairs()

    def step_info(self, hits, ik_error: float) -> dict:
        return {"contact": bool(hits), "contact_pairs": hits, "ik_error": ik_error}

    def render(self, tcp, goal, width: int = 320, height: int = 240) -> np.ndarray:
        view = pb.computeViewMatrix([0.75, 1.45, 0.95], [-0.35, 0.3, 0.2], [0, 0, 1], physicsClientId=self.cid)
        proj = pb.computeProjectionMatrixFOV(55, width / height, 0.05, 6.0, physicsClientId=self.cid)
        img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.cid)
        return np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)[..., :3].copy()


class UR5MeatHookEnv(MeatHookEnv):
    """``irl_course/UR5MeatHook-v0``: the meat-hook task on the PyBullet UR5 carrying the meat.

    The arguments of :class:`TCPMeatHookEnv`, plus ``contact_penalty`` (0: the reward stays w . phi),
    ``substeps`` (dynamics steps per env step, 0), ``meat`` (:class:`Meat`), ``tree`` (default: placed
    at the goal by :func:`meat_hook_tree`) and ``gui``. Starts in contact are drawn again (up to 20 times)."""

    def __init__(self, *, viapoints=2, weights=None, random_start: bool = True, demonstrations=None,
                 max_steps: int = MAX_STEPS, contact_penalty: float = 0.0, substeps: int = 0, meat: Meat = Meat(),
                 tree: ChristmasTree | None = None, gui: bool = False, render_mode: str | None = None):
        task = MeatHookTask(viapoints, weights=weights, demonstrations=demonstrations, random_start=random_start,
                            max_steps=max_steps)
        robot = MeatHookUR5(task.workspace, goal=task.goal, meat=meat, tree=tree, gui=gui, substeps=substeps)
        super().__init__(robot, task, contact_penalty=contact_penalty, render_mode=render_mode)

    @property
    def tree(self) -> ChristmasTree:
        return self.robot.tree

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        for attempt in range(20):
            try:
                return super().reset(seed=seed if attempt == 0 else None, options=options)
            except ValueError:
                if options and "start" in options:
                    raise
        raise RuntimeError("no contact-free start found in 20 draws")
