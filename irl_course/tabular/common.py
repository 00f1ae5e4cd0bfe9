"""What the sample-based tabular methods of chapter 02 share: input checks, epsilon-greedy action
selection, step-size and exploration schedules, and the result object.

Each algorithm lives in its own module (``monte_carlo``, ``sarsa``, ``expected_sarsa``,
``q_learning``) and reads top to bottom; this module holds only the plumbing they have in common.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Callable, Union

import gymnasium as gym
import numpy as np

from irl_course.utils.envs import make_env

# A schedule is a constant or a function of the episode index (0-based).
Schedule = Union[float, Callable[[int], float]]

# CliffWalking-v1 has no time limit and an untrained greedy policy can walk into a wall forever.
DEFAULT_MAX_EPISODE_STEPS = 10_000


@dataclass
class TabularResult:
    """What a tabular control method learned and how its training went.

    =====================  ==============  =================================================
    ``q``                  (S, A)          the learned action values
    ``episode_returns``    (episodes,)     undiscounted return of each training episode, as
                                           the behaviour (epsilon-greedy) policy earned it
    ``episode_lengths``    (episodes,)     steps in each training episode
    ``q_snapshots``        (K, S, A)       copies of ``q`` after the episodes in
                                           ``snapshot_episodes`` (only with ``snapshot_every``)
    ``snapshot_episodes``  (K,)            episodes completed when each snapshot was taken
    =====================  ==============  =================================================
    """

    q: np.ndarray
    episode_returns: np.ndarray
    episode_lengths: np.ndarray
    q_snapshots: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    snapshot_episodes: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    def greedy_policy(self) -> np.ndarray:
        """argmax_a q(s, a) for every state, an int array (S,); ties go to the lowest action."""
        return np.argmax(self.q, axis=1)


def discrete_env(env) -> tuple[gym.Env, int, int]:
    """Make the env and return (env, n_states, n_actions); both spaces must be Discrete."""
    env = make_env(env)
    name = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
    for what, space in (("observation", env.observation_space), ("action", env.action_space)):
        if not isinstance(space, gym.spaces.Discrete):
            raise TypeError(f"{name} has {what} space {space}; tabular methods need a Discrete {what} space")
        if space.start != 0:
            raise ValueError(f"{name} has a Discrete {what} space starting at {space.start}; tables are indexed from 0")
    return env, int(env.observation_space.n), int(env.action_space.n)


def check_unit(name: str, value: float) -> float:
    """``value`` must be a real number in [0, 1]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 <= float(value) <= 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {value!r}")
    return float(value)


def check_episodes(episodes: int) -> int:
    if isinstance(episodes, bool) or not isinstance(episodes, numbers.Integral) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    return int(episodes)


def as_schedule(name: str, value: Schedule) -> Callable[[int], float]:
    """Turn a constant or a callable into ``episode -> value``, checking the value is in [0, 1]."""
    if callable(value):
        check_unit(f"{name}(0)", value(0))
        return lambda episode: check_unit(f"{name}({episode})", value(episode))
    constant = check_unit(name, value)
    return lambda episode: constant


def linear_decay(start: float, end: float, episodes: int) -> Callable[[int], float]:
    """From ``start`` at episode 0 to ``end`` at ``episodes`` and after, in a straight line."""
    if episodes <= 0:
        raise ValueError(f"linear_decay needs episodes > 0, got {episodes}")
    return lambda episode: end + (start - end) * max(0.0, 1.0 - episode / episodes)


def exponential_decay(start: float, end: float, half_life: float) -> Callable[[int], float]:
    """``end + (start - end) * 0.5 ** (episode / half_life)``."""
    if half_life <= 0:
        raise ValueError(f"exponential_decay needs half_life > 0, got {half_life}")
    return lambda episode: end + (start - end) * 0.5 ** (episode / half_life)


def epsilon_greedy(q_row: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """With probability epsilon a uniformly random action, else a greedy one; ties broken at random.

    Breaking ties toward action 0 (what ``np.argmax`` does) biases early learning, when all values
    are still equal, toward whatever action 0 happens to be.
    """
    if rng.random() < epsilon:
        return int(rng.integers(q_row.size))
    # A row holds a handful of actions, and this runs once per step: plain Python on a list is several
    # times faster here than the numpy calls (max, ==, flatnonzero) on the array, with the same result.
    values = q_row.tolist()
    best_value = max(values)
    best = [a for a, value in enumerate(values) if value == best_value]
    return best[0] if len(best) == 1 else best[int(rng.integers(len(best)))]


def epsilon_greedy_probs(q_row: np.ndarray, epsilon: float) -> np.ndarray:
    """pi(a | s) of the epsilon-greedy policy, with the greedy mass split evenly among ties."""
    best = q_row == q_row.max()
    return epsilon / q_row.size + (1.0 - epsilon) * best / best.sum()


class Snapshots:
    """Collects copies of q every ``every`` episodes (for learning-curve plots)."""

    def __init__(self, every: int | None):
        if every is not None and (not isinstance(every, numbers.Integral) or every < 1):
            raise ValueError(f"snapshot_every must be a positive integer or None, got {every!r}")
        self.every, self.qs, self.episodes = every, [], []

    def maybe_take(self, episode: int, q: np.ndarray) -> None:
        if self.every is not None and (episode + 1) % self.every == 0:
            self.qs.append(q.copy())
            self.episodes.append(episode + 1)

    def result(self, q, returns, lengths) -> TabularResult:
        S, A = q.shape
        snaps = np.array(self.qs) if self.qs else np.zeros((0, S, A))
        return TabularResult(q, np.asarray(returns, dtype=float), np.asarray(lengths, dtype=int),
                             snaps, np.asarray(self.episodes, dtype=int))
