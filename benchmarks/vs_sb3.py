"""The course's deep-RL trainers side by side with Stable-Baselines3 / sb3-contrib, in one run (issue 20).

    pip install -e ".[bench]"                       # stable-baselines3 + sb3-contrib, into a separate venv
    nice -n 10 python -m benchmarks.vs_sb3 --spec benchmarks/vs_sb3_5seeds.json --out vs_sb3.jsonl --workers 2
    python -m benchmarks.vs_sb3 --out vs_sb3.jsonl --table-only     # the table again, from the records
    python -m benchmarks.vs_sb3 --out a.jsonl b.jsonl --table-only   # several runs' records in one table
    python -m irl_course sweep benchmarks/vs_sb3_smoke.json --out /tmp/smoke.jsonl   # the sweep runner alone

DQN, PPO and TRPO on CartPole-v1, DDPG, SAC and TD3 on Pendulum-v1: the same env ids, training seeds and
budgets (the chapters' benchmark budgets, ``ALGORITHMS`` below) in both libraries. The course's trainers
run with their defaults (DQN with ``HYPERPARAMETERS["CartPole-v1"]``, as chapter 03 does); SB3 with the
RL Baselines3 Zoo settings (``ZOO`` below, copied from rl-zoo3 2.9.2's ``hyperparams/*.yml``, budgets
excepted). Each trial is one target call of :mod:`irl_course.sweep` (``trial(library, algorithm, seed)``),
so the run is a JSON-lines file, resumable, serial or in a process pool / on Ray.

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
  libraries); ``train_cpu_s``: process CPU seconds of training, evaluations excluded (exact for SB3 and the
  course's actor-critic trainers, which report it; for the course's DQN / PPO / TRPO the evaluations'
  CPU is estimated as their wall time x the run's CPU / wall ratio); ``cpu_s``: CPU of the whole
  training call, evaluations included, the same definition for both.

SB3 is a benchmark dependency only: it is imported here, never in ``irl_course/``. GAIL is not compared:
``imitation`` 1.0.1 (the registry's newest) requires ``gymnasium~=0.29`` and ``stable-baselines3~=2.2.1``,
and this course needs gymnasium >= 1.3 (SB3 2.9 too), so it cannot be installed beside them.
"""

from __future__ import annotations

import argparse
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

# RL Baselines3 Zoo hyper-parameters (rl-zoo3 2.9.2, rl_zoo3/hyperparams/<algo>.yml, the entry for the env id;
# n_timesteps is replaced by the budget above). "lin_x" in the yml is a linear schedule from x to 0.
ZOO = {
    # hyperparams/dqn.yml, CartPole-v1
    "dqn": dict(n_envs=1, learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1000, gamma=0.99,
                target_update_interval=10, train_freq=256, gradient_steps=128, exploration_fraction=0.16,
                exploration_final_eps=0.04, policy_kwargs=dict(net_arch=[256, 256])),
    # hyperparams/ppo.yml, CartPole-v1 (learning_rate: lin_0.001, clip_range: lin_0.2)
    "ppo": dict(n_envs=8, n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98, n_epochs=20, ent_coef=0.0,
                learning_rate=("lin", 1e-3), clip_range=("lin", 0.2)),
    # hyperparams/trpo.yml, CartPole-v1 (sb3-contrib TRPO)
    "trpo": dict(n_envs=2, n_steps=512, batch_size=512, cg_damping=1e-3, gae_lambda=0.98, gamma=0.99,
                 learning_rate=1e-3, n_critic_updates=20),
    # hyperparams/ddpg.yml, Pendulum-v1 (noise_type: normal, noise_std: 0.1)
    "ddpg": dict(n_envs=1, gamma=0.98, buffer_size=200_000, learning_starts=10_000, noise_std=0.1, gradient_steps=1,
                 train_freq=1, learning_rate=1e-3, policy_kwargs=dict(net_arch=[400, 300])),
    # hyperparams/sac.yml, Pendulum-v1 (everything else SB3's SAC defaults)
    "sac": dict(n_envs=1, learning_rate=1e-3),
    # hyperparams/td3.yml, Pendulum-v1 (noise_type: normal, noise_std: 0.1)
    "td3": dict(n_envs=1, gamma=0.98, buffer_size=200_000, learning_starts=10_000, noise_std=0.1, gradient_steps=1,
                train_freq=1, learning_rate=1e-3, policy_kwargs=dict(net_arch=[400, 300])),
}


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
        from irl_course.deep.dqn import HYPERPARAMETERS, dqn

        result = dqn(env_id, total_steps=total_steps, seed=seed, eval_every=eval_every, eval_episodes=EVAL_EPISODES,
                     progress=False, **HYPERPARAMETERS[env_id])
        eval_steps, eval_means = result.history.eval_steps, result.history.eval_returns.mean(axis=1)
        train_s, eval_s, steps, exact_cpu = result.train_seconds, result.eval_seconds, total_steps, None
    elif algorithm in ("ppo", "trpo"):
        from irl_course.deep.ppo import ppo
        from irl_course.deep.trpo import trpo

        result = {"ppo": ppo, "trpo": trpo}[algorithm](env_id, total_steps=total_steps, seed=seed,
                                                       eval_every=eval_every, eval_episodes=EVAL_EPISODES,
                                                       progress=False)
        eval_steps, eval_means = result.history["eval_steps"], result.history["eval_mean"]
        train_s, steps, exact_cpu = result.train_seconds, result.env_steps, None
        eval_s = None  # the wall-clock left after training is the evaluations' (and the set-up's)
    else:
        from irl_course.deep.ddpg import ddpg
        from irl_course.deep.sac import sac
        from irl_course.deep.td3 import td3

        result = {"ddpg": ddpg, "sac": sac, "td3": td3}[algorithm](env_id, total_steps=total_steps, seed=seed,
                                                                    eval_every=eval_every,
                                                                    eval_episodes=EVAL_EPISODES, progress=False)
        eval_steps, eval_means = result.history.eval_steps, result.history.eval_mean
        train_s, eval_s, steps, exact_cpu = result.train_seconds, None, result.total_steps, result.cpu_seconds
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if eval_s is None:
        eval_s = max(wall - train_s, 0.0)
    train_cpu = exact_cpu if exact_cpu is not None else max(cpu - eval_s * cpu / max(wall, 1e-9), 0.0)
    return dict(policy=result.policy, best_policy=result.best_policy, eval_steps=eval_steps, eval_means=eval_means,
                train_s=train_s, eval_s=eval_s,
                steps=steps, cpu_s=cpu, wall_s=wall, train_cpu_s=train_cpu, train_cpu_exact=exact_cpu is not None)


# -------------------------------------------------------------------------------------------------- SB3

def _sb3(algorithm: str, env_id: str, seed: int, total_steps: int, eval_every: int) -> dict:
    import gymnasium as gym
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise

    kwargs = dict(ZOO[algorithm])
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
                wall_s=wall, train_cpu_s=learn_cpu - callback.cpu, train_cpu_exact=True)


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
            "wall_s": run["wall_s"], "eval_curve": [[int(s), round(float(m), 1)] for s, m in
                                                    zip(run["eval_steps"], means)],
            "torch_threads": torch.get_num_threads(), "versions": _library_versions()}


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
    header = ["algorithm", "env", "library", "seeds", "final return mean [95% CI]", "IQM",
              "final solved", "first-solve step (median; reached)", "env steps/s", "train CPU s"]
    body = []
    for row in final:
        key = (row["algorithm"], row["library"])
        hits = [f for f in firsts.get(key, []) if f is not None]
        n = row["n"]
        first = f"{int(np.median(hits)):,} ({len(hits)}/{len(firsts.get(key, []))})" if hits else \
            f"– (0/{len(firsts.get(key, []))})"
        body.append([
            row["algorithm"].upper(), ALGORITHMS[row["algorithm"]][0],
            "course" if row["library"] == "course" else "SB3 (RL Zoo)", str(n) + (f" ({row['failed']} failed)"
                                                                               if row["failed"] else ""),
            f"{row['mean']:.0f} [{row['ci_low']:.0f}, {row['ci_high']:.0f}]" if n else "–",
            f"{row['iqm']:.0f}" if n else "–",
            f"{round(solved[key]['mean'] * n)}/{n}" if n else "–",
            first,
            f"{speed[key]['mean']:,.0f}" if n else "–",
            f"{cpu[key]['mean']:.0f}" if n else "–"])
    return markdown_table(header, body)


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
    return line


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(ROOT / "benchmarks" / "vs_sb3_5seeds.json"))
    parser.add_argument("--out", nargs="+", default=["vs_sb3.jsonl"],
                        help="JSON-lines records (rerun to resume); with --table-only, several files' records together "
                             "(a trial in more than one: the last file's record)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--backend", default="auto")
    parser.add_argument("--table-only", action="store_true", help="print the table of --out, run nothing")
    args = parser.parse_args(argv)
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
