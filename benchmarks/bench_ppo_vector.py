"""PPO end to end on the meat-hook task: env steps per second with the batched vector env against SyncVectorEnv.

    .venv/bin/python -m benchmarks ppo_vector             # 8, 64 and 256 envs, N = 2 and 100
    .venv/bin/python -m benchmarks.bench_ppo_vector --envs 8 --viapoints 2

Both sides run the same PPO (:func:`irl_course.deep.ppo.ppo`, the capstone's settings of
:data:`irl_course.capstone.methods.ppo.PPO_SETTINGS`, one torch thread) for the same number of rollouts of 150
steps per env; what differs is the environment: :class:`~irl_course.robot.envs.meat_hook_env.MeatHookVectorEnv`
(one numpy call per step for all envs) or Gymnasium's ``SyncVectorEnv`` of ``TCPMeatHookEnv`` copies (a Python
loop over them), each behind the same unit-action wrapper. Prints one JSON line per configuration: training
env steps per second (wall clock of the training loop, network updates included) and the speed-up.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402
import torch  # noqa: E402

from benchmarks._common import emit, machine  # noqa: E402
from irl_course.capstone.methods.ppo import PPO_SETTINGS  # noqa: E402
from irl_course.deep.ppo import ppo  # noqa: E402
from irl_course.robot.envs.meat_hook_env import MeatHookVectorEnv, ScaledActions, ScaledVectorActions, TCPMeatHookEnv  # noqa: E402


def rate(envs, n_envs: int, rollouts: int) -> float:
    settings = dict(PPO_SETTINGS, n_envs=n_envs, batch_size=min(300 * max(1, n_envs // 8), 150 * n_envs))
    steps = rollouts * settings["n_steps"] * n_envs
    start = time.perf_counter()
    res = ppo(envs, total_steps=steps, seed=0, progress=False, device="cpu", **settings)
    return res.env_steps / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_ppo_vector", description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", nargs="+", type=int, default=[8, 64, 256])
    ap.add_argument("--viapoints", nargs="+", type=int, default=[2, 100])
    ap.add_argument("--rollouts", type=int, default=3)
    args = ap.parse_args([] if argv is None else argv)     # python -m benchmarks ppo_vector: the defaults
    torch.set_num_threads(1)
    for n in args.viapoints:
        for e in args.envs:
            batched = ScaledVectorActions(MeatHookVectorEnv(e, viapoints=n))
            sync = gym.vector.SyncVectorEnv([lambda: ScaledActions(TCPMeatHookEnv(viapoints=n))] * e,
                                            autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
            fast, slow = rate(batched, e, args.rollouts), rate(sync, e, args.rollouts)
            emit({"bench": "ppo_vector", "viapoints": n, "num_envs": e, "vector_env_steps_per_s": round(fast),
                  "sync_vector_env_steps_per_s": round(slow), "speedup": round(fast / slow, 2),
                  "torch_threads": 1, "machine": machine()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
