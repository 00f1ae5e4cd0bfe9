"""Prioritized experience replay (thesis section 3.1; Schaul et al. 2016, proportional variant).

Transitions with a large TD error have the most to teach, so they are replayed more often. Slot i
holds a priority ``p_i = (|delta_i| + eps) ** alpha`` and is drawn with probability

    P(i) = p_i / sum_k p_k                                  (Schaul et al., Eq. 1)

Sampling non-uniformly biases the gradient; each sample's loss is therefore weighted by

    w_i = (N * P(i)) ** -beta / max_j w_j                   (Schaul et al., section 3.4)

where beta is annealed from ``beta0`` towards 1 over training (full correction at the end, when the
estimates matter most). New transitions get the largest priority seen so far, so every transition is
replayed at least once.

Drawing from P(i) in O(log N) uses a **sum tree**: a binary tree whose leaves are the priorities and
whose inner nodes hold the sum of their children. The root is the total; to draw, pick u uniformly in
[0, total) and walk down: go left if u < left child's sum, else subtract it and go right.
"""

from __future__ import annotations

import numpy as np

from irl_course.deep.buffers import Batch, ReplayBuffer


class SumTree:
    """A sum tree over ``capacity`` leaves, stored as one array (node i has children 2i+1 and 2i+2).

    The number of leaves is rounded up to a power of two so that every leaf sits at the same depth
    and a whole batch can walk down the tree together, one vectorised level at a time.
    """

    def __init__(self, capacity: int):
        if capacity < 1:
            raise ValueError(f"capacity must be positive, got {capacity}")
        self.capacity = int(capacity)
        self.n_leaves = 1 << (self.capacity - 1).bit_length()   # next power of two >= capacity
        self.depth = self.n_leaves.bit_length() - 1
        self.tree = np.zeros(2 * self.n_leaves - 1)              # leaves at [n_leaves - 1, 2 n_leaves - 1)

    @property
    def total(self) -> float:
        return float(self.tree[0])

    @property
    def priorities(self) -> np.ndarray:
        """The leaves (a view), one per slot."""
        return self.tree[self.n_leaves - 1:self.n_leaves - 1 + self.capacity]

    def update(self, indices, priorities) -> None:
        """Set the priorities of slots ``indices``, then recompute the sums on their paths to the root."""
        indices = np.asarray(indices, dtype=np.int64)
        priorities = np.asarray(priorities, dtype=float)
        if np.any(priorities < 0) or not np.all(np.isfinite(priorities)):
            raise ValueError("priorities must be finite and non-negative")
        node = indices + self.n_leaves - 1
        self.tree[node] = priorities            # duplicates: the last write wins, like a loop would
        if node.size == 1:                      # one slot (every env step): a plain loop is ~10x faster
            i, tree = int(node[0]), self.tree
            while i > 0:
                i = (i - 1) // 2
                tree[i] = tree[2 * i + 1] + tree[2 * i + 2]
            return
        for _ in range(self.depth):             # recompute (not increment) each parent, so a slot that
            node = (node - 1) // 2              # appears twice, or two slots sharing a parent, are fine
            self.tree[node] = self.tree[2 * node + 1] + self.tree[2 * node + 2]

    def find(self, values) -> np.ndarray:
        """For each ``u`` in ``values`` (in [0, total)), the slot whose cumulative-sum interval holds it."""
        u = np.array(values, dtype=float)
        node = np.zeros(u.shape, dtype=np.int64)
        for _ in range(self.depth):
            left = 2 * node + 1
            left_sum = self.tree[left]
            go_right = u >= left_sum
            u = np.where(go_right, u - left_sum, u)
            node = np.where(go_right, left + 1, left)
        return node - (self.n_leaves - 1)

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """``batch_size`` slots drawn with probability proportional to priority, stratified: one draw
        from each of ``batch_size`` equal slices of [0, total) (Schaul et al., Appendix B.2.1)."""
        total = self.total
        if total <= 0:
            raise ValueError("cannot sample from a sum tree whose priorities are all zero")
        u = (np.arange(batch_size) + rng.random(batch_size)) * (total / batch_size)
        slots = self.find(np.minimum(u, np.nextafter(total, 0)))
        # Round-off can land on an empty leaf at the very end, or on a padding leaf past the capacity
        # (the tree has a power-of-two number of leaves); step back to the last non-empty slot.
        empty = (slots >= self.capacity) | (self.priorities[np.minimum(slots, self.capacity - 1)] <= 0)
        if np.any(empty):
            last = int(np.flatnonzero(self.priorities > 0)[-1])
            slots = np.where(empty, last, slots)
        return slots


class PrioritizedReplayBuffer(ReplayBuffer):
    """A :class:`ReplayBuffer` that samples proportionally to priority and returns importance weights.

    ``sample(batch_size, rng, beta)`` returns ``(batch, indices, weights)``; after computing the TD
    errors of the batch, call ``update_priorities(indices, td_errors)``.
    """

    def __init__(self, capacity: int, obs_shape, obs_dtype=np.float32, action_shape=(), action_dtype=np.int64,
                 *, alpha: float = 0.6, eps: float = 1e-6):
        super().__init__(capacity, obs_shape, obs_dtype, action_shape, action_dtype)
        if alpha < 0:
            raise ValueError(f"alpha must be non-negative, got {alpha}")
        self.alpha, self.eps = float(alpha), float(eps)
        self.tree = SumTree(self.capacity)
        self.max_priority = 1.0                 # of (|delta| + eps) ** alpha seen so far

    def add(self, *args, **kwargs) -> int:
        slot = super().add(*args, **kwargs)
        self.tree.update([slot], [self.max_priority])   # new transitions: highest priority so far
        return slot

    def add_batch(self, *args, **kwargs) -> np.ndarray:
        slots = super().add_batch(*args, **kwargs)
        self.tree.update(slots, np.full(len(slots), self.max_priority))
        return slots

    def sample(self, batch_size: int, rng: np.random.Generator, beta: float = 0.4):  # type: ignore[override]
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        if not 0.0 <= beta <= 1.0:
            raise ValueError(f"beta must be in [0, 1], got {beta}")
        indices = self.tree.sample(batch_size, rng)
        probs = self.tree.priorities[indices] / self.tree.total                 # P(i), Eq. 1
        weights = (self.size * probs) ** -beta                                  # importance sampling
        weights = (weights / weights.max()).astype(np.float32)                  # normalise by the largest
        return self.get(indices), indices, weights

    def update_priorities(self, indices, td_errors) -> None:
        """p_i = (|delta_i| + eps) ** alpha for the transitions just trained on."""
        priorities = (np.abs(np.asarray(td_errors, dtype=float)) + self.eps) ** self.alpha
        self.tree.update(indices, priorities)
        self.max_priority = max(self.max_priority, float(priorities.max()))


__all__ = ["Batch", "PrioritizedReplayBuffer", "SumTree"]
