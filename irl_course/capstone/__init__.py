"""Chapter 11's experiments: learning the DMRI meat-hook task from the expert (thesis §5, §8.2-8.3).

The environments are robot parts (:mod:`irl_course.robot.envs.meat_hook_task`, ``meat_hook_env``,
``meat_hook_ur5``); this package is the experiment built on them, one module a job:

* :mod:`~irl_course.capstone.demonstrations` - the expert data: simulated human, VIVE logs, calibration,
  base frame (thesis §6), shipped as an artefact;
* :mod:`~irl_course.capstone.planner` - a trajectory optimiser for a reward w . phi: the optimal-agent
  reference (test-time optimisation with the exact model), not a learner;
* :mod:`~irl_course.capstone.protocol` - how every method is measured: the unseen evaluation starts, the
  rollout, success / Fréchet / DTW against the demonstrations, degenerate-run flags;
* :mod:`~irl_course.capstone.methods` - one module per method family (RL learners, the IRL loops, GAIL,
  imitation baselines, the UR5 stages);
* :mod:`~irl_course.capstone.grid` - one grid cell (``run_cell``), summaries, the table and the CLI;
* :mod:`~irl_course.capstone.held_out` - ``HELD_OUT_TASKS`` (other hooks, wider starts, an obstacle): what a
  learned reward buys over copying paths, measured without new demonstrations;
* :mod:`~irl_course.capstone.physics_stage` - the motor-driven UR5 that picks the meat and hangs it.
"""


def __getattr__(name):  # PEP 562: ``capstone.HELD_OUT_TASKS`` without importing PyBullet until it is asked for
    if name == "HELD_OUT_TASKS":
        from irl_course.capstone.held_out import HELD_OUT_TASKS

        return HELD_OUT_TASKS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
