"""Pre-train DDPG in the TCP simulation, fine-tune it in PyBullet (thesis §7.4, Figure 7.9).

The thesis proposes to do most of the training in the fast TCP simulation (§7.3), then load the trained
weights into the physics simulation and continue there "with hyper-parameters such that it does not
explicitly take random actions", and only then go to the real robot. It never measured whether this pays
off. This module measures it against training in PyBullet alone, with chapter 05's
:func:`~irl_course.deep.ddpg.ddpg` for both arms:

* :func:`pretrain_finetune` - ``ddpg`` on ``TCPReachContinuous``, then ``ddpg(..., init_from=that)``
  continues the same four networks (actor, critic, both targets) on ``UR5ReachContinuous`` with a fresh
  replay buffer, no uniform-random warm-up and lower exploration noise;
* :func:`train_from_scratch` - ``ddpg`` on ``UR5ReachContinuous`` only.

Both record the success rate (the fraction of evaluation episodes whose final ``info["is_success"]``
is true) and the final distance to the goal through ``ddpg``'s ``eval_info``.

The task: the thesis's start with a **random goal** each episode, success within ``TOLERANCE`` = 0.05 m.
With the thesis's fixed start and goal both simulators are deterministic, so all ten evaluation episodes are
the same episode and the "success rate" can only be 0 or 1; random goals make it a rate and ask the policy
to generalise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from irl_course.deep.ddpg import EVAL_SEED, ACResult, ddpg, eval_env_copies, play_episodes

# Success radius of the study (m). The envs' default is 0.02 m; at that radius this small DDPG (64x64, up to
# 20k TCP steps, measured) gets within ~7 cm on average but rarely inside 2 cm, so a 0.02 m success rate
# stays near 0 for both arms and compares nothing. 0.05 m is the radius used here; pass tolerance=0.02 for
# the thesis's.
TOLERANCE = 0.05


# The study's DDPG settings (everything else is ddpg()'s default): small networks, a short warm-up.
STUDY_DDPG = dict(actor_hidden=(64, 64), critic_hidden=(64, 64), batch_size=128, learning_starts=500,
                  noise_sigma=0.2)
INFO = ("is_success", "distance")


@dataclass
class History:
    """One arm of the study. ``eval_steps`` count env steps in the PyBullet simulator only (the
    pre-trained arm's first entry, at step 0, is the policy straight out of the TCP simulation)."""

    eval_steps: np.ndarray
    success_rate: np.ndarray      # fraction of evaluation episodes ending within the goal tolerance
    mean_return: np.ndarray       # their mean undiscounted return
    final_distance: np.ndarray    # their mean final distance to the goal (m)
    seconds: dict = field(default_factory=dict)   # training wall-clock per simulator (env steps + updates,
                                                  # no evaluations): {"tcp": s, "pybullet": s}
    pretrain: dict = field(default_factory=dict)  # the TCP phase's own evaluation curve (pretrain arm)
    result: ACResult | None = None                # the PyBullet phase's ddpg() result (its networks)

    def steps_to(self, threshold: float = 0.9) -> int | None:
        """The first PyBullet env step at which the success rate is ``>= threshold`` (None if never)."""
        hits = np.flatnonzero(self.success_rate >= threshold)
        return int(self.eval_steps[hits[0]]) if hits.size else None


def make_reach(sim: str, **kwargs) -> gym.Env:
    """The continuous reach task from the thesis's start to a random goal, in ``"tcp"`` or ``"pybullet"``
    (made from its registered id, so ``ddpg`` can make evaluation copies from the spec)."""
    ids = {"tcp": "irl_course/TCPReachContinuous-v0", "pybullet": "irl_course/UR5ReachContinuous-v0"}
    if sim not in ids:
        raise ValueError(f"sim must be 'tcp' or 'pybullet', got {sim!r}")
    return gym.make(ids[sim], **{"random_goal": True, **kwargs})


def curve_of(result: ACResult) -> dict:
    """A ddpg() result's evaluation curve: ``{"steps", "success_rate", "mean_return", "final_distance"}``."""
    h = result.history
    return {"steps": h.eval_steps, "success_rate": h.eval_info["is_success"], "mean_return": h.eval_mean,
            "final_distance": h.eval_info["distance"]}


def evaluate_success(actor, env, *, episodes: int = 10, seed: int = EVAL_SEED) -> tuple[float, float, float]:
    """(success rate, mean return, mean final distance in m) of the deterministic actor over ``episodes``
    episodes with seeds ``seed, seed + 1, ...`` on copies of ``env``: ``ddpg``'s own evaluation
    (:func:`~irl_course.deep.ddpg.play_episodes`); with the default ``seed`` the same goals as every
    evaluation of this study's ``ddpg`` runs, which all pass ``eval_seed=EVAL_SEED``."""
    copies = eval_env_copies(env, episodes)
    try:
        returns, infos = play_episodes(actor, copies, seed=seed)
    finally:
        for e in copies:
            e.close()
    return (float(np.mean([i["is_success"] for i in infos])), float(returns.mean()),
            float(np.mean([i["distance"] for i in infos])))


def pretrain_finetune(*, pretrain_steps: int = 6_000, finetune_steps: int = 4_000, seed: int = 0,
                      tolerance: float = TOLERANCE, finetune_sigma: float = 0.05, eval_every: int = 1_000,
                      eval_episodes: int = 10, **ddpg_kwargs) -> History:
    """Thesis §7.4: DDPG in the TCP simulation for ``pretrain_steps``, then the same networks continue in
    PyBullet for ``finetune_steps`` with no random warm-up and exploration noise ``finetune_sigma``."""
    settings = {**STUDY_DDPG, "eval_every": eval_every, "eval_episodes": eval_episodes, "progress": False,
                "eval_seed": EVAL_SEED, **ddpg_kwargs, "eval_info": INFO}   # every arm judged on the same goals
    tcp, ur5 = make_reach("tcp", tolerance=tolerance), make_reach("pybullet", tolerance=tolerance)
    try:
        pre = ddpg(tcp, total_steps=pretrain_steps, seed=seed, **settings)
        fine = ddpg(ur5, total_steps=finetune_steps, seed=seed + 1, init_from=pre, eval_at_start=True,
                    **{**settings, "learning_starts": 0, "noise_sigma": finetune_sigma})
    finally:
        tcp.close(), ur5.close()
    curve = curve_of(fine)
    return History(curve["steps"], curve["success_rate"], curve["mean_return"], curve["final_distance"],
                   seconds={"tcp": pre.train_seconds, "pybullet": fine.train_seconds}, pretrain=curve_of(pre),
                   result=fine)


def train_from_scratch(*, steps: int = 10_000, seed: int = 0, tolerance: float = TOLERANCE,
                       eval_every: int = 1_000, eval_episodes: int = 10, **ddpg_kwargs) -> History:
    """The baseline: DDPG in PyBullet only, from freshly initialised networks."""
    settings = {**STUDY_DDPG, "eval_every": eval_every, "eval_episodes": eval_episodes, "progress": False,
                "eval_seed": EVAL_SEED, **ddpg_kwargs, "eval_info": INFO}   # every arm judged on the same goals
    ur5 = make_reach("pybullet", tolerance=tolerance)
    try:
        result = ddpg(ur5, total_steps=steps, seed=seed, eval_at_start=True, **settings)
    finally:
        ur5.close()
    curve = curve_of(result)
    return History(curve["steps"], curve["success_rate"], curve["mean_return"], curve["final_distance"],
                   seconds={"tcp": 0.0, "pybullet": result.train_seconds}, result=result)
