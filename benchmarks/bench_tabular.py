"""Updates per second of the chapter 02 methods, and the share of time spent inside ``env.step``.

Each method trains on CliffWalking-v1 and Taxi-v4 through a wrapper that times the wrapped
``env.step``. One update = one environment step (MC control updates its table once per episode but
still does one step of bookkeeping per step). A bare loop of random actions gives the ceiling: at
100% in env.step an algorithm could not be faster in this interpreter without a faster env.

    python -m benchmarks tabular
"""

from __future__ import annotations

import time

import gymnasium as gym

from benchmarks._common import emit
from irl_course.tabular import expected_sarsa, monte_carlo_control, q_learning, sarsa


class StepTimer(gym.Wrapper):
    """Adds up the seconds spent in the inner env's ``step``."""

    def __init__(self, env):
        super().__init__(env)
        self.seconds, self.steps = 0.0, 0

    def step(self, action):
        start = time.perf_counter()
        out = self.env.step(action)
        self.seconds += time.perf_counter() - start
        self.steps += 1
        return out


def bare_loop(env_id: str, steps: int) -> tuple[float, float]:
    env = StepTimer(gym.make(env_id))
    env.action_space.seed(0)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    total = time.perf_counter() - start
    return steps / total, env.seconds / total


def main() -> None:
    settings = {"CliffWalking-v1": dict(episodes=500, gamma=1.0), "Taxi-v4": dict(episodes=1000, gamma=0.99)}
    methods = {"sarsa": dict(fn=sarsa, alpha=0.5), "expected_sarsa": dict(fn=expected_sarsa, alpha=0.5),
               "q_learning": dict(fn=q_learning, alpha=0.5), "monte_carlo_control": dict(fn=monte_carlo_control)}
    for env_id, kwargs in settings.items():
        rate, share = bare_loop(env_id, 100_000)
        emit({"benchmark": "tabular", "env": env_id, "method": "random actions (no learning)",
              "updates_per_s": round(rate), "env_step_share": round(share, 3)})
        for name, spec in methods.items():
            extra = {k: v for k, v in spec.items() if k != "fn"}
            env = StepTimer(gym.make(env_id))
            start = time.perf_counter()
            spec["fn"](env, seed=0, epsilon=0.1, max_episode_steps=1000, progress=False, **kwargs, **extra)
            total = time.perf_counter() - start
            emit({"benchmark": "tabular", "env": env_id, "method": name, "steps": env.steps,
                  "updates_per_s": round(env.steps / total), "env_step_share": round(env.seconds / total, 3)})


if __name__ == "__main__":
    main()
