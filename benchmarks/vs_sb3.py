"""The course's deep-RL trainers side by side with Stable-Baselines3 / sb3-contrib, in one run (issue 20).

    pip install -e ".[bench]"                       # stable-baselines3 + sb3-contrib, into a separate venv
    OMP_NUM_THREADS=1 nice -n 10 python -m benchmarks.vs_sb3 --spec benchmarks/vs_sb3_5seeds.json \
        --out benchmarks/records/vs_sb3_equal_work.jsonl --workers 1     # the table, CPU seconds its speed figure
    python -m benchmarks.vs_sb3 --profile sac                       # where each library's training spends its CPU
    python -m benchmarks.vs_sb3 --out vs_sb3.jsonl --table-only     # the table again, from the records
    python -m benchmarks.vs_sb3 --out a.jsonl b.jsonl --table-only   # several runs' records in one table
    python -m irl_course sweep benchmarks/vs_sb3_smoke.json --out /tmp/smoke.jsonl   # the sweep runner alone

DQN, PPO and TRPO on CartPole-v1, DDPG, SAC and TD3 on Pendulum-v1: the same env ids, training seeds and
budgets (the chapters' benchmark budgets, ``ALGORITHMS`` below) in both libraries, and **equal work**: both run
the course's chapter settings (``COURSE`` below; DQN's and PPO's are RL-Zoo's CartPole-v1 values), SB3 configured
to match them (``SB3`` below: the same learning_starts, gradient steps per env step, networks, batch sizes,
rollouts and optimiser passes; each line says where that departs from RL-Zoo 2.9.2's ``hyperparams/*.yml``), so
that CPU seconds compare the same computation. The table's "work (both)" column states it per row and its
"gradient steps" column counts the off-policy trainers' critic steps in each library. Each trial is one target
call of :mod:`irl_course.sweep` (``trial(library, algorithm, seed)``), so the run is a JSON-lines file,
resumable, serial or in a process pool / on Ray. ``--profile ALGO`` prints instead where each library's
training spends its CPU (cProfile, a short budget).

Per trial:

- ``first_solve_step``: the first periodic deterministic evaluation (10 episodes, every ``eval_every``
  steps, the same episode seeds in both libraries) whose mean reached 475 (CartPole) / -200 (Pendulum);
- ``final_return``: the policy *returned at the end of training* (``result.policy``; SB3's model as
  ``learn`` leaves it), its mean deterministic return over 20 fresh episodes, seeds
  ``1_000_000 + 1000 * seed + i`` (never used in training or in the periodic evaluations); ``solved``
  when that mean reaches the threshold;
- ``best_policy_return`` / ``best_policy_solved`` (the course only): ``result.best_policy``, the snapshot at
  the best periodic evaluation, on the same 20 fresh episodes;
- ``steps_per_s``: env steps / training wall-clock, the periodic evaluations' time excluded (in both
  libraries); ``train_cpu_s``: process CPU seconds of training, evaluations excluded (every trainer of the
  course reports it, SB3's is measured around ``learn`` less the evaluation callback's); ``eval_cpu_s``: CPU
  seconds of the periodic evaluations; ``cpu_s``: CPU of the whole training call, evaluations included.
  CPU seconds are the speed figure: on a shared machine the wall clock also counts other processes' turns.

SB3 is a benchmark dependency only: it is imported here, never in ``irl_course/``. GAIL is not compared:
``imitation`` 1.0.1 (the registry's newest) requires ``gymnasium~=0.29`` and ``stable-baselines3~=2.2.1``,
and this course needs gymnasium >= 1.3 (SB3 2.9 too), so it cannot be installed beside them.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script
    sys.path.insert(0, str(ROOT))

THRESHOLD = {"CartPole-v1": 475.0, "Pendulum-v1": -200.0}
# algorithm: (env id, env-step budget, evaluate every). The budgets of the chapters' benchmarks:
# benchmarks/bench_dqn.py (DQN 50k), bench_pg.py (PPO 25k, TRPO 15,360 = 15 x 2 x 512), bench_ac.py
# (DDPG 15k, SAC 8k, TD3 15k).
ALGORITHMS = {
    "dqn": ("CartPole-v1", 50_000, 1000),
    "ppo": ("CartPole-v1", 25_000, 1024),
    "trpo": ("CartPole-v1", 15_360, 1024),
    "ddpg": ("Pendulum-v1", 15_000, 1000),
    "sac": ("Pendulum-v1", 8_000, 1000),
    "td3": ("Pendulum-v1", 15_000, 1000),
}
LIBRARIES = ("course", "sb3")
EVAL_EPISODES, FINAL_EPISODES = 10, 20

# Equal work (issue 34): both libraries run the same settings, the course's chapter defaults, so that the CPU
# seconds compare the same computation: the same learning_starts, gradient steps per env step, networks, batch
# sizes, rollout sizes and optimiser passes. ``COURSE[a]`` goes to the course's trainer (its defaults, written
# out), ``SB3[a]`` to Stable-Baselines3 / sb3-contrib (where RL-Zoo 2.9.2's ``hyperparams/*.yml`` differs from
# them, the line says so), ``WORK[a]`` states the shared work in the table's "work (both)" column.
# "lin_x" is a linear schedule from x to 0.
COURSE = {
    "dqn": dict(learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1000, gamma=0.99,
                target_update_interval=10, train_freq=256, gradient_steps=128, exploration_fraction=0.16,
                exploration_final_eps=0.04, hidden=(256, 256)),
    "ppo": dict(n_envs=8, n_steps=32, batch_size=256, n_epochs=20, gamma=0.98, gae_lambda=0.8, clip=0.2,
                clip_anneal=True, lr=1e-3, lr_anneal=True, ent_coef=0.0, vf_coef=0.5, max_grad_norm=0.5,
                hidden=(64, 64), activation="tanh"),
    "trpo": dict(n_envs=2, n_steps=512, gamma=0.99, gae_lambda=0.98, max_kl=0.01, cg_iters=10, damping=0.1,
                 backtrack_iters=10, vf_lr=1e-3, vf_epochs=20, vf_batch_size=128, hidden=(64, 64), activation="tanh"),
    "ddpg": dict(actor_hidden=(256, 256), critic_hidden=(256, 256), actor_lr=1e-3, critic_lr=1e-3, gamma=0.98,
                 tau=0.005, batch_size=256, buffer_size=100_000, learning_starts=1000, noise="gaussian",
                 noise_sigma=0.1, train_every=1),
    "sac": dict(hidden=(256, 256), lr=1e-3, gamma=0.99, tau=0.005, batch_size=256, buffer_size=100_000,
                learning_starts=100, alpha="auto", n_critics=2, train_every=1),
    "td3": dict(hidden=(256, 256), lr=1e-3, gamma=0.98, tau=0.005, batch_size=256, buffer_size=100_000,
                learning_starts=1000, noise="gaussian", noise_sigma=0.1, target_noise=0.2, target_noise_clip=0.5,
                policy_delay=2, train_every=1),
}
SB3 = {
    # RL-Zoo's CartPole-v1 entry, which the course's HYPERPARAMETERS["CartPole-v1"] copies
    "dqn": dict(n_envs=1, learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1000, gamma=0.99,
                target_update_interval=10, train_freq=256, gradient_steps=128, exploration_fraction=0.16,
                exploration_final_eps=0.04, policy_kwargs=dict(net_arch=[256, 256])),
    # RL-Zoo's CartPole-v1 entry (learning_rate: lin_0.001, clip_range: lin_0.2); SB3's default nets, 64x64 tanh
    "ppo": dict(n_envs=8, n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98, n_epochs=20, ent_coef=0.0,
                learning_rate=("lin", 1e-3), clip_range=("lin", 0.2)),
    # RL-Zoo's CartPole-v1 entry except cg_damping (Zoo 1e-3), the critic's minibatch (Zoo 512), cg_max_steps
    # (SB3 15) and the line search's shrinking factor (SB3 0.8), set to the course's
    "trpo": dict(n_envs=2, n_steps=512, batch_size=128, cg_damping=0.1, cg_max_steps=10, gae_lambda=0.98,
                 gamma=0.99, learning_rate=1e-3, n_critic_updates=20, target_kl=0.01, line_search_max_iter=10,
                 line_search_shrinking_factor=0.5),
    # RL-Zoo's Pendulum-v1 entry (noise_type normal, noise_std 0.1) except learning_starts (Zoo 10,000) and
    # the networks (Zoo 400x300), set to the course's
    "ddpg": dict(n_envs=1, gamma=0.98, buffer_size=100_000, learning_starts=1000, noise_std=0.1, gradient_steps=1,
                 train_freq=1, learning_rate=1e-3, batch_size=256, tau=0.005,
                 policy_kwargs=dict(net_arch=[256, 256])),
    # RL-Zoo's Pendulum-v1 entry (learning_rate 1e-3, everything else SB3's SAC defaults, which are the course's)
    # learning_starts 255: SB3 starts updating after learning_starts steps, the course once the buffer also holds a
    # batch (256 transitions): so both take their first gradient step after env step 256 (uniform random actions
    # fill the buffer for 255 steps in SB3, 100 in the course)
    "sac": dict(n_envs=1, learning_rate=1e-3, buffer_size=100_000, learning_starts=255, batch_size=256, tau=0.005,
                gamma=0.99, policy_kwargs=dict(net_arch=[256, 256])),
    # as DDPG, with TD3's policy_delay 2, target noise 0.2 clipped at 0.5 (SB3's defaults, the course's)
    "td3": dict(n_envs=1, gamma=0.98, buffer_size=100_000, learning_starts=1000, noise_std=0.1, gradient_steps=1,
                train_freq=1, learning_rate=1e-3, batch_size=256, tau=0.005, policy_delay=2, target_policy_noise=0.2,
                target_noise_clip=0.5, policy_kwargs=dict(net_arch=[256, 256])),
}
WORK = {
    "dqn": "learning_starts 1,000; 128 gradient steps every 256 env steps; 256x256; batch 64",
    "ppo": "8 envs x 32 steps; 20 epochs of 1 minibatch of 256; 64x64 actor and critic",
    "trpo": "2 envs x 512 steps; CG 10 steps, line search 10 x 0.5; critic 20 epochs, minibatch 128; 64x64",
    "ddpg": "learning_starts 1,000; 1 gradient step per env step; actor and critic 256x256; batch 256",
    "sac": "first gradient step after env step 256, then 1 per env step; actor and twin critics 256x256; batch 256",
    "td3": "learning_starts 1,000; 1 critic step per env step, actor every 2nd; 256x256; batch 256",
}
# The RL-Zoo settings the records before the equal-work rows used (rl-zoo3 2.9.2), kept for reading them.
ZOO_DIFFERENCES = {"trpo": dict(cg_damping=1e-3, batch_size=512, cg_max_steps=15, line_search_shrinking_factor=0.8),
                   "ddpg": dict(learning_starts=10_000, buffer_size=200_000, net_arch=[400, 300]),
                   "td3": dict(learning_starts=10_000, buffer_size=200_000, net_arch=[400, 300])}


def gradient_steps(algorithm: str, total_steps: int) -> int | None:
    """The gradient steps of the course's DDPG / SAC / TD3 critic in ``total_steps`` env steps
    (:func:`irl_course.deep.off_policy.update_due`); None for the other algorithms."""
    if algorithm not in ("ddpg", "sac", "td3"):
        return None
    from irl_course.deep.off_policy import update_due

    c = COURSE[algorithm]
    return sum(update_due(t, min(t, c["buffer_size"]), learning_starts=c["learning_starts"],
                          batch_size=c["batch_size"], train_every=c["train_every"]) for t in range(1, total_steps + 1))


def _eval_seed(env_id: str, seed: int) -> int:
    """The periodic evaluation's first episode seed, as the course's trainers pick it: seed + 10_000
    (:func:`irl_course.utils.envs.training_eval_seed`). Before commit d83c13d the actor-critic trainers used
    10_000 for every run, and so did this function for Pendulum: the records of the README's table, made at
    cc057ef, evaluate both libraries on 10_000 + i there."""
    from irl_course.utils.envs import training_eval_seed

    return training_eval_seed(seed)


def _final_seed(seed: int) -> int:
    return 1_000_000 + 1000 * seed


def lockstep_returns(env_id: str, act, *, episodes: int, seed: int) -> np.ndarray:
    """Returns of ``episodes`` episodes reset with seeds ``seed, seed + 1, ...`` (as
    ``irl_course.evaluate_policy``), stepped side by side so that ``act`` (a batch of observations ->
    a batch of actions) is called once per step for all: SB3's ``predict`` costs ~0.3 ms a call, and
    one call per env step made its evaluations longer than its training. The episodes are the same."""
    import gymnasium as gym

    envs = [gym.make(env_id) for _ in range(episodes)]
    obs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)])
    returns, done = np.zeros(episodes), np.zeros(episodes, dtype=bool)
    while not done.all():
        actions = act(obs)
        for i, e in enumerate(envs):
            if not done[i]:
                o, r, terminated, truncated, _ = e.step(actions[i])
                returns[i] += r
                obs[i] = o
                done[i] = terminated or truncated
    for e in envs:
        e.close()
    return returns


def _first_at(steps, means, threshold: float):
    steps, means = np.asarray(steps), np.asarray(means, dtype=float)
    hits = np.flatnonzero(means >= threshold)
    return int(steps[hits[0]]) if hits.size else None


# ----------------------------------------------------------------------------------------------- course

def _course(algorithm: str, env_id: str, seed: int, total_steps: int, eval_every: int) -> dict:
    cpu0, wall0 = time.process_time(), time.perf_counter()
    if algorithm == "dqn":
        from irl_course.deep.dqn import dqn

        result = dqn(env_id, total_steps=total_steps, seed=seed, eval_every=eval_every, eval_episodes=EVAL_EPISODES,
                     progress=False, **COURSE[algorithm])
        eval_steps, eval_means = result.history.eval_steps, result.history.eval_returns.mean(axis=1)
        train_s, eval_s, steps = result.train_seconds, result.eval_seconds, total_steps
        updates = len(result.history["losses"])
    elif algorithm in ("ppo", "trpo"):
        from irl_course.deep.ppo import ppo
        from irl_course.deep.trpo import trpo

        result = {"ppo": ppo, "trpo": trpo}[algorithm](env_id, total_steps=total_steps, seed=seed,
                                                       eval_every=eval_every, eval_episodes=EVAL_EPISODES,
                                                       progress=False, **COURSE[algorithm])
        eval_steps, eval_means = result.history["eval_steps"], result.history["eval_mean"]
        train_s, steps, updates = result.train_seconds, result.env_steps, None
        eval_s = None  # the wall-clock left after training is the evaluations' (and the set-up's)
    else:
        from irl_course.deep.ddpg import ddpg
        from irl_course.deep.sac import sac
        from irl_course.deep.td3 import td3

        result = {"ddpg": ddpg, "sac": sac, "td3": td3}[algorithm](env_id, total_steps=total_steps, seed=seed,
                                                                    eval_every=eval_every,
                                                                    eval_episodes=EVAL_EPISODES, progress=False,
                                                                    **COURSE[algorithm])
        eval_steps, eval_means = result.history.eval_steps, result.history.eval_mean
        train_s, eval_s, steps = result.train_seconds, None, result.total_steps
        updates = gradient_steps(algorithm, total_steps)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if eval_s is None:
        eval_s = max(wall - train_s, 0.0)
    # every trainer reports the CPU seconds of its training loop and of its evaluations apart
    return dict(policy=result.policy, best_policy=result.best_policy, eval_steps=eval_steps, eval_means=eval_means,
                train_s=train_s, eval_s=eval_s, steps=steps, cpu_s=cpu, wall_s=wall, train_cpu_s=result.cpu_seconds,
                eval_cpu_s=result.eval_cpu_seconds, train_cpu_exact=True, gradient_steps=updates)


# -------------------------------------------------------------------------------------------------- SB3

def _sb3(algorithm: str, env_id: str, seed: int, total_steps: int, eval_every: int) -> dict:
    import gymnasium as gym
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise

    kwargs = dict(SB3[algorithm])
    n_envs = kwargs.pop("n_envs")
    for key in ("learning_rate", "clip_range"):
        if isinstance(kwargs.get(key), tuple):  # "lin_x": x * progress_remaining
            start = kwargs[key][1]
            kwargs[key] = lambda progress_remaining, start=start: progress_remaining * start
    if "noise_std" in kwargs:
        n_actions = gym.make(env_id).action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), kwargs.pop("noise_std") * np.ones(n_actions))
    if algorithm == "trpo":
        from sb3_contrib import TRPO as cls
    else:
        cls = getattr(sb3, algorithm.upper())
    discrete = env_id == "CartPole-v1"

    class PeriodicEval(BaseCallback):
        """A deterministic evaluation every ``eval_every`` env steps, its wall and CPU time booked apart."""

        def __init__(self):
            super().__init__()
            self.next_at, self.steps, self.means, self.wall, self.cpu = eval_every, [], [], 0.0, 0.0

        def act(self, obs):  # a batch of observations -> a batch of env actions
            actions = self.model.predict(obs, deterministic=True)[0]
            return [int(a) for a in actions] if discrete else actions

        def evaluate_now(self):
            wall0, cpu0 = time.perf_counter(), time.process_time()
            returns = lockstep_returns(env_id, self.act, episodes=EVAL_EPISODES, seed=_eval_seed(env_id, seed))
            self.steps.append(self.num_timesteps)
            self.means.append(float(np.mean(returns)))
            self.wall += time.perf_counter() - wall0
            self.cpu += time.process_time() - cpu0

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_at:
                self.evaluate_now()
                while self.next_at <= self.num_timesteps:
                    self.next_at += eval_every
            return True

        def _on_training_end(self) -> None:
            if not self.steps or self.steps[-1] != self.num_timesteps:
                self.evaluate_now()

    cpu0, wall0 = time.process_time(), time.perf_counter()
    env = make_vec_env(env_id, n_envs=n_envs, seed=seed)
    model = cls("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **kwargs)
    callback = PeriodicEval()
    learn_wall0, learn_cpu0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=total_steps, callback=callback)
    learn_wall, learn_cpu = time.perf_counter() - learn_wall0, time.process_time() - learn_cpu0
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    return dict(act=callback.act, eval_steps=callback.steps, eval_means=callback.means,
                train_s=learn_wall - callback.wall, eval_s=callback.wall, steps=int(model.num_timesteps), cpu_s=cpu,
                wall_s=wall, train_cpu_s=learn_cpu - callback.cpu, eval_cpu_s=callback.cpu, train_cpu_exact=True,
                gradient_steps=int(model._n_updates) if algorithm in ("dqn", "ddpg", "sac", "td3") else None)


# ------------------------------------------------------------------------------------------------ trial

def trial(library: str, algorithm: str, seed: int, total_steps: int | None = None,
          eval_every: int | None = None) -> dict:
    """One training run of ``algorithm`` in ``library`` ("course" or "sb3"), evaluated as the module says.

    ``total_steps`` / ``eval_every`` default to the chapter budget and evaluation period (smaller values
    for smoke tests). The sweep target: ``benchmarks.vs_sb3:trial``.
    """
    import torch

    from irl_course.utils.envs import evaluate_policy

    if library not in LIBRARIES:
        raise ValueError(f"library must be one of {LIBRARIES}, got {library!r}")
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {sorted(ALGORITHMS)}, got {algorithm!r}")
    torch.set_num_threads(1)
    from benchmarks.record import _commit, _cpu, _load

    conditions = {"commit": _commit(), "cpu": _cpu(), "cpus": os.cpu_count(), "load_before": _load()}
    env_id, budget, period = ALGORITHMS[algorithm]
    total_steps, eval_every = total_steps or budget, eval_every or period
    run = (_course if library == "course" else _sb3)(algorithm, env_id, seed, total_steps, eval_every)
    if "act" in run:  # SB3: the same 20 episodes, its predict called once per step for all of them
        final = lockstep_returns(env_id, run["act"], episodes=FINAL_EPISODES, seed=_final_seed(seed))
    else:
        final = evaluate_policy(run["policy"], env_id, FINAL_EPISODES, _final_seed(seed), return_episode_returns=True)
    threshold = THRESHOLD[env_id]
    # the course's result.best_policy (the snapshot at its best periodic evaluation) on the same 20 fresh
    # episodes as the final policy, which the periodic evaluations never used; not measured for SB3
    best = (evaluate_policy(run["best_policy"], env_id, FINAL_EPISODES, _final_seed(seed), return_episode_returns=True)
            if run.get("best_policy") is not None else None)
    means = np.asarray(run["eval_means"], dtype=float)
    return {"library": library, "algorithm": algorithm, "env": env_id, "total_steps": int(run["steps"]),
            "threshold": threshold,
            "first_solve_step": _first_at(run["eval_steps"], means, threshold),
            "solved_during_training": bool(means.size and means.max() >= threshold),
            "best_eval": float(means.max()) if means.size else None,
            "final_return": float(final.mean()), "final_std": float(final.std()),
            "solved": bool(final.mean() >= threshold),
            "best_policy_return": None if best is None else float(best.mean()),
            "best_policy_solved": None if best is None else bool(best.mean() >= threshold),
            "steps_per_s": run["steps"] / run["train_s"], "train_s": run["train_s"], "eval_s": run["eval_s"],
            "train_cpu_s": run["train_cpu_s"], "train_cpu_exact": run["train_cpu_exact"], "cpu_s": run["cpu_s"],
            "eval_cpu_s": run["eval_cpu_s"], "gradient_steps": run["gradient_steps"], "work": WORK[algorithm],
            "settings": {k: v for k, v in (COURSE if library == "course" else SB3)[algorithm].items()},
            "wall_s": run["wall_s"], "eval_curve": [[int(s), round(float(m), 1)] for s, m in
                                                    zip(run["eval_steps"], means)],
            "torch_threads": torch.get_num_threads(), "versions": _library_versions(),
            **conditions, "load_after": _load()}


def _library_versions() -> dict:
    from importlib import metadata

    out = {}
    for name in ("stable-baselines3", "sb3-contrib", "gymnasium", "torch"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


# ------------------------------------------------------------------------------------------------ table

def _optional(records, by, metric) -> dict:
    """:func:`irl_course.sweep.aggregate` of a metric older records or some algorithms lack ({} if none has it)."""
    from irl_course.sweep import aggregate

    try:
        return {(r["algorithm"], r["library"]): r for r in aggregate(records, by=by, metric=metric)}
    except ValueError:
        return {}


def table(records) -> str:
    """One markdown row per (algorithm, library), from :func:`irl_course.sweep.aggregate` rows."""
    from irl_course.sweep import aggregate
    from irl_course.utils.tables import markdown_table

    by = ["algorithm", "library"]
    final = aggregate(records, by=by, metric="final_return")
    solved = {(r["algorithm"], r["library"]): r for r in aggregate(records, by=by, metric="solved")}
    speed = {(r["algorithm"], r["library"]): r for r in aggregate(records, by=by, metric="steps_per_s")}
    cpu = {(r["algorithm"], r["library"]): r for r in aggregate(records, by=by, metric="train_cpu_s")}
    firsts: dict[tuple, list] = {}
    for rec in records:
        if rec.get("status") == "ok":
            res = rec["result"]
            firsts.setdefault((res["algorithm"], res["library"]), []).append(res["first_solve_step"])
    order = {a: i for i, a in enumerate(ALGORITHMS)}
    final.sort(key=lambda r: (order.get(r["algorithm"], 99), LIBRARIES.index(r["library"])))
    evals, grads = _optional(records, by, "eval_cpu_s"), _optional(records, by, "gradient_steps")
    works: dict[tuple, str] = {}
    for rec in records:
        if rec.get("status") == "ok" and "work" in rec["result"]:
            works[(rec["result"]["algorithm"], rec["result"]["library"])] = rec["result"]["work"]
    header = ["algorithm", "env", "library", "seeds", "final return mean [95% CI]", "IQM",
              "final solved", "first-solve step (median; reached)", "env steps/s", "train CPU s", "eval CPU s",
              "gradient steps", "work (both)"]
    body = []
    for row in final:
        key = (row["algorithm"], row["library"])
        hits = [f for f in firsts.get(key, []) if f is not None]
        n = row["n"]
        first = f"{int(np.median(hits)):,} ({len(hits)}/{len(firsts.get(key, []))})" if hits else \
            f"– (0/{len(firsts.get(key, []))})"
        body.append([
            row["algorithm"].upper(), ALGORITHMS[row["algorithm"]][0],
            "course" if row["library"] == "course" else "SB3" if key in works else "SB3 (RL Zoo)",
            str(n) + (f" ({row['failed']} failed)" if row["failed"] else ""),
            f"{row['mean']:.0f} [{row['ci_low']:.0f}, {row['ci_high']:.0f}]" if n else "–",
            f"{row['iqm']:.0f}" if n else "–",
            f"{round(solved[key]['mean'] * n)}/{n}" if n else "–",
            first,
            f"{speed[key]['mean']:,.0f}" if n else "–",
            f"{cpu[key]['mean']:.1f}" if n else "–",
            f"{evals[key]['mean']:.1f}" if n and key in evals and evals[key]["n"] else "–",
            f"{grads[key]['mean']:,.0f}" if n and key in grads and grads[key]["n"] else "–",
            works.get(key, "RL-Zoo settings (before equal work)")])
    return markdown_table(header, body)


def run_conditions(records) -> str:
    """The commits, CPUs and load averages the trials ran under (trials recorded before they were kept: not shown)."""
    res = [r["result"] for r in records if r.get("status") == "ok" and "commit" in (r.get("result") or {})]
    if not res:
        return ""
    loads = [float(x) for r in res for x in (r["load_before"], r["load_after"]) if x != "?"]
    # the trials in the order they ran (records are appended as trials finish); HEAD may move while others commit
    dirty = " (with uncommitted changes)"
    first, last = (res[i]["commit"].replace(dirty, "") for i in (0, -1))
    commits = f"commit {first}" if first == last else f"commits {first} (first trial) to {last} (last trial)"
    if any(dirty in r["commit"] for r in res):
        commits += ", with uncommitted changes in the working tree"
    cpus = ", ".join(sorted({r["cpu"] for r in res}))
    return (f"Ran on {cpus} ({max(r['cpus'] for r in res)} CPUs, shared; one torch thread a trial; load average "
            f"{min(loads):.1f} to {max(loads):.1f} at the trials' starts and ends) at {commits}." if loads else "")


def best_policy_summary(records) -> str:
    """Per algorithm, how often the course's ``best_policy`` and its final ``policy`` are solved, over the trials
    that judged both on the same 20 fresh episodes (trials recorded before 695097d did not judge best_policy)."""
    counts: dict[str, list[tuple[bool, bool]]] = {}
    for rec in records:
        res = rec.get("result") or {}
        if rec.get("status") == "ok" and res.get("library") == "course" and res.get("best_policy_solved") is not None:
            counts.setdefault(res["algorithm"], []).append((res["best_policy_solved"], res["solved"]))
    parts = [f"{a.upper()} best_policy {sum(b for b, _ in c)}/{len(c)} (final policy {sum(f for _, f in c)}/{len(c)})"
             for a in ALGORITHMS if (c := counts.get(a))]
    return "course best_policy solved (the same trials' final policy): " + ", ".join(parts) if parts else ""


def speed_ratios(records) -> str:
    """The course's env steps/s over SB3's, per algorithm (means over seeds)."""
    from irl_course.sweep import aggregate

    rows = {(r["algorithm"], r["library"]): r["mean"] for r in aggregate(records, by=["algorithm", "library"],
                                                                         metric="steps_per_s")}
    parts = []
    for algorithm in ALGORITHMS:
        ours, theirs = rows.get((algorithm, "course")), rows.get((algorithm, "sb3"))
        if ours and theirs:
            parts.append(f"{algorithm.upper()} {ours / theirs:.2f}x")
    line = "course / SB3 env steps/s: " + ", ".join(parts) if parts else ""
    # CPU seconds of training per env step: on a shared machine the fairer speed figure, since the wall
    # clock also counts the time other processes held the cores
    cpu = {(r["algorithm"], r["library"]): r["mean"] for r in aggregate(records, by=["algorithm", "library"],
                                                                        metric="train_cpu_s")}
    parts = [f"{a.upper()} {cpu[(a, 'sb3')] / cpu[(a, 'course')]:.2f}x" for a in ALGORITHMS
             if cpu.get((a, "course")) and cpu.get((a, "sb3"))]
    if parts:
        line += "\nSB3 / course training CPU s (the same env steps; above 1: the course uses less CPU): " + \
            ", ".join(parts)
    evals = {(r["algorithm"], r["library"]): r["mean"] for r in _optional(records, ["algorithm", "library"],
                                                                           "eval_cpu_s").values()}
    parts = [f"{a.upper()} {evals[(a, 'course')] / cpu[(a, 'course')]:.2f}" for a in ALGORITHMS
             if evals.get((a, "course")) is not None and cpu.get((a, "course"))]
    if parts:
        line += "\ncourse evaluation CPU / training CPU (10 episodes every eval_every steps): " + ", ".join(parts)
    if conditions := run_conditions(records):
        line += "\n" + conditions
    return line


PROFILE_STEPS = {"dqn": 4096, "ppo": 4096, "trpo": 4096, "ddpg": 1500, "sac": 800, "td3": 1500}


def profile(algorithm: str, library: str, *, seed: int = 0, total_steps: int | None = None, top: int = 12) -> str:
    """Where one short training run of ``library``'s ``algorithm`` spends its CPU: cProfile's ``top`` functions by
    own time, with the run's training CPU seconds (evaluations off, equal work as in the table)."""
    import cProfile
    import io
    import pstats

    import stable_baselines3  # noqa: F401
    import torch

    import irl_course.deep  # noqa: F401  (imports before the profiler starts: it measures training alone)

    torch.optim.Adam([torch.zeros(1, requires_grad=True)])  # torch's first optimiser imports torch._dynamo

    torch.set_num_threads(1)
    env_id = ALGORITHMS[algorithm][0]
    steps = total_steps or PROFILE_STEPS[algorithm]
    profiler = cProfile.Profile()
    cpu0 = time.process_time()
    profiler.enable()
    # eval_every larger than the budget: one evaluation, at the end, booked apart from training in both
    run = (_course if library == "course" else _sb3)(algorithm, env_id, seed, steps, 10 * steps)
    profiler.disable()
    cpu = time.process_time() - cpu0
    out = io.StringIO()
    stats = pstats.Stats(profiler, stream=out).sort_stats("tottime")
    stats.print_stats(top)
    body = out.getvalue()
    body = body[body.index("   ncalls"):] if "   ncalls" in body else body
    return (f"## {library} {algorithm.upper()} on {env_id}, {steps} env steps: training {run['train_cpu_s']:.2f} CPU s "
            f"({cpu:.2f} s with set-up and the final evaluation), gradient steps {run['gradient_steps']}\n"
            + body.rstrip())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "benchmarks" / "vs_sb3_5seeds.json"))
    parser.add_argument("--out", nargs="+", default=["vs_sb3.jsonl"],
                        help="JSON-lines records (rerun to resume); with --table-only, several files' records together "
                             "(a trial in more than one: the last file's record)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--backend", default="auto")
    parser.add_argument("--table-only", action="store_true", help="print the table of --out, run nothing")
    parser.add_argument("--profile", nargs="+", choices=sorted(ALGORITHMS), metavar="ALGO",
                        help="profile a short training run of each ALGO in both libraries (cProfile), run nothing else")
    parser.add_argument("--profile-steps", type=int, default=None, help="env steps of a --profile run")
    args = parser.parse_args(argv)
    if args.profile:
        for algorithm in args.profile:
            for library in LIBRARIES:
                print(profile(algorithm, library, total_steps=args.profile_steps), end="\n\n", flush=True)
        return 0
    from irl_course.sweep import format_table, load_records, sweep

    if args.table_only:
        by_trial = {}                      # a trial recorded in several files: the last file's record counts
        for path in args.out:
            by_trial.update({rec["trial_id"]: rec for rec in load_records(path)})
        records = list(by_trial.values())
    elif len(args.out) > 1:
        parser.error("a run writes to one --out file; several are for --table-only")
    else:
        records = sweep(args.spec, out=args.out[0], workers=args.workers, backend=args.backend)
    print(table(records))
    print()
    print(speed_ratios(records))
    if summary := best_policy_summary(records):
        print(summary)
    from irl_course.sweep import aggregate

    print()
    print(format_table(aggregate(records, by=["algorithm", "library"], metric="final_return")))
    return 0 if all(r.get("status") == "ok" for r in records) else 1


if __name__ == "__main__":
    sys.exit(main())
