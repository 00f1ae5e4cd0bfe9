"""``register_envs()``: the course's environments under the ``irl_course/`` namespace (idempotent).

=====================================  =================================================================
id                                     environment
=====================================  =================================================================
``irl_course/TCPReach-v0``             TCP simulation, Discrete(6) moves of 0.02 m (thesis §7.3)
``irl_course/TCPReachContinuous-v0``   TCP simulation, Box([-0.02, 0.02]^3) moves
``irl_course/UR5Reach-v0``             PyBullet UR5 with table, hook rack and floor, Discrete(6)
``irl_course/UR5ReachContinuous-v0``   the same with Box moves
``irl_course/PymunkRack-v0``           the swinging hook rack in the plane (pymunk), Box(2) moves
``irl_course/MeatHook-v0``             chapter 11: the meat-hook task (thesis §8.2) in the TCP simulation
``irl_course/UR5MeatHook-v0``          the meat-hook task on the PyBullet UR5 carrying the meat
``irl_course/UR5MeatHookJoint-v0``     the meat-hook task with relative joint-angle actions (thesis §9)
=====================================  =================================================================

``ENV_IDS`` are chapter 10's, ``MEAT_HOOK_ENV_IDS`` chapter 11's (keyword arguments such as
``viapoints=4`` pass through ``gym.make``). Episodes end inside the envs (100 steps for the reach tasks,
200 for the rack, 75 for the meat hook, truncated); the specs say so too (``spec.max_episode_steps``), so a
``TimeLimit`` of the same length sits outside. An env made with another ``max_steps`` needs the same
``max_episode_steps``: ``gym.make(id, max_steps=120, max_episode_steps=120)``.

Importing ``irl_course`` registers them. Gymnasium 1.x has no plugin entry points, so to make an env without
importing the package first name the module in the id: ``gym.make("irl_course:irl_course/MeatHook-v0")``
(Gymnasium imports ``irl_course``, which registers its envs).
"""

from __future__ import annotations

import gymnasium as gym

_ENVS = {
    "irl_course/TCPReach-v0": ("irl_course.robot.envs.tcp_sim:TCPReachEnv", {"continuous": False}),
    "irl_course/TCPReachContinuous-v0": ("irl_course.robot.envs.tcp_sim:TCPReachEnv", {"continuous": True}),
    "irl_course/UR5Reach-v0": ("irl_course.robot.envs.ur5_pybullet:UR5ReachEnv", {"continuous": False}),
    "irl_course/UR5ReachContinuous-v0": ("irl_course.robot.envs.ur5_pybullet:UR5ReachEnv", {"continuous": True}),
    "irl_course/PymunkRack-v0": ("irl_course.robot.envs.pymunk_rack:PymunkRackEnv", {}),
}
ENV_IDS = tuple(_ENVS)
_MEAT_HOOK_ENVS = {
    "irl_course/MeatHook-v0": ("irl_course.robot.envs.meat_hook_env:TCPMeatHookEnv", {}),
    "irl_course/UR5MeatHook-v0": ("irl_course.robot.envs.meat_hook_ur5:UR5MeatHookEnv", {}),
}
MEAT_HOOK_ENV_IDS = tuple(_MEAT_HOOK_ENVS)
# the meat-hook task in joint space (thesis §9's future work): 6 joint moves, not 3 TCP moves
_JOINT_ENVS = {"irl_course/UR5MeatHookJoint-v0": ("irl_course.robot.envs.ur5_joint_env:UR5MeatHookJointEnv", {})}
JOINT_ENV_IDS = tuple(_JOINT_ENVS)
# gym.make_vec(id, num_envs=E, vectorization_mode="vector_entry_point"): E TCP simulations in one numpy step
_VECTOR_ENTRY_POINTS = {"irl_course/MeatHook-v0": "irl_course.robot.envs.meat_hook_env:MeatHookVectorEnv"}


# steps per episode of each env at its defaults (the envs truncate there themselves)
_EPISODE_STEPS = {"irl_course/PymunkRack-v0": 200, "irl_course/MeatHook-v0": 75, "irl_course/UR5MeatHook-v0": 75}


def register_envs() -> tuple[str, ...]:
    """Register every course env with Gymnasium (calling it again changes nothing); returns chapter 10's
    ids (``MEAT_HOOK_ENV_IDS`` holds chapter 11's)."""
    for env_id, (entry_point, kwargs) in {**_ENVS, **_MEAT_HOOK_ENVS, **_JOINT_ENVS}.items():
        if env_id not in gym.registry:
            steps = _EPISODE_STEPS.get(env_id, 100 if "Reach" in env_id else None)
            gym.register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs), max_episode_steps=steps,
                         vector_entry_point=_VECTOR_ENTRY_POINTS.get(env_id))
    return ENV_IDS
