"""Pre-train DDPG in the TCP simulation, fine-tune it in PyBullet (thesis §7.4, Figure 7.9).

The thesis proposes to do most of the training in the fast TCP simulation (§7.3), then load the trained
weights into the physics simulation and continue there "with hyper-parameters such that it does not
explicitly take random actions", and only then go to the real robot. It never measured whether this pays
off. This module measures it against training in PyBullet alone:

* :func:`pretrain_finetune` - DDPG on ``TCPReachContinuous``, then the *same* actor, critic and target
  networks continue on ``UR5ReachContinuous`` (a fresh replay buffer, no uniform-random warm-up, lower
  exploration noise);
* :func:`train_from_scratch` - DDPG on ``UR5ReachContinuous`` only.

Why not just call :func:`irl_course.deep.ddpg.ddpg` twice? It builds its networks itself and has no way to
start from given weights (it would need ``actor=`` / ``critic=`` keyword arguments, or an
``initial_state=`` dict of state dicts). So :func:`train_ddpg` below is a compact DDPG loop built from the
same parts (``DeterministicActor``, ``QCritic``, ``ReplayBuffer``, ``make_noise``, ``polyak_update``,
Algorithm 3 line by line as in ``ddpg.py``) that takes the networks as arguments and evaluates the
*success rate* (the fraction of evaluation episodes that end within the goal tolerance), which
``ddpg.py``'s history does not record.

The task: the thesis's start with a **random goal** each episode, success within ``TOLERANCE`` = 0.05 m.
With the thesis's fixed start and goal both simulators are deterministic, so all ten evaluation episodes are
the same episode and the "success rate" can only be 0 or 1; random goals make it a rate and ask the policy
to generalise.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from irl_course.deep.actor_critic_nets import (
    DeterministicActor,
    QCritic,
    box_bounds,
    freeze,
)
from irl_course.deep.buffers import ReplayBuffer
from irl_course.deep.ddpg import ddpg_update, make_adam, to_tensors
from irl_course.deep.noise import make_noise
from irl_course.robot.envs.tcp_sim import TCPReachEnv
from irl_course.robot.envs.ur5_pybullet import UR5ReachEnv

EVAL_SEED = 10_000
# Success radius of the study (m). The envs' default is 0.02 m; at that radius this small DDPG (64x64, up to
# 20k TCP steps, measured) gets within ~7 cm on average but rarely inside 2 cm, so a 0.02 m success rate
# stays near 0 for both arms and compares nothing. 0.05 m is the radius used here; pass tolerance=0.02 for
# the thesis's.
TOLERANCE = 0.05


@dataclass
class Nets:
    """The four DDPG networks (Algorithm 3, lines 1-2): what is carried from one simulator to the other."""

    actor: DeterministicActor
    critic: QCritic
    actor_targ: DeterministicActor
    critic_targ: QCritic

    @classmethod
    def build(cls, env, *, seed: int, hidden: Sequence[int] = (64, 64)) -> Nets:
        torch.manual_seed(seed)
        low, high = box_bounds(env.action_space)
        obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
        actor = DeterministicActor(obs_dim, low, high, hidden)
        critic = QCritic(obs_dim, act_dim, hidden)
        actor_targ, critic_targ = copy.deepcopy(actor), copy.deepcopy(critic)
        freeze(actor_targ), freeze(critic_targ)
        return cls(actor, critic, actor_targ, critic_targ)

    def state_dicts(self) -> dict:
        return {k: {n: t.clone() for n, t in getattr(self, k).state_dict().items()}
                for k in ("actor", "critic", "actor_targ", "critic_targ")}


@dataclass
class History:
    """One arm of the study. ``eval_steps`` count env steps in the *PyBullet* simulator only (the
    pre-trained arm's first entry, at step 0, is the policy straight out of the TCP simulation)."""

    eval_steps: np.ndarray
    success_rate: np.ndarray      # fraction of evaluation episodes ending within the goal tolerance
    mean_return: np.ndarray       # their mean undiscounted return
    final_distance: np.ndarray    # their mean final distance to the goal (m)
    seconds: dict = field(default_factory=dict)   # training wall-clock per simulator (env steps + updates,
                                                  # no evaluations): {"tcp": s, "pybullet": s}
    pretrain: dict = field(default_factory=dict)  # the TCP phase's own evaluation curve (pretrain arm)
    nets: Nets | None = None

    def steps_to(self, threshold: float = 0.9) -> int | None:
        """The first PyBullet env step at which the success rate is ``>= threshold`` (None if never)."""
        hits = np.flatnonzero(self.success_rate >= threshold)
        return int(self.eval_steps[hits[0]]) if hits.size else None


def make_reach(sim: str, **kwargs):
    """The continuous reach task from the thesis's start to a random goal, in ``"tcp"`` or ``"pybullet"``."""
    kwargs = {"continuous": True, "random_goal": True, **kwargs}
    if sim == "tcp":
        return TCPReachEnv(**kwargs)
    if sim == "pybullet":
        return UR5ReachEnv(**kwargs)
    raise ValueError(f"sim must be 'tcp' or 'pybullet', got {sim!r}")


@torch.no_grad()
def evaluate_success(actor, env, *, episodes: int = 10, seed: int = EVAL_SEED) -> tuple[float, float, float]:
    """(success rate, mean return, mean final distance in m) of the deterministic actor over ``episodes``
    episodes with seeds ``seed, seed + 1, ...`` (the same goals for every policy evaluated)."""
    successes, returns, distances = [], [], []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        ret, done = 0.0, False
        while not done:
            a = actor(torch.as_tensor(obs, dtype=torch.float32)).numpy()
            obs, r, terminated, truncated, info = env.step(a)
            ret += float(r)
            done = terminated or truncated
        successes.append(bool(info["is_success"])), returns.append(ret), distances.append(info["distance"])
    return float(np.mean(successes)), float(np.mean(returns)), float(np.mean(distances))


def train_ddpg(env, nets: Nets, *, steps: int, seed: int, learning_starts: int = 500, noise_sigma: float = 0.2,
               actor_lr: float = 1e-3, critic_lr: float = 1e-3, gamma: float = 0.98, tau: float = 0.005,
               batch_size: int = 128, eval_env=None, eval_every: int = 1_000, eval_episodes: int = 10,
               eval_at_start: bool = False) -> tuple[dict, float]:
    """DDPG (Algorithm 3, as :func:`irl_course.deep.ddpg.ddpg`) on ``env``, training ``nets`` in place.

    Returns the evaluation curve ``{"steps", "success_rate", "mean_return", "final_distance"}`` (on
    ``eval_env``, every ``eval_every`` steps) and the wall-clock seconds of training without evaluations.
    """
    if steps < 0 or learning_starts < 0:
        raise ValueError(f"need steps >= 0 and learning_starts >= 0, got {steps}, {learning_starts}")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    low, high = box_bounds(env.action_space)
    half = (high - low) / 2
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    actor, critic, actor_targ, critic_targ = nets.actor, nets.critic, nets.actor_targ, nets.critic_targ
    actor_opt, critic_opt = make_adam(actor.parameters(), actor_lr), make_adam(critic.parameters(), critic_lr)
    buffer = ReplayBuffer(max(steps, 1), (obs_dim,), action_shape=(act_dim,), action_dtype=np.float32)
    explore = make_noise("gaussian", (act_dim,), sigma=noise_sigma, seed=seed)
    curve = {k: [] for k in ("steps", "success_rate", "mean_return", "final_distance")}

    def evaluate(t):
        s, r, d = evaluate_success(actor, eval_env, episodes=eval_episodes)
        for k, v in zip(curve, (t, s, r, d)):
            curve[k].append(v)

    if eval_env is not None and eval_at_start:
        evaluate(0)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    train_time = 0.0
    start = time.perf_counter()
    for t in range(1, steps + 1):                                               # lines 3-4
        if t <= learning_starts:
            a = env.action_space.sample()
        else:                                                                   # line 5: mu(s) + noise
            with torch.no_grad():
                a = actor(torch.as_tensor(obs, dtype=torch.float32)).numpy()
            a = np.clip(a + half * explore(), low, high).astype(np.float32)
        next_obs, r, terminated, truncated, _ = env.step(a)                     # line 6
        buffer.add(obs, a, r, next_obs, terminated)                             # line 7
        obs = env.reset()[0] if terminated or truncated else next_obs
        if t > learning_starts and len(buffer) >= batch_size:                   # lines 8-12, as in ddpg()
            ddpg_update(actor, critic, actor_targ, critic_targ, actor_opt, critic_opt,
                        to_tensors(buffer.sample(batch_size, rng), "cpu"), gamma=gamma, tau=tau)
        if eval_env is not None and eval_every > 0 and (t % eval_every == 0 or t == steps):
            train_time += time.perf_counter() - start
            evaluate(t)
            start = time.perf_counter()
    train_time += time.perf_counter() - start
    return {k: np.asarray(v) for k, v in curve.items()}, train_time


def pretrain_finetune(*, pretrain_steps: int = 6_000, finetune_steps: int = 4_000, seed: int = 0,
                      hidden: Sequence[int] = (64, 64), tolerance: float = TOLERANCE, finetune_sigma: float = 0.05,
                      eval_every: int = 1_000, eval_episodes: int = 10, **ddpg_kwargs) -> History:
    """Thesis §7.4: DDPG in the TCP simulation for ``pretrain_steps``, then the same networks continue in
    PyBullet for ``finetune_steps`` with no random warm-up and exploration noise ``finetune_sigma``."""
    tcp, tcp_eval = make_reach("tcp", tolerance=tolerance), make_reach("tcp", tolerance=tolerance)
    ur5, ur5_eval = make_reach("pybullet", tolerance=tolerance), make_reach("pybullet", tolerance=tolerance)
    try:
        nets = Nets.build(tcp, seed=seed, hidden=hidden)
        pre_curve, tcp_seconds = train_ddpg(tcp, nets, steps=pretrain_steps, seed=seed, eval_env=tcp_eval,
                                            eval_every=eval_every, eval_episodes=eval_episodes, **ddpg_kwargs)
        curve, ur5_seconds = train_ddpg(ur5, nets, steps=finetune_steps, seed=seed + 1, learning_starts=0,
                                        noise_sigma=finetune_sigma, eval_env=ur5_eval, eval_every=eval_every,
                                        eval_episodes=eval_episodes, eval_at_start=True, **ddpg_kwargs)
    finally:
        ur5.close(), ur5_eval.close()
    return History(curve["steps"], curve["success_rate"], curve["mean_return"], curve["final_distance"],
                   seconds={"tcp": tcp_seconds, "pybullet": ur5_seconds}, pretrain=pre_curve, nets=nets)


def train_from_scratch(*, steps: int = 10_000, seed: int = 0, hidden: Sequence[int] = (64, 64),
                       tolerance: float = TOLERANCE, eval_every: int = 1_000, eval_episodes: int = 10,
                       **ddpg_kwargs) -> History:
    """The baseline: DDPG in PyBullet only, from freshly initialised networks."""
    ur5, ur5_eval = make_reach("pybullet", tolerance=tolerance), make_reach("pybullet", tolerance=tolerance)
    try:
        nets = Nets.build(ur5, seed=seed, hidden=hidden)
        curve, seconds = train_ddpg(ur5, nets, steps=steps, seed=seed, eval_env=ur5_eval,
                                    eval_every=eval_every, eval_episodes=eval_episodes, eval_at_start=True,
                                    **ddpg_kwargs)
    finally:
        ur5.close(), ur5_eval.close()
    return History(curve["steps"], curve["success_rate"], curve["mean_return"], curve["final_distance"],
                   seconds={"tcp": 0.0, "pybullet": seconds}, nets=nets)


def demo_step(seed: int) -> None:
    """Chapter 10, thesis §7.4 in ~10 s: 3,000 DDPG steps in the TCP sim, then that policy in PyBullet
    against a fresh one."""
    import matplotlib.pyplot as plt

    from irl_course.utils import plotting

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        tcp, ur5 = make_reach("tcp"), make_reach("pybullet")
        nets = Nets.build(tcp, seed=seed)
        _, tcp_seconds = train_ddpg(tcp, nets, steps=3_000, seed=seed)
        trained = evaluate_success(nets.actor, ur5)
        fresh = evaluate_success(Nets.build(tcp, seed=seed + 1).actor, ur5)
        ur5.close()
    finally:
        torch.set_num_threads(threads)
    print(f"transfer: DDPG trained 3000 steps in the TCP sim ({tcp_seconds:.1f} s) ends {trained[2]:.3f} m from "
          f"random goals in PyBullet (success {trained[0]:.1f}) vs {fresh[2]:.3f} m untrained (success {fresh[0]:.1f})")
    plotting.use_style()
    fig, ax = plt.subplots(figsize=(4.8, 3.4))
    ax.bar(["untrained", "TCP-trained"], [fresh[2], trained[2]], color=["C0", "C1"])
    ax.set_ylabel("mean final distance to goal (m)")
    ax.set_xlabel("policy, evaluated in PyBullet (-)")
    ax.set_title("Thesis §7.4: a TCP-sim policy in PyBullet")
    plotting.save_figure(fig, "ch10_transfer_demo")
    plt.close(fig)
