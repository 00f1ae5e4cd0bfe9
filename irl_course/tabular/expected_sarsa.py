"""Expected Sarsa: Sarsa with the next action averaged out (Sutton & Barto 2018, section 6.6).

Instead of the one next action A' the policy happened to sample, the target uses the expectation
over the epsilon-greedy policy pi at S':

    delta    = R + gamma * sum_a pi(a | S') Q(S', a) - Q(S, A)
    Q(S, A) <- Q(S, A) + alpha * delta

Removing the sampling noise of A' lets it use larger step sizes than Sarsa; with epsilon = 0 in the
target it would be Q-learning.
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


def expected_sarsa(env, *, episodes: int = 500, alpha: Schedule = 0.5, gamma: float = 1.0,
                   epsilon: Schedule = 0.1, seed: int = 0, max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
                   snapshot_every: int | None = None, progress: bool | None = None) -> TabularResult:
    """Learn Q with Expected Sarsa; arguments as for :func:`irl_course.tabular.sarsa`."""
    env, S, A = discrete_env(env)
    episodes, gamma = check_episodes(episodes), check_unit("gamma", gamma)
    alpha_at, epsilon_at = as_schedule("alpha", alpha), as_schedule("epsilon", epsilon)
    rng = np.random.default_rng(seed)
    q = np.zeros((S, A))
    returns, lengths, snaps = np.zeros(episodes), np.zeros(episodes, dtype=int), Snapshots(snapshot_every)

    for episode in progress_bar(range(episodes), desc="Expected Sarsa", disable=None if progress is None else not progress):
        lr, eps = alpha_at(episode), epsilon_at(episode)
        s, _ = env.reset(seed=seed if episode == 0 else None)
        episode_return = 0.0
        for t in range(max_episode_steps):
            a = epsilon_greedy(q[s], eps, rng)
            s_next, r, terminated, truncated, _ = env.step(a)
            r = float(r)   # a float32 reward would otherwise pull the target and the return down to float32
            # E_pi[Q(S', A')]: epsilon spread evenly over all actions, 1 - epsilon on the greedy value
            # (ties share that mass, but they all hold the max, so the sum is the same). The row as a
            # Python list gives the same max as numpy's and, below 8 actions (numpy sums longer rows
            # pairwise), the same mean, in a fraction of the time.
            row = q[s_next].tolist()
            expected = eps * (sum(row) / len(row)) + (1.0 - eps) * max(row)
            target = r if terminated else r + gamma * expected
            q[s, a] += lr * (target - q[s, a])
            episode_return += r
            if terminated or truncated:
                break
            s = s_next
        returns[episode], lengths[episode] = episode_return, t + 1
        snaps.maybe_take(episode, q)
    return snaps.result(q, returns, lengths)
