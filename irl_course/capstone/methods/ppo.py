"""``rl_ppo``: the hand-made reward (or any w . phi) learned by PPO, configured as an RL engineer would.

What the thesis's DDPG lacked, and this learner has (chapter 04's PPO-clip, :func:`irl_course.deep.ppo.ppo`):

* **unit actions** - the policy acts in [-1, 1]^3, played as 0.02 a m (:class:`ScaledVectorActions`), so a
  Gaussian policy's unit-scale defaults fit; ``log_std_init = -1`` (std 0.37, about 7 mm a step) to start;
* **normalised observations and rewards** - running mean / std of the observations, and rewards divided by
  the running std of the discounted return;
* **a budget that fits the task** - 600k env steps in 8 batched TCP simulations
  (:class:`~irl_course.robot.envs.meat_hook_env.MeatHookVectorEnv`, one numpy call per step for all 8),
  rollouts of 150 steps (two 75-step episodes), 10 epochs of minibatches of 300, gamma = 0.99 (thesis
  §8.2), lambda = 0.95, a constant learning rate of 3e-4.

PPO maximises the clipped surrogate (Schulman et al. 2017, chapter 04)

    L(theta) = E_t[ min(r_t(theta) A_t, clip(r_t(theta), 1 - eps, 1 + eps) A_t) ],
    r_t(theta) = pi_theta(a_t | s_t) / pi_old(a_t | s_t),

with A_t from GAE(lambda). The reported policy is the last one, played deterministically (the Gaussian's
mean), measured on the protocol's unseen starts. ``history["success"]`` is the learning curve: the
fraction of training episodes (stochastic policy) that ended at the hook, per rollout.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from irl_course.capstone.protocol import GAMMA, N_EVAL, evaluation_starts, measure_policy
from irl_course.robot.envs.meat_hook_env import MeatHookVectorEnv, ScaledVectorActions
from irl_course.robot.envs.meat_hook_task import STEP_SIZE
from irl_course.utils.runmode import quick_mode

PPO_SETTINGS = dict(n_envs=8, n_steps=150, batch_size=300, n_epochs=10, gamma=GAMMA, gae_lambda=0.95, lr=3e-4,
                    lr_anneal=False, clip_anneal=False, normalize_obs=True, normalize_reward=True,
                    log_std_init=-1.0)
DEFAULT_STEPS = 600_000
QUICK_STEPS = 24_000


class RunningMinimumShaping(gym.vector.VectorWrapper):
    """Potential-based shaping (Ng, Harada & Russell 1999) that pays the viapoint terms as improvements.

    The reward w . phi(s') pays ``M(s') = sum_i w_i d_v,i(s')`` at every step, and d_v,i is a running
    minimum: one good move early is paid again at every later step, so the return's variance is dominated
    by where the episode started, not by what an action did. With the potential Phi(s) = M(s) / (1 - gamma),

        r' = r + gamma Phi(s') - Phi(s) = w_g d_g(s') + (M(s') - M(s)) / (1 - gamma),

    each step pays what it improved, and Phi(terminal) = 0 keeps the success step's worth (the penalties it
    avoids). Shaping of this form leaves the optimal policies unchanged (Ng et al., Theorem 1), so the
    learner still solves the task's own reward; the env itself is unchanged and the evaluation uses it.
    """

    def __init__(self, env: gym.vector.VectorEnv, weights, n_viapoints: int, gamma: float = GAMMA,
                 include_goal: bool = False):
        super().__init__(env)
        w = np.asarray(weights, dtype=float)
        self.w_v, self.w_g, self.n, self.gamma = w[1:], (w[0] if include_goal else 0.0), int(n_viapoints), float(gamma)
        self.prev = np.zeros(env.num_envs)
        self.restart = np.zeros(env.num_envs, dtype=bool)

    def _potential(self, obs) -> np.ndarray:
        o = np.asarray(obs, dtype=float)
        return (o[:, 3:3 + self.n] @ self.w_v + self.w_g * o[:, 3 + self.n]) / (1.0 - self.gamma)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.prev, self.restart[:] = self._potential(obs), False
        return obs, info

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions)
        phi = self._potential(obs)
        after = np.where(terminated, 0.0, phi)                     # Phi(terminal) = 0
        shaped = np.asarray(reward, dtype=float) + self.gamma * after - self.prev
        shaped[self.restart] = 0.0                                  # NEXT_STEP: a reset step pays nothing
        self.prev, self.restart = phi, np.asarray(terminated) | np.asarray(truncated)
        return obs, shaped, terminated, truncated, info


class SuccessLog(gym.vector.VectorWrapper):
    """Records, for every episode that ends in the wrapped vector env, the env steps so far and whether it
    ended at the hook (``terminated``): the training success curve, at no extra cost."""

    def __init__(self, env: gym.vector.VectorEnv):
        super().__init__(env)
        self.steps, self.ends, self.successes = 0, [], []

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions)
        self.steps += self.num_envs
        for i in np.flatnonzero(np.asarray(terminated) | np.asarray(truncated)):
            self.ends.append(self.steps)
            self.successes.append(bool(terminated[i]))
        return obs, reward, terminated, truncated, info

    def curve(self, bins: int = 20) -> dict:
        """Success rate of the training episodes in ``bins`` equal spans of env steps."""
        if not self.ends:
            return {"steps": [], "success": []}
        ends, ok = np.asarray(self.ends), np.asarray(self.successes, dtype=float)
        edges = np.linspace(0, ends.max(), bins + 1)
        idx = np.clip(np.searchsorted(edges, ends, side="left") - 1, 0, bins - 1)
        steps, rates = [], []
        for b in range(bins):
            sel = idx == b
            if sel.any():
                steps.append(float(edges[b + 1]))
                rates.append(float(ok[sel].mean()))
        return {"steps": steps, "success": rates}


def default_steps() -> int:
    """The budget of one run: :data:`DEFAULT_STEPS`, or :data:`QUICK_STEPS` in quick mode (the tests)."""
    return QUICK_STEPS if quick_mode() else DEFAULT_STEPS


def train_ppo(viapoints=2, seed: int = 0, *, total_steps: int | None = None, weights=None, shaping: bool | str = False,
              progress: bool | None = False, **ppo_kwargs):
    """PPO on the reward ``weights . phi`` (default: the hand-made one) in the batched TCP simulation, with
    :data:`PPO_SETTINGS` (``ppo_kwargs`` override them); ``shaping=True`` learns it through
    :class:`RunningMinimumShaping` (the viapoint terms as improvements), ``shaping="all"`` shapes the goal
    term the same way (the potential is the whole reward, w . phi / (1 - gamma)). Returns the PPO result and its :class:`SuccessLog`."""
    from irl_course.deep.ppo import ppo

    settings = {**PPO_SETTINGS, **ppo_kwargs}
    settings.setdefault("device", "cpu")
    total_steps = default_steps() if total_steps is None else int(total_steps)
    base = MeatHookVectorEnv(settings["n_envs"], viapoints=viapoints, weights=weights)
    envs = ScaledVectorActions(base)
    if shaping:
        envs = RunningMinimumShaping(envs, base.task.weights, base.task.n, settings["gamma"],
                                     include_goal=shaping == "all")
    envs = SuccessLog(envs)
    envs.reset(seed=seed)
    result = ppo(envs, total_steps=total_steps, seed=seed, progress=progress, **settings)
    return result, envs


def greedy_policy(result):
    """The deterministic PPO policy as an ``obs -> action`` function in metres (the env's own actions)."""
    def policy(obs):
        return STEP_SIZE * np.asarray(result.policy(obs, deterministic=True), dtype=np.float32)
    return policy


def run_rl_ppo(viapoints=2, seed: int = 0, *, total_steps: int | None = None, n_eval: int = N_EVAL, weights=None,
               progress: bool | None = False, **ppo_kwargs) -> dict:
    """PPO on the hand-made reward -(d_g + sum d_v) (or ``weights``), measured on ``n_eval`` unseen starts:
    the protocol's measures plus ``train_env_steps``, ``train_seconds`` and the success ``curve``."""
    t0, c0 = time.perf_counter(), time.process_time()
    result, log = train_ppo(viapoints, seed, total_steps=total_steps, weights=weights, progress=progress, **ppo_kwargs)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    out, paths = measure_policy(greedy_policy(result), evaluation_starts(seed, n_eval, viapoints), viapoints,
                                return_paths=True)
    out.update(method="rl_ppo", train_seconds=seconds, train_cpu_seconds=cpu, train_env_steps=int(result.env_steps),
               curve=log.curve(), final_points=[p[-1].tolist() for p in paths])
    if ppo_kwargs:
        out["variant"] = ", ".join(f"{k}={v}" for k, v in sorted(ppo_kwargs.items()))
    return out


def ppo_solver(viapoints=2, *, seed: int = 0, total_steps: int | None = None, progress: bool | None = False):
    """``solver(w) -> policy`` for the IRL loops (thesis Algorithm 7 with PPO): a PPO agent trained on the
    reward w . phi; each call uses a new seed."""
    calls = [0]

    def solver(w):
        calls[0] += 1
        result, _ = train_ppo(viapoints, seed + 7919 * calls[0], total_steps=total_steps,
                              weights=np.asarray(w, dtype=float), progress=progress)
        return greedy_policy(result)
    return solver
