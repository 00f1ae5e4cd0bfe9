"""The expert demonstrations shipped with the course (chapter 07), loaded without pickle.

=============  =========================================================================
``cartpole``   PPO expert on CartPole-v1, 25 episodes of 500 steps (float32 observations)
``pendulum``   the shipped SAC actor on Pendulum-v1, 25 episodes of 200 steps
=============  =========================================================================

Regenerate both with ``python benchmarks/make_experts.py``. Episode i was reset with seed 10_000 + i
(:data:`EXPERT_RESET_SEEDS`): evaluate imitators on other seeds, or they are judged on the expert's own starts.
"""

from __future__ import annotations

from importlib import resources

from irl_course.irl.demonstrations import Trajectories

EXPERT_RESET_SEEDS = range(10_000, 10_025)   # benchmarks/make_experts.py records with collect(..., seed=10_000)
EXPERTS = {"cartpole": ("CartPole-v1", "expert_cartpole.npz"), "pendulum": ("Pendulum-v1", "expert_pendulum.npz")}


def load_expert(name: str) -> Trajectories:
    """The shipped demonstrations ``name`` (one of :data:`EXPERTS`) as :class:`Trajectories`."""
    if name not in EXPERTS:
        raise ValueError(f"unknown expert {name!r}: choose one of {sorted(EXPERTS)}")
    resource = resources.files("irl_course") / "data" / EXPERTS[name][1]
    with resources.as_file(resource) as path:
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: run `python benchmarks/make_experts.py`")
        return Trajectories.load(path)


def expert_env_id(name: str) -> str:
    """The Gymnasium id the expert ``name`` was recorded in."""
    if name not in EXPERTS:
        raise ValueError(f"unknown expert {name!r}: choose one of {sorted(EXPERTS)}")
    return EXPERTS[name][0]
