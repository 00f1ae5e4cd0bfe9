"""n-step returns for replay (thesis section 3.1, Eq. 3.5; De Asis et al. 2017, Hessel et al. 2017).

Instead of the one-step target ``R_t + gamma * max_a Q(s_{t+1}, a)``, the n-step target sums n rewards
before it bootstraps:

    G_t^(n) = R_t + gamma R_{t+1} + ... + gamma^(n-1) R_{t+n-1} + gamma^n max_a Q(s_{t+n}, a)    (Eq. 3.5)

:class:`NStepCollector` sits between the environment and the replay buffer. It keeps the last n
one-step transitions of the running episode and, once it has n, emits the n-step transition that
starts at the oldest one: ``(s_t, a_t, G without the bootstrap, s_{t+n}, terminated, n)``. When the
episode ends it flushes the shorter tails ``(s_{t}, ..., k < n rewards)``. How the episode ended
matters for those tails:

* ``terminated``: the tails end in a terminal state, so they never bootstrap;
* ``truncated`` (a time limit): the last state still has a value, so each tail bootstraps from it
  with ``gamma ** k``, where k is the number of rewards it summed.
"""

from __future__ import annotations

from collections import deque


class NStepCollector:
    """Turn one-step transitions into n-step transitions (``n = 1`` passes them through unchanged).

    >>> c = NStepCollector(n=2, gamma=0.5)
    >>> c.add(0, 0, 1.0, 1, terminated=False, truncated=False)     # only one reward so far
    []
    >>> c.add(1, 0, 2.0, 2, terminated=False, truncated=False)     # 1 + 0.5 * 2, bootstrap from s=2
    [(0, 0, 2.0, 2, False, 2)]
    >>> c.add(2, 0, 4.0, 3, terminated=True, truncated=False)      # flush: 2 + 0.5 * 4, then 4
    [(1, 0, 4.0, 3, True, 2), (2, 0, 4.0, 3, True, 1)]
    """

    def __init__(self, n: int, gamma: float):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"n_step must be a positive integer, got {n!r}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        self.n, self.gamma = n, gamma
        self.pending: deque = deque()          # (obs, action, reward) of the episode's last < n steps

    def _emit(self, next_obs, terminated: bool) -> tuple:
        """The n-step transition starting at the oldest pending step (Eq. 3.5 without the bootstrap)."""
        g = 0.0
        for k, (_, _, r) in enumerate(self.pending):
            g += self.gamma ** k * r
        obs, action, _ = self.pending.popleft()
        return obs, action, g, next_obs, terminated, len(self.pending) + 1

    def add(self, obs, action, reward, next_obs, *, terminated: bool, truncated: bool) -> list[tuple]:
        """Record one step; return the n-step transitions that are now complete (possibly none)."""
        self.pending.append((obs, action, float(reward)))
        out = []
        if terminated or truncated:                       # the episode is over: flush every tail
            while self.pending:
                out.append(self._emit(next_obs, bool(terminated)))
        elif len(self.pending) == self.n:
            out.append(self._emit(next_obs, False))
        return out
