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
* :mod:`irl_course.robot.envs.meat_hook_task` - the meat-hook task (``MeatHookTask``, the features of Eq. 8.3);
* :mod:`irl_course.robot.envs.meat_hook_env` - ``TCPMeatHookEnv``, the vector env ``MeatHookVectorEnv``, paths
  as ``Trajectories`` and their replay;
* :mod:`irl_course.robot.envs.meat_hook_ur5` - ``UR5MeatHookEnv``, the PyBullet UR5 carrying the meat.
"""
