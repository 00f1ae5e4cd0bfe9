"""Q-learning: off-policy temporal-difference control (thesis section 2.2.3, Eq. 2.10-2.11).

The behaviour policy explores (epsilon-greedy), but the target assumes the greedy action from S':

    delta    = R + gamma * max_a Q(S', a) - Q(S, A)     (Eq. 2.10; 0 instead of max if S' is terminal)
    Q(S, A) <- Q(S, A) + alpha * delta                  (Eq. 2.11)

So Q converges to Q*, the values of the optimal policy, as long as exploration keeps visiting every
(state, action) pair and the step size shrinks suitably (a constant alpha leaves Q jittering around Q*
in stochastic environments such as slippery FrozenLake). On CliffWalking it learns the shortest path
along the cliff edge, even though exploring there costs it falls during training.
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


def q_learning(env, *, episodes: int = 500, alpha: Schedule = 0.5, gamma: float = 1.0, epsilon: Schedule = 0.1,
               seed: int = 0, max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS, snapshot_every: int | None = None,
               progress: bool | None = None) -> TabularResult:
    """Learn Q with Q-learning; arguments as for :func:`irl_course.tabular.sarsa`."""
    env, S, A = discrete_env(env)
    episodes, gamma = check_episodes(episodes), check_unit("gamma", gamma)
    alpha_at, epsilon_at = as_schedule("alpha", alpha), as_schedule("epsilon", epsilon)
    rng = np.random.default_rng(seed)
    q = np.zeros((S, A))
    returns, lengths, snaps = np.zeros(episodes), np.zeros(episodes, dtype=int), Snapshots(snapshot_every)

    for episode in progress_bar(range(episodes), desc="Q-learning", disable=None if progress is None else not progress):
        lr, eps = alpha_at(episode), epsilon_at(episode)
        s, _ = env.reset(seed=seed if episode == 0 else None)
        episode_return = 0.0
        for t in range(max_episode_steps):
            a = epsilon_greedy(q[s], eps, rng)
            s_next, r, terminated, truncated, _ = env.step(a)
            r = float(r)   # a float32 reward would otherwise pull the target and the return down to float32
            # max over a short Python list: the same number as q[s_next].max(), in a fraction of the time
            target = r if terminated else r + gamma * max(q[s_next].tolist())  # Eq. 2.10
            q[s, a] += lr * (target - q[s, a])                                  # Eq. 2.11
            episode_return += r
            if terminated or truncated:
                break
            s = s_next
        returns[episode], lengths[episode] = episode_return, t + 1
        snaps.maybe_take(episode, q)
    return snaps.result(q, returns, lengths)
