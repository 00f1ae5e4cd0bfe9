"""One module per family of chapter 11's methods; :func:`irl_course.capstone.grid.run_cell` dispatches to them.

* :mod:`~irl_course.capstone.methods.planner` - ``rl_planner``: a reward solved by the trajectory optimiser;
* :mod:`~irl_course.capstone.methods.ddpg` - ``rl_ddpg``: DDPG as the thesis ran it (and its solver for Algorithm 7);
* :mod:`~irl_course.capstone.methods.ppo` - ``rl_ppo``: PPO configured as an RL engineer would;
* :mod:`~irl_course.capstone.methods.irl_loop` - LP IRL and apprenticeship learning with a solver in the loop;
* :mod:`~irl_course.capstone.methods.gail` - GAIL, continuous or discretised (thesis §8.3);
* :mod:`~irl_course.capstone.methods.imitation` - behaviour cloning and the ProMP;
* :mod:`~irl_course.capstone.methods.transfer` - TCP results on the PyBullet UR5 (replay, fine-tuning).
"""
