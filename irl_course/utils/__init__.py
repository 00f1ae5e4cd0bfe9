"""Shared helpers used by every chapter: run modes, seeding, devices, progress bars and plots.

Each helper lives in a module of its own so that a reader can open the one they need:

=================  ==========================================================
``runmode``        quick vs. full budgets (the ``IRL_COURSE_QUICK`` variable)
``seeding``        ``seed_everything`` and the pattern for seeding Gymnasium
``device``         ``resolve_device("auto")`` for torch code
``progress``       tqdm progress bars that stay silent when nobody is watching
``plotting``       the course's matplotlib house style and figure saving
``envs``           ``make_env`` (id, factory or instance), ``rollout``, the evaluation seeds
``history``        ``TrainingHistory``: the one record every deep-RL / GAIL trainer returns
``stats``          ``bootstrap_ci``: percentile-bootstrap intervals (scipy.stats.bootstrap), the IQM
``tables``         ``markdown_table``: the one markdown-table formatter
``cli``            ``program_name``: what the command line calls itself
``atomic``         whole-file writes that an interruption cannot leave half done
``validation``     the checks every entry point runs on its numbers (one-line errors)
=================  ==========================================================
"""

from irl_course.utils.device import resolve_device
from irl_course.utils.envs import Episode, evaluate_policy, make_env, rollout
from irl_course.utils.history import TrainingHistory
from irl_course.utils.progress import progress
from irl_course.utils.runmode import QUICK_ENV_VAR, budget, quick_mode
from irl_course.utils.seeding import seed_everything

__all__ = [
    "QUICK_ENV_VAR",
    "Episode",
    "TrainingHistory",
    "budget",
    "evaluate_policy",
    "make_env",
    "progress",
    "quick_mode",
    "resolve_device",
    "rollout",
    "seed_everything",
]
