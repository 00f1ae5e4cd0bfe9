"""A rollout buffer for on-policy learning from Gymnasium vector envs, with reward-to-go and GAE(lambda).

Layout: every array is ``(n_steps, n_envs, ...)``; row ``t`` holds what the agent saw and did at its
``t``-th call to ``envs.step``: the observation it acted on, the action, log pi(a|s), V(s), and the
reward / terminated / truncated flags that step returned.

**Gymnasium 1.x autoreset (NEXT_STEP mode, the default of SyncVectorEnv and make_vec).** When the
step at row ``t`` ends an episode of env ``i`` (``terminated or truncated``):

* the observation returned by that step is the real last observation s_T of the episode, so it is
  what the buffer's next row stores as ``obs[t + 1, i]``, and ``values[t + 1, i] = V(s_T)`` is exactly
  the value needed to bootstrap a truncated episode;
* the next step (row ``t + 1``) ignores the action, resets env ``i`` and returns the first observation
  of the new episode with reward 0 and both flags False. That row is not a transition of the MDP:
  ``valid[t + 1, i]`` is False and the learner must not learn from it (its advantage is never read by
  row ``t``, because GAE stops at ``done[t]``).

So with NEXT_STEP the value of the next state is simply ``values[t + 1]`` (and ``last_values`` after the
final row) in every case, and no ``info["final_obs"]`` is needed (that key belongs to SAME_STEP mode).
:func:`irl_course.deep.pg_common.make_vector_env` refuses vector envs in any other mode.

The two return estimators are module-level functions on plain arrays, so the exercise notebook and the
tests can compare them with slow loops:

* :func:`reward_to_go`: R_t = sum_{t'>=t} gamma^(t'-t) r_t' within the episode (thesis Algorithm 2,
  line 3), bootstrapped with V(s_T) where the episode was truncated or the rollout ends;
* :func:`gae`: A_t = sum_l (gamma lambda)^l delta_{t+l},  delta_t = r_t + gamma V(s_{t+1}) - V(s_t)
  (Schulman et al. 2016), with V(s_{t+1}) = 0 after ``terminated`` (a terminal state has no future)
  but V(s_T) after ``truncated`` (a time limit is not part of the MDP).
"""

from __future__ import annotations

import numpy as np
import torch


def reward_to_go(rewards: np.ndarray, next_values: np.ndarray, terminated: np.ndarray, truncated: np.ndarray,
                 gamma: float) -> np.ndarray:
    """Discounted reward-to-go R_t (thesis Algorithm 2, line 3), one column per env.

    ``rewards``, ``next_values`` (V of the observation each step returned), ``terminated`` and
    ``truncated`` are arrays of shape ``(T,)`` or ``(T, n_envs)``. Where an episode was truncated or the
    rollout stops mid-episode (the last row), the unseen future is replaced by ``gamma V(s_next)``.
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    terminated, truncated = np.asarray(terminated, bool), np.asarray(truncated, bool)
    out = np.zeros_like(rewards)
    future = np.asarray(next_values, dtype=np.float64)[-1]  # after the last row: bootstrap
    for t in reversed(range(len(rewards))):
        # The future of step t: nothing if terminated, V(s_T) if truncated, otherwise R_{t+1}.
        future = np.where(terminated[t], 0.0, np.where(truncated[t], next_values[t], future))
        out[t] = future = rewards[t] + gamma * future
    return out


def gae(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray, terminated: np.ndarray,
        truncated: np.ndarray, gamma: float, lam: float) -> np.ndarray:
    """Generalised advantage estimates A_t = delta_t + gamma lambda (1 - done_t) A_{t+1}.

    Shapes as in :func:`reward_to_go`; ``values[t] = V(s_t)`` for the observation step t acted on.
    lambda = 0 gives the one-step TD error (low variance, biased by V); lambda = 1 gives
    ``reward_to_go - values`` (unbiased, high variance).
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    terminated, truncated = np.asarray(terminated, bool), np.asarray(truncated, bool)
    advantages = np.zeros_like(rewards)
    running = np.zeros_like(rewards[0])
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + gamma * np.where(terminated[t], 0.0, next_values[t]) - values[t]  # TD error
        running = delta + gamma * lam * np.where(terminated[t] | truncated[t], 0.0, running)  # stop at episode ends
        advantages[t] = running
    return advantages


class RolloutBuffer:
    """``n_steps`` steps of ``n_envs`` vector-env copies; fill with :meth:`add`, finish with :meth:`finish`."""

    def __init__(self, n_steps: int, n_envs: int, obs_dim: int, act_shape: tuple[int, ...], *,
                 act_dtype=np.float32):
        if n_steps < 1 or n_envs < 1:
            raise ValueError(f"n_steps and n_envs must be positive, got {n_steps}, {n_envs}")
        self.n_steps, self.n_envs = n_steps, n_envs
        shape = (n_steps, n_envs)
        self.obs = np.zeros((*shape, obs_dim), dtype=np.float32)
        self.actions = np.zeros((*shape, *act_shape), dtype=act_dtype)
        self.log_probs = np.zeros(shape, dtype=np.float32)
        self.values = np.zeros(shape, dtype=np.float32)
        self.rewards = np.zeros(shape, dtype=np.float32)
        self.terminated = np.zeros(shape, dtype=bool)
        self.truncated = np.zeros(shape, dtype=bool)
        self.valid = np.ones(shape, dtype=bool)  # False on NEXT_STEP autoreset rows
        self.advantages = np.zeros(shape, dtype=np.float32)
        self.returns = np.zeros(shape, dtype=np.float32)
        self.t = 0

    def add(self, obs, actions, log_probs, values, rewards, terminated, truncated, valid) -> None:
        if self.t >= self.n_steps:
            raise RuntimeError("the rollout buffer is full; call finish() and reset() first")
        t = self.t
        self.obs[t], self.actions[t], self.log_probs[t], self.values[t] = obs, actions, log_probs, values
        self.rewards[t], self.terminated[t], self.truncated[t], self.valid[t] = rewards, terminated, truncated, valid
        self.t += 1

    def next_values(self, last_values: np.ndarray) -> np.ndarray:
        """V of the observation each step returned: values[t + 1] (NEXT_STEP), then ``last_values``."""
        return np.concatenate([self.values[1:], np.asarray(last_values, dtype=np.float32)[None]], axis=0)

    def finish(self, last_values: np.ndarray, *, gamma: float, lam: float, estimator: str = "gae") -> None:
        """Fill ``advantages`` and ``returns`` (the value targets).

        ``estimator="gae"``: A = GAE(lambda), value target A + V (the TD(lambda) return).
        ``estimator="reward_to_go"``: value target R_t, A = R_t - V(s_t) (thesis Algorithm 2, lines 3-4).
        """
        if self.t != self.n_steps:
            raise RuntimeError(f"finish() after {self.t} of {self.n_steps} steps")
        nxt = self.next_values(last_values)
        if estimator == "gae":
            adv = gae(self.rewards, self.values, nxt, self.terminated, self.truncated, gamma, lam)
            self.advantages[:] = adv
            self.returns[:] = adv + self.values
        elif estimator == "reward_to_go":
            self.returns[:] = reward_to_go(self.rewards, nxt, self.terminated, self.truncated, gamma)
            self.advantages[:] = self.returns - self.values
        else:
            raise ValueError(f"estimator must be 'gae' or 'reward_to_go', got {estimator!r}")

    def reset(self) -> None:
        self.t = 0

    def tensors(self, device: torch.device | str = "cpu") -> dict[str, torch.Tensor]:
        """The valid rows only (autoreset rows dropped), flattened to one batch axis."""
        keep = self.valid.reshape(-1)
        out = {}
        for name in ("obs", "actions", "log_probs", "values", "advantages", "returns"):
            arr = getattr(self, name)
            arr = arr.reshape(self.n_steps * self.n_envs, *arr.shape[2:])[keep]
            out[name] = torch.as_tensor(arr, device=device)
        return out
