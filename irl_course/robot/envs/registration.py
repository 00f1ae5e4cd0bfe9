"""``register_envs()``: the chapter-10 environments under the ``irl_course/`` namespace (idempotent).

=====================================  =================================================================
id                                     environment
=====================================  =================================================================
``irl_course/TCPReach-v0``             TCP simulation, Discrete(6) moves of 0.02 m (thesis §7.3)
``irl_course/TCPReachContinuous-v0``   TCP simulation, Box([-0.02, 0.02]^3) moves
``irl_course/UR5Reach-v0``             PyBullet UR5 with table, hook rack and floor, Discrete(6)
``irl_course/UR5ReachContinuous-v0``   the same with Box moves
``irl_course/PymunkRack-v0``           the swinging hook rack in the plane (pymunk), Box(2) moves
=====================================  =================================================================

Episodes end inside the envs (100 steps, truncated), so no ``max_episode_steps`` is registered.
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


def register_envs() -> tuple[str, ...]:
    """Register every chapter-10 env with Gymnasium (calling it again changes nothing); returns the ids."""
    for env_id, (entry_point, kwargs) in _ENVS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, kwargs=dict(kwargs))
    return ENV_IDS
