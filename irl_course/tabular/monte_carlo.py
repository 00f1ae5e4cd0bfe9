"""Monte Carlo methods: learn action values by averaging the returns that followed them
(thesis section 2.2.1, Algorithm 1).

Prediction (Algorithm 1): play an episode with the policy, compute every return
G_t = R_{t+1} + gamma G_{t+1} backwards, and add G_t to the running sum of (S_t, A_t):

    first-visit:  only the first time (s, a) occurs in the episode counts   (Algorithm 1, line 6)
    every-visit:  every occurrence counts                                   (line 6 omitted)
    Q(s, a) = return_sum(s, a) / N(s, a)                                    (line 12)

Control: keep the same averages for the epsilon-greedy policy of the current Q, and improve the
policy after every episode (on-policy, epsilon-soft Monte Carlo control).
Nothing is learned until an episode ends - the limitation that TD methods (Sarsa) remove.

Truncated episodes (cut off by a time limit, not ended by the MDP) have incomplete returns. Monte
Carlo cannot repair them the way TD methods do by bootstrapping, and dropping them would bias the
averages too (toward episodes that happen to end early). So they are averaged in as they are, and
:func:`mc_prediction` warns how many there were: raise the time limit for unbiased estimates.
"""

from __future__ import annotations

import bisect
import warnings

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
from irl_course.tabular.mdp import returns_to_go
from irl_course.utils.progress import progress as progress_bar


def visit_mask(states: np.ndarray, actions: np.ndarray, n_actions: int, *, first_visit: bool) -> np.ndarray:
    """Which steps of an episode count: True at the first occurrence of each (s, a), or everywhere."""
    if not first_visit:
        return np.ones(states.size, dtype=bool)
    pairs = states * n_actions + actions
    mask = np.zeros(pairs.size, dtype=bool)
    mask[np.unique(pairs, return_index=True)[1]] = True  # index of each pair's first occurrence
    return mask


def accumulate(N: np.ndarray, return_sum: np.ndarray, states, actions, rewards, gamma: float, *,
               first_visit: bool) -> None:
    """Algorithm 1, lines 5-10, for one episode, in place: N(s, a) += 1 and return_sum(s, a) += G_t."""
    states, actions = np.asarray(states, dtype=int), np.asarray(actions, dtype=int)
    G = returns_to_go(rewards, gamma)
    counted = visit_mask(states, actions, N.shape[1], first_visit=first_visit)
    np.add.at(N, (states[counted], actions[counted]), 1)  # add.at: repeated (s, a) pairs all count
    np.add.at(return_sum, (states[counted], actions[counted]), G[counted])


def _policy_fn(policy, n_states: int, n_actions: int, rng: np.random.Generator):
    if callable(policy):
        return policy
    table = np.asarray(policy)
    if table.shape == (n_states,) and np.issubdtype(table.dtype, np.integer):
        return lambda s: int(table[s])
    if table.shape == (n_states, n_actions):
        if np.any(table < 0) or np.any(np.abs(table.sum(axis=1) - 1) > 1e-6):
            raise ValueError("a stochastic policy (S, A) must have non-negative rows that sum to 1")
        # What rng.choice(n_actions, p=table[s]) does, one uniform draw against the row's cumulative
        # probabilities, with those computed once instead of at every step (same actions, much faster).
        cdf = table.cumsum(axis=1)
        cdf = (cdf / cdf[:, -1:]).tolist()
        return lambda s: bisect.bisect_right(cdf[s], rng.random())
    raise ValueError(f"policy must be callable, an int array ({n_states},) or probabilities ({n_states}, {n_actions}); "
                     f"got shape {table.shape}")


def _play(env, act, max_steps: int, seed):
    """One episode: (states, actions, rewards, terminated). Hitting ``max_steps`` counts as truncation."""
    states, actions, rewards = [], [], []
    s, _ = env.reset(seed=seed)
    terminated = False
    for _ in range(max_steps):
        a = act(s)
        s_next, r, terminated, truncated, _ = env.step(a)
        states.append(s)
        actions.append(a)
        rewards.append(r)
        if terminated or truncated:
            break
        s = s_next
    return (np.array(states, dtype=int), np.array(actions, dtype=int), np.array(rewards, dtype=float),
            bool(terminated))


def mc_prediction(env, policy, *, episodes: int, gamma: float = 1.0, first_visit: bool = True, seed: int = 0,
                  max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS, progress: bool | None = None) -> np.ndarray:
    """Algorithm 1: estimate Q^pi (S, A) from ``episodes`` episodes of ``policy``.

    ``policy`` is a callable ``state -> action``, an int array (S,) or probabilities (S, A).
    Pairs never visited keep Q = 0. Truncated episodes are used as they are, with a warning that says
    how many there were (see the module docstring).
    """
    env, S, A = discrete_env(env)
    episodes, gamma = check_episodes(episodes), check_unit("gamma", gamma)
    rng = np.random.default_rng(seed)
    act = _policy_fn(policy, S, A, rng)
    N, return_sum = np.zeros((S, A)), np.zeros((S, A))  # lines 1-2
    truncated = 0
    for episode in progress_bar(range(episodes), desc="MC prediction", disable=None if progress is None else not progress):
        states, actions, rewards, ended = _play(env, act, max_episode_steps, seed if episode == 0 else None)  # line 4
        truncated += not ended
        accumulate(N, return_sum, states, actions, rewards, gamma, first_visit=first_visit)  # lines 5-10
    if truncated:
        warnings.warn(f"mc_prediction: {truncated} of {episodes} episodes were truncated (a time limit or "
                      f"max_episode_steps={max_episode_steps}); their incomplete returns bias Q. Raise the limit "
                      "for unbiased estimates.", stacklevel=2)
    return np.divide(return_sum, N, out=np.zeros((S, A)), where=N > 0)  # line 12


def monte_carlo_control(env, *, episodes: int = 5_000, gamma: float = 1.0, epsilon: Schedule = 0.1,
                        first_visit: bool = True, seed: int = 0, max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
                        snapshot_every: int | None = None, progress: bool | None = None) -> TabularResult:
    """On-policy epsilon-soft Monte Carlo control: Q is the running average of returns of the
    epsilon-greedy policy, which is improved after every episode. Truncated episodes are averaged in
    with their incomplete returns (see the module docstring)."""
    env, S, A = discrete_env(env)
    episodes, gamma = check_episodes(episodes), check_unit("gamma", gamma)
    epsilon_at = as_schedule("epsilon", epsilon)
    rng = np.random.default_rng(seed)
    N, return_sum, q = np.zeros((S, A)), np.zeros((S, A)), np.zeros((S, A))
    returns, lengths, snaps = np.zeros(episodes), np.zeros(episodes, dtype=int), Snapshots(snapshot_every)

    for episode in progress_bar(range(episodes), desc="MC control", disable=None if progress is None else not progress):
        eps = epsilon_at(episode)
        states, actions, rewards, _ = _play(env, lambda s: epsilon_greedy(q[s], eps, rng), max_episode_steps,
                                            seed if episode == 0 else None)
        accumulate(N, return_sum, states, actions, rewards, gamma, first_visit=first_visit)
        seen = N > 0
        q[seen] = return_sum[seen] / N[seen]  # policy improvement is implicit: act greedily on the new q
        returns[episode], lengths[episode] = rewards.sum(), rewards.size
        snaps.maybe_take(episode, q)
    return snaps.result(q, returns, lengths)
