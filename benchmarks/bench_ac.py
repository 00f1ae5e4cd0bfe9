"""Chapter 05 benchmarks: DDPG and SAC on Pendulum-v1, and the speed choices behind them.

    python -m benchmarks ac                     # everything (long: ~30 min on 2 shared cores)
    python benchmarks/bench_ac.py sac ddpg      # selected parts: sac, sac_v1, ddpg, td3, twin, adam
    python benchmarks/bench_ac.py sac --seeds 0 # one seed

Each algorithm line reports, per seed: the first env step at which a 10-episode deterministic
evaluation (every 1000 steps) reaches >= -200, the final 20-episode deterministic mean +- std, the
wall-clock and CPU seconds of training (evaluations excluded) and env steps/s. Network sizes
256x256 (ReLU), batch 256, one gradient step per env step. Reference (SB3 RL-Zoo, same sizes and
update ratio): solved at ~5k (SAC) / ~13k (DDPG) steps, ~51 / ~133 env steps/s on this machine.
"""

from __future__ import annotations

import sys
import time

import torch

try:
    from benchmarks._common import emit
except ImportError:  # run as a script
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    from benchmarks._common import emit

RUNS = {
    "sac": dict(algo="sac", steps=8_000, kwargs=dict(variant="v2")),
    "sac_v1": dict(algo="sac", steps=8_000, kwargs=dict(variant="v1")),
    "ddpg": dict(algo="ddpg", steps=15_000, kwargs=dict()),
    "td3": dict(algo="td3", steps=15_000, kwargs=dict()),
}


def bench_algorithm(name: str, seeds) -> None:
    from irl_course import evaluate_policy
    from irl_course.deep.ddpg import ddpg, eval_env_copies, evaluate_actor, first_step_reaching
    from irl_course.deep.sac import sac
    from irl_course.deep.td3 import td3

    spec = RUNS[name]
    fn = {"sac": sac, "ddpg": ddpg, "td3": td3}[spec["algo"]]
    for seed in seeds:
        result = fn("Pendulum-v1", total_steps=spec["steps"], seed=seed, eval_every=1_000, eval_episodes=10,
                    progress=False, **spec["kwargs"])
        final = evaluate_actor(result.actor, eval_env_copies(__import__("gymnasium").make("Pendulum-v1"), 20),
                               seed=50_000)
        emit({"bench": f"ac_{name}", "env": "Pendulum-v1", "seed": seed, "total_steps": spec["steps"],
              "first_step_ge_-200": first_step_reaching(result.history, -200.0),
              "final_mean": round(float(final.mean()), 1), "final_std": round(float(final.std()), 1),
              "best_eval_step": result.history.best_eval_step,
              "best_heldout_mean": (None if result.best_policy is None    # no evaluation ran: no best policy
                                    else round(evaluate_policy(result.best_policy, "Pendulum-v1", 20)[0], 1)),
              "wall_s": round(result.train_seconds, 1), "cpu_s": round(result.cpu_seconds, 1),
              "steps_per_s": round(result.steps_per_second, 1),
              "steps_per_cpu_s": round(spec["steps"] / result.cpu_seconds, 1),
              "eval_curve": [round(float(x)) for x in result.history.eval_mean],
              "config": {k: v for k, v in result.config.items()}, "torch_threads": torch.get_num_threads()})


def _thread_ms(fn, n: int = 200) -> float:
    fn()
    start = time.thread_time()
    for _ in range(n):
        fn()
    return (time.thread_time() - start) / n * 1e3


def bench_twin() -> None:
    """Twin critics at 256x256, batch 256: stacked weights (one baddbmm per layer) vs two networks."""
    from irl_course.deep.actor_critic_nets import EnsembleQ, QCritic

    o, a = torch.randn(256, 3), torch.randn(256, 1)
    ens = EnsembleQ(3, 1, (256, 256), 2)
    q1, q2 = QCritic(3, 1, (256, 256)), QCritic(3, 1, (256, 256))

    def stacked_fn():
        ens(o, a).min(0).values.sum().backward()

    def separate_fn():
        torch.minimum(q1(o, a), q2(o, a)).sum().backward()

    stacked, separate = [], []
    for _ in range(15):   # interleaved rounds, best of each: robust to a shared, noisy machine
        stacked.append(_thread_ms(stacked_fn, 50))
        separate.append(_thread_ms(separate_fn, 50))
    emit({"bench": "ac_twin_critic_fwd_bwd", "hidden": [256, 256], "batch": 256,
          "stacked_ms": round(min(stacked), 3), "separate_ms": round(min(separate), 3),
          "stacked_median_ms": round(float(sorted(stacked)[7]), 3),
          "separate_median_ms": round(float(sorted(separate)[7]), 3),
          "speedup": round(min(separate) / min(stacked), 2), "clock": "thread CPU time, best of 15 rounds"})


def bench_adam() -> None:
    """One Adam step over a 256x256 twin critic: default, foreach=False, foreach=True, fused=True."""
    from irl_course.deep.actor_critic_nets import EnsembleQ

    ens = EnsembleQ(3, 1, (256, 256), 2)
    ens(torch.randn(256, 3), torch.randn(256, 1)).sum().backward()
    out = {}
    for label, kw in [("default", {}), ("for_loop", {"foreach": False}), ("foreach", {"foreach": True}),
                      ("fused", {"fused": True})]:
        opt = torch.optim.Adam(ens.parameters(), lr=1e-3, **kw)
        out[label + "_ms"] = round(_thread_ms(opt.step), 3)
    emit({"bench": "ac_adam_step", "params": sum(p.numel() for p in ens.parameters()), **out,
          "clock": "thread CPU time"})


def main(argv: list[str] | None = None) -> None:
    argv = [a for a in (sys.argv[1:] if argv is None else argv) if a != "ac"]  # "ac": via python -m benchmarks
    torch.set_num_threads(1)
    seeds = [0, 1, 2]
    if "--seeds" in argv:
        i = argv.index("--seeds")
        seeds = [int(s) for s in argv[i + 1].split(",")]
        del argv[i:i + 2]
    parts = argv or ["twin", "adam", "sac", "ddpg", "sac_v1", "td3"]
    for part in parts:
        if part == "twin":
            bench_twin()
        elif part == "adam":
            bench_adam()
        elif part in RUNS:
            bench_algorithm(part, seeds)
        else:
            raise SystemExit(f"unknown part {part!r}; choose from twin, adam, {', '.join(RUNS)}")


if __name__ == "__main__":
    main()
