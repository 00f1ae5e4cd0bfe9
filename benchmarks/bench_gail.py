"""GAIL against its targets (chapter 07): one JSON line per (case, seed).

Cases (``CASES``):

* ``gail_cartpole_fixed_horizon``: GAIL on CartPole-v1 under FixedHorizon(500), all 25 expert trajectories,
  200k env steps (target: >= 0.9 x expert return within 200k steps in 2 of 3 seeds, < 5 min each);
* ``gail_cartpole_fixed_horizon_10traj``: the same from 10 trajectories;
* ``gail_cartpole_fixed_horizon_state_only``: the first case with D(s, s') instead of D(s, a) (no expert actions);
* ``untrained_d_cartpole_fixed_horizon``: GAIL with a frozen, untrained discriminator (should not learn);
* ``untrained_d_cartpole_variable_length``: frozen untrained D on plain CartPole-v1: the survival bonus alone;
* ``gail_pendulum``: GAIL on Pendulum-v1, 10 expert trajectories, 300k env steps (target: >= 0.8 of the
  way from the random policy's return to the expert's).

Every case is judged by the *greedy* policy on the plain env (CartPole-v1 / Pendulum-v1): a 5-episode
evaluation every ``eval_every`` env steps (10,240 / 12,288). Fields: ``steps_to_target`` (first
evaluation at or above ``target``; null if never), ``final_return`` (20 fresh greedy episodes after
training), ``wall_s`` and ``cpu_s`` (``time.process_time``, the figure that does not depend on how
busy the machine is) for training only, evaluations excluded.

Run: ``.venv/bin/python -m benchmarks gail`` (all cases, seeds 0 1 2), or
``.venv/bin/python benchmarks/bench_gail.py [case ...] [seed ...]``; ``GAIL_STEPS`` overrides the budgets.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import torch

try:
    from benchmarks._common import emit
except ImportError:  # run as a script
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    from benchmarks._common import emit

from irl_course.irl.bc import first_episodes
from irl_course.irl.experts import load_expert
from irl_course.irl.gail import HYPERPARAMETERS, gail
from irl_course.irl.wrappers import fixed_horizon
from irl_course.utils.envs import evaluate_policy


def cartpole_fixed():
    return fixed_horizon("CartPole-v1", 500)


CASES = {  # name: expert, expert trajectories used, training env (factory), train D?, env steps, eval every
    "gail_cartpole_fixed_horizon": dict(expert="cartpole", n_traj=25, env=cartpole_fixed, train_d=True,
                                        steps=200_000, eval_every=10_240),
    "gail_cartpole_fixed_horizon_10traj": dict(expert="cartpole", n_traj=10, env=cartpole_fixed, train_d=True,
                                               steps=200_000, eval_every=10_240),
    "gail_cartpole_fixed_horizon_state_only": dict(expert="cartpole", n_traj=25, env=cartpole_fixed, train_d=True,
                                                   steps=200_000, eval_every=10_240, d_input="state_next_state"),
    "untrained_d_cartpole_fixed_horizon": dict(expert="cartpole", n_traj=25, env=cartpole_fixed, train_d=False,
                                               steps=200_000, eval_every=10_240),
    "untrained_d_cartpole_variable_length": dict(expert="cartpole", n_traj=25, env=lambda: "CartPole-v1",
                                                 train_d=False, steps=200_000, eval_every=10_240),
    "gail_pendulum": dict(expert="pendulum", n_traj=10, env=lambda: "Pendulum-v1", train_d=True, steps=300_000,
                          eval_every=12_288),
}
EVAL_ENV = {"cartpole": "CartPole-v1", "pendulum": "Pendulum-v1"}


def targets(name: str) -> dict:
    """Expert return, random-policy return (20 episodes) and the target return for the expert ``name``."""
    expert = load_expert(name)
    expert_return = float(expert.rewards.sum() / expert.n_episodes)
    random_return = float(evaluate_policy(None, EVAL_ENV[name], 20, 5_000)[0])
    if name == "cartpole":
        target = 0.9 * expert_return
    else:  # 0.8 of the way from random to expert
        target = random_return + 0.8 * (expert_return - random_return)
    return {"expert_return": expert_return, "random_return": round(random_return, 1), "target": round(target, 1)}


def run(case: str, seed: int, steps: int | None = None) -> dict:
    c = CASES[case]
    steps = c["steps"] if steps is None else steps
    eval_env = EVAL_ENV[c["expert"]]
    goal = targets(c["expert"])
    expert = first_episodes(load_expert(c["expert"]), c["n_traj"])
    result = gail(c["env"](), expert, total_steps=steps, seed=seed, train_discriminator=c["train_d"],
                  eval_env=eval_env, eval_every=c["eval_every"], eval_episodes=5, progress=False,
                  **{**HYPERPARAMETERS[eval_env], "d_input": c.get("d_input", "state_action")})
    h = result.history
    hit = np.flatnonzero(h["eval_mean"] >= goal["target"])
    final = evaluate_policy(result.policy, eval_env, 20, 60_000 + seed, return_episode_returns=True)
    return {"bench": "gail", "case": case, "seed": seed, "expert_trajectories": c["n_traj"],
            "d_input": c.get("d_input", "state_action"),
            "total_steps": result.env_steps, **goal,
            "steps_to_target": int(h["eval_steps"][hit[0]]) if hit.size else None,
            "final_return": round(float(final.mean()), 1), "final_return_std": round(float(final.std()), 1),
            "best_eval_return": round(float(h["eval_mean"].max()), 1),
            "wall_s": round(result.train_seconds, 1), "cpu_s": round(result.cpu_seconds, 1)}


def main(argv: list[str] | None = None) -> None:
    torch.set_num_threads(1)
    argv = sys.argv[1:] if argv is None else argv
    argv = [a for a in argv if a != "gail"]  # `python -m benchmarks gail` passes its own argv through
    seeds = [int(s) for s in argv if s.isdigit()] or [0, 1, 2]
    cases = [c for c in argv if c in CASES] or list(CASES)
    unknown = [a for a in argv if not a.isdigit() and a not in CASES]
    if unknown:
        raise SystemExit(f"unknown case(s) {unknown}; choose from {list(CASES)}")
    steps = int(os.environ["GAIL_STEPS"]) if "GAIL_STEPS" in os.environ else None
    for case in cases:
        for seed in seeds:
            emit(run(case, seed, steps))


if __name__ == "__main__":
    main()
