"""Sarsa: on-policy temporal-difference control (thesis section 2.2.2, Eq. 2.8-2.9).

After every step (S, A, R, S', A') the estimate of the action actually taken moves toward the
reward plus the discounted value of the action the policy will take next:

    delta    = R + gamma * Q(S', A') - Q(S, A)          (Eq. 2.8; Q(S', .) = 0 if S' is terminal)
    Q(S, A) <- Q(S, A) + alpha * delta                  (Eq. 2.9)

Because A' comes from the same epsilon-greedy policy that explores, Sarsa learns the value of
exploring: on CliffWalking it prefers a path away from the cliff edge.
"""

from __future__ import annotations

import numpy as np

from irl_course.tabular.common import (
    DEFAULT_MAX_EPISODE_STEPS,
    Schedule,
    Snapshots,
    TabularResult,
    as_schedule,
    check_episodes,
    check_unit,
    discrete_env,
    epsilon_greedy,
)
from irl_course.utils.progress import progress as progress_bar


def sarsa(env, *, episodes: int = 500, alpha: Schedule = 0.5, gamma: float = 1.0, epsilon: Schedule = 0.1,
          seed: int = 0, max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS, snapshot_every: int | None = None,
          progress: bool | None = None) -> TabularResult:
    """Learn Q with Sarsa. ``alpha`` and ``epsilon`` are constants or functions of the episode index.

    The env (id, factory or instance) must have Discrete spaces. Episodes end when the env says
    terminated or truncated, or after ``max_episode_steps`` steps (treated as truncated). The first
    reset uses ``seed``; so does the generator behind exploration.
    """
    env, S, A = discrete_env(env)
    episodes, gamma = check_episodes(episodes), check_unit("gamma", gamma)
    alpha_at, epsilon_at = as_schedule("alpha", alpha), as_schedule("epsilon", epsilon)
    rng = np.random.default_rng(seed)
    q = np.zeros((S, A))
    returns, lengths, snaps = np.zeros(episodes), np.zeros(episodes, dtype=int), Snapshots(snapshot_every)

    for episode in progress_bar(range(episodes), desc="Sarsa", disable=None if progress is None else not progress):
        lr, eps = alpha_at(episode), epsilon_at(episode)
        s, _ = env.reset(seed=seed if episode == 0 else None)
        a = epsilon_greedy(q[s], eps, rng)
        episode_return = 0.0
        for t in range(max_episode_steps):
            s_next, r, terminated, truncated, _ = env.step(a)
            r = float(r)   # a float32 reward would otherwise pull the target and the return down to float32
            a_next = epsilon_greedy(q[s_next], eps, rng)
            target = r if terminated else r + gamma * q[s_next, a_next]  # no future after a terminal state
            q[s, a] += lr * (target - q[s, a])                            # Eq. 2.9
            episode_return += r
            if terminated or truncated:
                break
            s, a = s_next, a_next
        returns[episode], lengths[episode] = episode_return, t + 1
        snaps.maybe_take(episode, q)
    return snaps.result(q, returns, lengths)
