"""Regenerate chapter 05's learning curves and the pretrained SAC Pendulum actor.

    python benchmarks/make_ac_curves.py            # ~10 CPU-minutes, one thread; longer on a shared machine

Writes ``irl_course/data/ac_curves_pendulum.npz`` (one seed per configuration; deterministic
10-episode evaluations every 500 env steps, training-episode returns, SAC's alpha and entropy logs)
and ``irl_course/data/sac_pendulum_actor.npz`` (the SAC v2 actor's state dict, no pickle). The
notebook ``notebooks/05_actor_critic.ipynb`` plots these.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from irl_course.deep.actor_critic_nets import save_state_npz  # noqa: E402
from irl_course.deep.ddpg import ddpg  # noqa: E402
from irl_course.deep.sac import sac  # noqa: E402
from irl_course.utils.atomic import savez_atomic

SEED = 0
CONFIGS = {
    # name: (function, total_steps, keyword arguments)
    "sac_v2": (sac, 6_000, dict(variant="v2")),
    "sac_v1": (sac, 6_000, dict(variant="v1", alpha=0.2)),
    "sac_alpha0": (sac, 6_000, dict(variant="v2", alpha=0.0)),
    "ddpg_thesis_ou": (ddpg, 8_000, dict(actor_hidden=(16, 16, 16), critic_hidden=(32, 32, 32), noise="ou",
                                          noise_sigma=0.2)),
    "ddpg_gaussian": (ddpg, 8_000, dict(noise="gaussian", noise_sigma=0.1)),
    "ddpg_ou": (ddpg, 8_000, dict(noise="ou", noise_sigma=0.2)),
}


def main(names: list[str]) -> None:
    torch.set_num_threads(1)
    out = ROOT / "irl_course" / "data" / "ac_curves_pendulum.npz"
    arrays = dict(np.load(out, allow_pickle=False)) if out.exists() else {}
    for name in names or list(CONFIGS):
        fn, steps, kwargs = CONFIGS[name]
        result = fn("Pendulum-v1", total_steps=steps, seed=SEED, eval_every=500, eval_episodes=10, progress=False,
                    **kwargs)
        h = result.history
        arrays.update({f"{name}/eval_steps": h.eval_steps, f"{name}/eval_mean": h.eval_mean,
                       f"{name}/eval_std": h.eval_std, f"{name}/episode_steps": h.episode_steps,
                       f"{name}/episode_returns": h.episode_returns, f"{name}/log_steps": h["log_steps"],
                       f"{name}/alpha": h["alpha"], f"{name}/entropy": h["entropy"],
                       f"{name}/steps_per_second": np.array(result.steps_per_second)})
        print(f"{name}: final eval {h.eval_mean[-1]:.0f} +- {h.eval_std[-1]:.0f}, "
              f"{result.steps_per_second:.0f} steps/s", flush=True)
        if name == "sac_v2":
            actor = result.actor
            save_state_npz(actor, ROOT / "irl_course" / "data" / "sac_pendulum_actor.npz", obs_dim=3,
                           low=actor.rescale.low.numpy(), high=actor.rescale.high.numpy(),
                           hidden=np.array(result.config["hidden"]), total_steps=steps, seed=SEED)
        savez_atomic(out, **arrays)   # after every run, so a partial regeneration keeps the rest


if __name__ == "__main__":
    main(sys.argv[1:])
