"""Experience replay: a preallocated ring buffer of transitions (thesis section 3.1; Mnih et al. 2015).

DQN learns from minibatches drawn at random from the last ``capacity`` transitions instead of from
the transition it just saw, which breaks the correlation between consecutive samples. The buffer is a
set of NumPy arrays allocated once; a write pointer goes round and round, overwriting the oldest
transition once the buffer is full::

    obs[i], action[i], reward[i], next_obs[i], terminated[i], n_steps[i]

``terminated`` is True only when ``next_obs`` is a terminal state (no future reward). A time limit
(``truncated``) is not stored as terminal: the state after it still has a value, so the TD target
bootstraps through it. ``n_steps`` is how many rewards ``reward`` sums (1 for ordinary transitions,
up to n for the n-step returns of :mod:`irl_course.deep.n_step`): the target discounts the bootstrap
by ``gamma ** n_steps``.

The same buffer serves continuous actions (DDPG, SAC in chapter 05): pass ``action_shape=(d,)`` and
``action_dtype=np.float32``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Batch(NamedTuple):
    """A minibatch of transitions; every field is a NumPy array with the batch size as first axis."""

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    n_steps: np.ndarray


class ReplayBuffer:
    """A ring buffer holding the last ``capacity`` transitions in preallocated arrays.

    >>> buf = ReplayBuffer(3, obs_shape=(2,))
    >>> for t in range(4):
    ...     buf.add([t, t], 0, 1.0, [t + 1, t + 1], terminated=False)
    >>> len(buf), buf.obs[:, 0].tolist()      # the 4th transition overwrote the 1st
    (3, [3.0, 1.0, 2.0])
    """

    def __init__(self, capacity: int, obs_shape: tuple[int, ...], obs_dtype=np.float32,
                 action_shape: tuple[int, ...] = (), action_dtype=np.int64):
        if isinstance(capacity, bool) or not isinstance(capacity, (int, np.integer)) or capacity < 1:
            raise ValueError(f"capacity must be a positive integer, got {capacity!r}")
        self.capacity = int(capacity)
        self.obs_shape, self.action_shape = tuple(obs_shape), tuple(action_shape)
        # np.zeros reserves the memory lazily: pages are only touched when they are written.
        self.obs = np.zeros((self.capacity, *self.obs_shape), dtype=obs_dtype)
        self.next_obs = np.zeros((self.capacity, *self.obs_shape), dtype=obs_dtype)
        self.actions = np.zeros((self.capacity, *self.action_shape), dtype=action_dtype)
        self.rewards = np.zeros(self.capacity, dtype=np.float32)
        self.terminated = np.zeros(self.capacity, dtype=bool)
        self.n_steps = np.ones(self.capacity, dtype=np.uint8)
        self.pos = 0        # where the next transition goes
        self.size = 0       # how many slots hold data

    def __len__(self) -> int:
        return self.size

    @property
    def nbytes(self) -> int:
        """Memory held by the arrays, in bytes."""
        return sum(a.nbytes for a in (self.obs, self.next_obs, self.actions, self.rewards, self.terminated,
                                      self.n_steps))

    def add(self, obs, action, reward, next_obs, terminated, n_steps: int = 1) -> int:
        """Store one transition; return the slot it went to."""
        i = self.pos
        self.obs[i] = obs
        self.actions[i] = action
        self.rewards[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = terminated
        self.n_steps[i] = n_steps
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        return i

    def add_batch(self, obs, actions, rewards, next_obs, terminated, n_steps=1) -> np.ndarray:
        """Store ``len(obs)`` transitions at once (e.g. from a vector env); return their slots."""
        obs = np.asarray(obs)
        k = len(obs)
        if k > self.capacity:
            raise ValueError(f"cannot add {k} transitions at once to a buffer of capacity {self.capacity}")
        slots = (self.pos + np.arange(k)) % self.capacity
        self.obs[slots] = obs
        self.actions[slots] = actions
        self.rewards[slots] = rewards
        self.next_obs[slots] = next_obs
        self.terminated[slots] = terminated
        self.n_steps[slots] = n_steps
        self.pos = int((self.pos + k) % self.capacity)
        self.size = min(self.size + k, self.capacity)
        return slots

    def get(self, indices: np.ndarray) -> Batch:
        """The transitions in slots ``indices`` (fancy indexing copies, so the batch is the caller's)."""
        return Batch(self.obs[indices], self.actions[indices], self.rewards[indices], self.next_obs[indices],
                     self.terminated[indices], self.n_steps[indices])

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        return self.get(rng.integers(0, self.size, size=batch_size))
