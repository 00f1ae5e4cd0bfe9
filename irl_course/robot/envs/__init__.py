"""Chapters 10 and 11: simulation environments for the reach task (thesis chapter 7) and the meat-hook task
(thesis §8.2).

* :mod:`irl_course.robot.envs.ur5_kinematics` - UR5 forward/inverse kinematics from the DH table (numpy);
* :mod:`irl_course.robot.envs.core` - the Sim / Robot / Task split shared by the reach environments;
* :mod:`irl_course.robot.envs.tcp_sim` - the TCP simulation (thesis §7.3), single and batched;
* :mod:`irl_course.robot.envs.ur5_pybullet` - the UR5 in PyBullet with table, hook rack and floor;
* :mod:`irl_course.robot.envs.pymunk_rack` - the swinging hook rack in the plane (pymunk);
* :mod:`irl_course.robot.envs.registration` - ``register_envs()`` for the ``irl_course/`` ids;
* :mod:`irl_course.robot.envs.monitor` - time per step and collisions per episode (the stability test, §7.2.2);
* :mod:`irl_course.robot.envs.transfer` - pre-train in the TCP simulation, fine-tune in PyBullet (§7.4);
* :mod:`irl_course.robot.envs.meat_hook` - the meat-hook task: ``MeatHookTask``, ``TCPMeatHookEnv``,
  ``UR5MeatHookEnv``, ``BatchedTCPMeatHook``, the features of Eq. 8.3 and the expert's demonstrations as
  ``Trajectories``. Its names are importable from here; the module (and PyBullet) loads on first use.
"""

_MEAT_HOOK_NAMES = (
    "MeatHookEnv", "MeatHookTask", "TCPMeatHookEnv", "UR5MeatHookEnv", "BatchedTCPMeatHook", "MeatHookUR5",
    "meat_hook_features", "meat_hook_feature_map", "baseline_weights", "viapoint_set", "expert_paths",
    "demonstrations_to_trajectories", "ExpertReplay", "replay", "meat_hook_tree",
)
__all__ = list(_MEAT_HOOK_NAMES)


def __getattr__(name):  # PEP 562: import meat_hook (and with it pybullet) only when one of its names is used
    if name in _MEAT_HOOK_NAMES:
        from irl_course.robot.envs import meat_hook

        return getattr(meat_hook, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
