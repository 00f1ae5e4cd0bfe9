"""Generative Adversarial Imitation Learning (GAIL; Ho & Ermon 2016; thesis §3.4.3 and §8.3).

GAIL plays a two-player game. A discriminator D_w(s, a) in (0, 1) learns to tell expert pairs (label 1)
from the policy's pairs (label 0) by logistic regression,

    max_w  E_expert[log D_w(s, a)] + E_pi[log(1 - D_w(s, a))],                       (GAN objective)

and the policy maximises a reward built from D with any RL algorithm; here PPO-clip (thesis Eq. 3.19,
the default) or TRPO (Eq. 3.17-3.18, as in Ho & Ermon), both from chapter 04. One iteration, alternating:

1. play pi for ``n_steps`` steps in ``n_envs`` env copies (the env's own reward is only recorded);
2. take ``d_steps`` Adam steps on the discriminator loss (optionally with a gradient penalty);
3. replace the rewards of the rollout by r(s, a) from the updated D, then the usual PPO (or TRPO) update.

The reward from D. With D = sigmoid(logit):

* ``"gail"``: r = -log(1 - D) = softplus(logit) > 0 (the default; Ho & Ermon / Kostrikov et al.).
  Always positive, so it is a survival bonus in envs that end on failure: being alive pays.
* ``"log_d"``: r = log D = -softplus(-logit) < 0. Always negative: it pays to end episodes early.
* ``"logit"``: r = log D - log(1 - D) = logit, positive where D calls a pair the expert's and negative where it
  calls it the policy's, so it pays neither to survive nor to end early. For the optimal D of the GAN objective
  it is log(d_E / d_pi), the log ratio of the two occupancy measures. (Once named ``"airl"``; that name
  still works, with a DeprecationWarning. It is not AIRL, Fu, Luo & Levine 2018: AIRL shapes D as
  exp(f) / (exp(f) + pi(a|s)) and rewards f - log pi; here D is an unstructured network.)

The sign biases only matter when episode lengths vary: use :class:`~irl_course.irl.wrappers.FixedHorizon`
to measure what the discriminator itself has learned. ``train_discriminator=False`` is the control
experiment: the reward from an untrained, frozen D.

What D sees (``d_input``): ``"state_action"`` (the default, Ho & Ermon's D(s, a)): discrete actions one-hot,
continuous actions as they are sent to the env (clipped to the bounds); or ``"state_next_state"``: D(s, s'),
transitions without actions, as in imitation from observation (Torabi et al. 2019, GAIfO), for an expert whose
actions were never recorded (a human demonstrator tracked by a VIVE, chapter 09) or live in another action space.

A failure to know: the discriminator can saturate, rejecting every pair the policy makes, so that
-log(1 - D) is about 0 everywhere and the policy step has nothing to climb. Measured results (CartPole under a
fixed horizon, Pendulum, the remedies tried for saturation) are on the benchmarks page (book/generated/benchmarks.md).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from irl_course.deep.distributions import make_critic, make_policy
from irl_course.deep.nets import mlp
from irl_course.deep.normalization import ObsNormalizer, RewardScaler
from irl_course.deep.pg_common import (
    Collector,
    Evaluator,
    finish_history,
    frozen_policy,
    make_adam,
    make_policy_fn,
    make_vector_env,
)
from irl_course.deep.ppo import ppo_settings, ppo_update
from irl_course.deep.trpo import trpo_settings, trpo_update
from irl_course.irl.bc import check_spaces, state_action_pairs
from irl_course.irl.demonstrations import Trajectories
from irl_course.utils.device import resolve_device
from irl_course.utils.envs import make_env, training_eval_seed
from irl_course.utils.history import TrainingHistory
from irl_course.utils.progress import progress as progress_bar
from irl_course.utils.validation import check_nonneg, check_positive, check_positive_int

REWARDS = ("gail", "log_d", "logit")
D_INPUTS = ("state_action", "state_next_state")
# Greedy evaluations reset with seeds from here on: far from the reset seeds the shipped expert demonstrations were
# recorded with (irl_course.irl.experts.EXPERT_RESET_SEEDS), so a policy is never judged on the expert's own starts.
EVAL_SEEDS_FROM = 50_000
POLICY_OPTIMIZERS = ("ppo", "trpo")
# gail()'s policy step where it departs from ppo()'s / trpo()'s defaults: the measured CartPole settings
# (rollouts of 8 x 64 steps, gamma 0.99, GAE 0.95; PPO at a constant 3e-4 and clip 0.2, 10 epochs; TRPO's
# critic fitted by 5 passes of minibatches of 256)
POLICY_DEFAULTS = {
    "ppo": dict(n_envs=8, n_steps=64, n_epochs=10, gamma=0.99, gae_lambda=0.95, lr=3e-4, lr_anneal=False,
                clip_anneal=False),
    "trpo": dict(n_envs=8, n_steps=64, gamma=0.99, gae_lambda=0.95, vf_epochs=5, vf_batch_size=256),
}

# Measured settings per env (see benchmarks/bench_gail.py): ``gail(env, expert, total_steps=...,
# **HYPERPARAMETERS[env_id])``. CartPole's are gail()'s defaults; Pendulum's are chapter 04's PPO settings
# for Pendulum (benchmarks/bench_pg.py, PENDULUM_PPO) with the learning rate held constant.
HYPERPARAMETERS = {
    "CartPole-v1": dict(),
    # chapter 04's PPO settings for Pendulum, with gamma 0.95 instead of 0.9 and a gradient penalty of 1 on D:
    # measured over 3 seeds on unseen starts, these two changes took GAIL from 0 to 3 seeds reaching the target
    "Pendulum-v1": dict(n_envs=4, n_steps=1024, batch_size=256, n_epochs=10, gamma=0.95, gae_lambda=0.95, lr=1e-3,
                        normalize_obs=True, normalize_reward=True, grad_penalty=1.0),
}


@dataclass
class GAILResult:
    """``policy(obs, deterministic=True) -> action`` at the end of training; ``best_policy`` a frozen copy at the
    greedy evaluation with the highest mean return, of tied ones the last (``history["best_eval_step"]``, ``"best_eval_return"``;
    ``None`` without evaluations); ``discriminator(x)`` gives logits of D for x = [s, a] or
    [s, s'] (with ``obs_normalizer``, observations normalised by it; D stays on the CPU). ``train_seconds`` (wall clock) and ``cpu_seconds``
    (``time.process_time``) cover training only, evaluations excluded."""

    policy: Callable
    actor: nn.Module
    critic: nn.Module
    discriminator: nn.Module
    obs_normalizer: ObsNormalizer | None = None
    history: TrainingHistory | None = None
    train_seconds: float = 0.0
    cpu_seconds: float = 0.0
    env_steps: int = 0
    best_policy: Callable | None = None


def discriminator_input(obs: np.ndarray | torch.Tensor, actions, action_space: gym.Space) -> torch.Tensor:
    """x = [s, one_hot(a)] for Discrete actions, [s, a] for Box actions, as float32."""
    obs = torch.as_tensor(np.array(obs, dtype=np.float32))
    if isinstance(action_space, gym.spaces.Discrete):
        a = torch.as_tensor(np.array(actions, dtype=np.int64) - int(action_space.start))
        a = nn.functional.one_hot(a, int(action_space.n)).float()
    else:
        a = torch.as_tensor(np.array(actions, dtype=np.float32)).reshape(len(obs), -1)
    return torch.cat([obs.reshape(len(obs), -1), a], dim=1)


def transition_input(obs, next_obs) -> torch.Tensor:
    """x = [s, s'] as float32: D(s, s') for ``d_input="state_next_state"``."""
    obs, next_obs = np.asarray(obs, dtype=np.float32), np.asarray(next_obs, dtype=np.float32)
    return torch.as_tensor(np.concatenate([obs.reshape(len(obs), -1), next_obs.reshape(len(next_obs), -1)], axis=1))


def rollout_next_obs(rows: np.ndarray, last_obs: np.ndarray) -> np.ndarray:
    """s' of every row of a rollout (``rows``: (n_steps, n_envs, obs_dim)): row t + 1's observation, and for the
    last row the observation the collector stopped at. Under NEXT_STEP autoreset this is right at episode ends
    too: the row after an ending step holds that episode's final observation (and is itself a reset row that
    D never trains on)."""
    return np.concatenate([rows[1:], np.asarray(last_obs, dtype=rows.dtype)[None]], axis=0)


def expert_next_states(expert: Trajectories) -> np.ndarray:
    """s_{t+1} for every (s_t, a_t) pair of :func:`~irl_course.irl.bc.state_action_pairs`, in the same order."""
    keep = np.ones(expert.observations.shape[0], dtype=bool)
    keep[expert.obs_starts()] = False  # drop s_0 of each episode
    return expert.observations[keep]


def discriminator_loss(expert_logits: torch.Tensor, policy_logits: torch.Tensor,
                       label_smoothing: float = 0.0) -> torch.Tensor:
    """Binary cross-entropy with expert label 1, policy label 0: minus the GAN objective above.

    ``label_smoothing`` = eps in [0, 1/2) trains towards the labels 1 - eps and eps instead (two-sided label
    smoothing). Its minimiser is no longer a logit of -inf on pairs only the policy visits but log(eps / (1 - eps)),
    so at that minimiser a D that rejects every policy pair still pays them -log(1 - D) = -log(1 - eps), not 0."""
    bce = nn.functional.binary_cross_entropy_with_logits
    if not label_smoothing:
        return bce(expert_logits, torch.ones_like(expert_logits)) + bce(policy_logits, torch.zeros_like(policy_logits))
    return (bce(expert_logits, torch.full_like(expert_logits, 1.0 - label_smoothing))
            + bce(policy_logits, torch.full_like(policy_logits, label_smoothing)))


def gradient_penalty(discriminator: nn.Module, x_expert: torch.Tensor, x_policy: torch.Tensor,
                     generator: torch.Generator) -> torch.Tensor:
    """E[(||grad_x D(x_hat)||_2 - 1)^2] on random interpolates x_hat of expert and policy inputs (WGAN-GP)."""
    eps = torch.rand(len(x_expert), 1, generator=generator)
    x_hat = (eps * x_expert + (1 - eps) * x_policy).requires_grad_(True)
    grad, = torch.autograd.grad(discriminator(x_hat).sum(), x_hat, create_graph=True)
    return ((grad.norm(dim=1) - 1.0) ** 2).mean()


def discriminator_step(discriminator: nn.Module, optimizer: torch.optim.Optimizer, x_expert: torch.Tensor,
                       x_policy: torch.Tensor, *, steps: int, batch_size: int, grad_penalty: float = 0.0,
                       label_smoothing: float = 0.0, generator: torch.Generator | None = None) -> float:
    """Step 2 of the module docstring: ``steps`` Adam steps on :func:`discriminator_loss` (with
    ``label_smoothing``), each on ``batch_size`` policy inputs and as many expert inputs drawn with replacement
    (plus ``grad_penalty`` x :func:`gradient_penalty` when positive). ``discriminator`` maps x to the logit of D.
    Returns the last loss."""
    # Ho & Ermon 2016, Algorithm 1, line 4 (a gradient step on the discriminator's logistic loss)
    loss_value = float("nan")
    for _ in range(steps):
        pi_idx = torch.randint(len(x_policy), (batch_size,), generator=generator)
        ex_idx = torch.randint(len(x_expert), (batch_size,), generator=generator)
        xe, xp = x_expert[ex_idx], x_policy[pi_idx]
        loss = discriminator_loss(discriminator(xe).squeeze(-1), discriminator(xp).squeeze(-1), label_smoothing)
        if grad_penalty:
            loss = loss + grad_penalty * gradient_penalty(discriminator, xe, xp, generator)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        loss_value = loss.item()
    return loss_value


def make_discriminator(in_dim: int, hidden: Sequence[int] = (64, 64), *, spectral_norm: bool = False) -> nn.Module:
    """D's network: an MLP from x to the logit of D. With ``spectral_norm`` every linear layer is divided by its
    largest singular value (estimated by one power iteration per training forward pass; Miyato et al. 2018), so the
    logit is about 1-Lipschitz in x (ReLU is 1-Lipschitz): D cannot grow arbitrarily sharp, and its reward keeps a slope away
    from the expert's pairs."""
    net = mlp(in_dim, 1, hidden)
    if spectral_norm:
        for i, layer in enumerate(net):
            if isinstance(layer, nn.Linear):
                net[i] = nn.utils.parametrizations.spectral_norm(layer)
    return net


def reward_from_logits(logits: torch.Tensor | np.ndarray, kind: str = "gail") -> torch.Tensor:
    """The policy's reward from D = sigmoid(logits), for ``kind`` one of :data:`REWARDS` (the module docstring
    compares them): ``"gail"`` -log(1 - D), ``"log_d"`` log D, ``"logit"`` log D - log(1 - D)."""
    logits = torch.as_tensor(logits, dtype=torch.float32)
    kind = _reward_kind(kind)
    if kind == "gail":
        return nn.functional.softplus(logits)       # -log(1 - sigmoid(l)) = log(1 + e^l)
    if kind == "log_d":
        return -nn.functional.softplus(-logits)     # log sigmoid(l)
    return logits                                   # log D - log(1 - D) = l


def _reward_kind(kind: str) -> str:
    """``kind`` checked against :data:`REWARDS`; the old name ``"airl"`` becomes ``"logit"`` with a warning."""
    if kind == "airl":
        warnings.warn('reward "airl" is now called "logit": it is the plain logit log D - log(1 - D) of an '
                      "unstructured discriminator, not AIRL's f(s, a) - log pi(a|s) (Fu et al. 2018)",
                      DeprecationWarning, stacklevel=3)
        return "logit"
    if kind not in REWARDS:
        raise ValueError(f"reward must be one of {REWARDS}, got {kind!r}")
    return kind


def policy_settings(policy_optimizer: str = "ppo", **overrides) -> dict:
    """The settings of gail()'s policy step: ppo()'s (or trpo()'s) own defaults, then :data:`POLICY_DEFAULTS`,
    then ``overrides``; checked as ppo() / trpo() check them."""
    if policy_optimizer not in POLICY_OPTIMIZERS:
        raise ValueError(f"policy_optimizer must be one of {POLICY_OPTIMIZERS}, got {policy_optimizer!r}")
    if policy_optimizer == "trpo" and "batch_size" in overrides:
        # gail()'s old keyword: with TRPO it sized the value function's minibatches, trpo()'s vf_batch_size
        warnings.warn("gail(policy_optimizer='trpo', batch_size=...) is now vf_batch_size=..., as trpo() calls it",
                      DeprecationWarning, stacklevel=3)
        overrides["vf_batch_size"] = overrides.pop("batch_size")
    make = ppo_settings if policy_optimizer == "ppo" else trpo_settings
    return make(**{**POLICY_DEFAULTS[policy_optimizer], **overrides})


def gail(env, expert: Trajectories, *, total_steps: int, seed: int = 0, policy_optimizer: str = "ppo",
         reward: str = "gail", train_discriminator: bool = True, d_input: str = "state_action",
         d_hidden: Sequence[int] = (64, 64), d_lr: float = 1e-3, d_steps: int = 5, d_batch_size: int = 256,
         grad_penalty: float = 0.0, d_label_smoothing: float = 0.0, d_spectral_norm: bool = False,
         eval_env=None, eval_every: int = 0, eval_episodes: int = 10, eval_seed: int | None = None,
         progress: bool | None = None, device="auto", **policy_kwargs) -> GAILResult:
    """Imitate ``expert`` in ``env`` (an id or a zero-argument factory, e.g. ``fixed_horizon("CartPole-v1", 500)``).

    The named keywords are GAIL's own; every other keyword is a setting of the policy step and means what it
    means in :func:`~irl_course.deep.ppo.ppo` (``policy_optimizer="ppo"``, PPO-clip, Eq. 3.19) or
    :func:`~irl_course.deep.trpo.trpo` (``"trpo"``, one natural-gradient step per iteration, Eq. 3.17-3.18, as in
    Ho & Ermon), e.g. ``n_envs``, ``n_steps``, ``gamma``, ``lr``, ``clip``, ``target_kl`` or ``max_kl``,
    ``vf_epochs``. Unset ones take :data:`POLICY_DEFAULTS` (the measured CartPole settings) over that trainer's
    defaults (:func:`policy_settings` shows them); :data:`HYPERPARAMETERS` holds the measured ones per env.
    Two settings act on GAIL's parts: ``normalize_obs`` standardises the observations of policy, critic and
    discriminator by running statistics of the policy's rollouts (D sees the expert's and the policy's raw
    observations through the same, current statistics); ``normalize_reward`` divides the reward from D (not
    the env's) by a running std of its discounted return (:class:`RewardScaler`).

    ``d_input``: ``"state_action"`` (D(s, a)) or ``"state_next_state"`` (D(s, s'); see the module docstring).
    Remedies for a D that saturates (all off by default): ``grad_penalty`` (WGAN-GP, :func:`gradient_penalty`),
    ``d_label_smoothing`` (eps of :func:`discriminator_loss`), ``d_spectral_norm`` (:func:`make_discriminator`);
    an entropy bonus on the policy is PPO's ``ent_coef``, the non-vanishing reward ``reward="logit"``.
    ``eval_every > 0``: a greedy evaluation of ``eval_episodes`` episodes (episode i reset with ``eval_seed + i``,
    by default ``seed + EVAL_SEEDS_FROM + i``, never the expert's) on ``eval_env`` (default: a copy of ``env``) every that many env steps; its time
    is not counted in ``train_seconds``.

    ``history`` (a :class:`~irl_course.utils.history.TrainingHistory`) per iteration in its logs: ``steps``, ``true_return`` (mean env return of the episodes finished in the
    iteration, NaN if none), ``d_loss``, ``d_acc_expert``, ``d_acc_policy`` (fraction classified right,
    measured before the update), ``gail_reward`` (mean reward from D), ``policy_loss``, ``value_loss``,
    ``entropy``, ``approx_kl``; per evaluation ``eval_steps``, ``eval_returns``, ``eval_mean``; per training episode
    ``episode_steps``, ``episode_returns``.
    """
    s = policy_settings(policy_optimizer, **policy_kwargs)
    reward = _reward_kind(reward)
    if d_input not in D_INPUTS:
        raise ValueError(f"d_input must be one of {D_INPUTS}, got {d_input!r}")
    check_positive_int(total_steps=total_steps, d_steps=d_steps, d_batch_size=d_batch_size)
    check_positive(d_lr=d_lr), check_nonneg(grad_penalty=grad_penalty)
    if not 0.0 <= d_label_smoothing < 0.5:
        raise ValueError(f"d_label_smoothing must be in [0, 0.5), got {d_label_smoothing!r}")
    if not isinstance(d_spectral_norm, bool):
        raise TypeError(f"d_spectral_norm must be True or False, got {d_spectral_norm!r}")
    n_envs, n_steps, gamma, gae_lambda = s["n_envs"], s["n_steps"], s["gamma"], s["gae_lambda"]
    device = resolve_device(device)
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    envs = make_vector_env(env, n_envs, algorithm="gail")
    act_space = envs.single_action_space
    exp_obs, exp_act = state_action_pairs(expert)
    check_spaces(exp_obs, exp_act, envs.envs[0] if hasattr(envs, "envs") else make_env(env))

    actor = make_policy(envs.single_observation_space, act_space, s["hidden"], activation=s["activation"],
                        log_std_init=s["log_std_init"], algorithm="gail").to(device)
    critic = make_critic(envs.single_observation_space.shape[0], s["hidden"], activation=s["activation"]).to(device)
    if policy_optimizer == "ppo":  # one Adam for actor and critic (PPO's joint loss)
        optimizer = make_adam([*actor.parameters(), *critic.parameters()], s["lr"])
    else:                          # TRPO steps the actor itself; Adam only fits the critic
        optimizer = make_adam(critic.parameters(), s["vf_lr"])
    exp_next = expert_next_states(expert) if d_input == "state_next_state" else None

    def d_features(obs, actions, next_obs) -> torch.Tensor:   # x = [s, a] or [s, s']
        if d_input == "state_action":
            return discriminator_input(obs, actions, act_space)
        return transition_input(obs, next_obs)

    d_in = d_features(exp_obs[:1], exp_act[:1], None if exp_next is None else exp_next[:1]).shape[1]
    discriminator = make_discriminator(d_in, d_hidden, spectral_norm=d_spectral_norm)  # logit of D(s, a) or D(s, s')
    d_optimizer = torch.optim.Adam(discriminator.parameters(), lr=d_lr)
    collector = Collector(envs, n_steps, seed=seed, device=device, normalize_obs=s["normalize_obs"], gamma=gamma)
    reward_scaler = RewardScaler(n_envs, gamma) if s["normalize_reward"] else None
    policy_fn = make_policy_fn(actor, collector.obs_normalizer, device)
    # evaluation resets use seeds seed + EVAL_SEEDS_FROM + i, never the shipped experts' 10_000 .. 10_024
    evaluator = Evaluator(eval_env, env, eval_every, eval_episodes,
                          training_eval_seed(seed, eval_seed, base=EVAL_SEEDS_FROM),
                          snapshot=lambda: frozen_policy(actor, collector.obs_normalizer, device), batched=True)

    def d_logits(x: torch.Tensor) -> torch.Tensor:
        return discriminator(x).squeeze(-1)

    def policy_step(data: dict, it: int) -> dict:                   # chapter 04's update on D's rewards
        if policy_optimizer == "trpo":                               # Eq. 3.17-3.18
            return trpo_update(actor, critic, optimizer, data, max_kl=s["max_kl"], cg_iters=s["cg_iters"],
                               damping=s["damping"], backtrack_iters=s["backtrack_iters"],
                               vf_epochs=s["vf_epochs"], vf_batch_size=s["vf_batch_size"],
                               normalize_advantages=s["normalize_advantages"], generator=generator)
        frac = 1.0 - it / n_iters  # linear annealing, as in ppo()
        for group in optimizer.param_groups:
            group["lr"] = s["lr"] * (frac if s["lr_anneal"] else 1.0)
        return ppo_update(actor, critic, optimizer, data, n_epochs=s["n_epochs"], batch_size=s["batch_size"],
                          clip=s["clip"] * (frac if s["clip_anneal"] else 1.0), vf_coef=s["vf_coef"],
                          ent_coef=s["ent_coef"], max_grad_norm=s["max_grad_norm"], target_kl=s["target_kl"],
                          normalize_advantages=s["normalize_advantages"], generator=generator)   # Eq. 3.19

    n_iters = max(1, int(np.ceil(total_steps / (n_envs * n_steps))))
    logs = {k: [] for k in ("steps", "true_return", "d_loss", "d_acc_expert", "d_acc_policy", "gail_reward",
                            "policy_loss", "value_loss", "entropy", "approx_kl")}
    start, cpu_start, eval_cpu = time.perf_counter(), time.process_time(), 0.0
    for it in progress_bar(range(n_iters), desc="GAIL", disable=None if progress is None else not progress):
        n_episodes_before = len(collector.ep_returns)
        buf = collector.collect(actor, critic)                                    # step 1: rollout
        valid = buf.valid.reshape(-1)
        env_actions = actor.to_env(buf.actions.reshape(-1, *buf.actions.shape[2:]))
        # D sees expert and policy observations through the same (current) normaliser, from the raw rows
        norm = collector.obs_normalizer or (lambda o: np.asarray(o, dtype=np.float32))
        raw = collector.raw_rows
        next_obs = None
        if d_input == "state_next_state":
            next_obs = norm(rollout_next_obs(raw, collector.raw_obs).reshape(-1, raw.shape[-1]))
        x_all = d_features(norm(raw.reshape(-1, raw.shape[-1])), env_actions, next_obs)
        x_policy = x_all[torch.as_tensor(valid)]
        x_expert_all = d_features(norm(exp_obs), exp_act, None if exp_next is None else norm(exp_next))

        with torch.no_grad():  # accuracy of D before this update (threshold D = 1/2, i.e. logit 0)
            idx = torch.randint(len(x_expert_all), (len(x_policy),), generator=generator)
            acc_e = (d_logits(x_expert_all[idx]) > 0).float().mean().item()
            acc_p = (d_logits(x_policy) < 0).float().mean().item()
        d_loss_value = float("nan")
        if train_discriminator:                                                   # step 2: update D
            d_loss_value = discriminator_step(discriminator, d_optimizer, x_expert_all, x_policy, steps=d_steps,
                                              batch_size=d_batch_size, grad_penalty=grad_penalty,
                                              label_smoothing=d_label_smoothing, generator=generator)

        with torch.no_grad():                                                     # step 3: reward from D
            r = reward_from_logits(d_logits(x_all), reward).numpy().reshape(buf.rewards.shape)
        r = np.where(buf.valid, r, 0.0)
        if reward_scaler is not None:  # row by row, in the order the steps happened
            done = buf.terminated | buf.truncated
            learn_r = np.stack([reward_scaler(r[t], done[t], buf.valid[t]) for t in range(n_steps)])
        else:
            learn_r = r
        buf.rewards[:] = learn_r
        buf.finish(collector.last_values, gamma=gamma, lam=gae_lambda)
        info = policy_step(buf.tensors(device), it)

        finished = collector.ep_returns[n_episodes_before:]
        logs["steps"].append(collector.total_steps)
        logs["true_return"].append(float(np.mean(finished)) if finished else float("nan"))
        logs["d_loss"].append(d_loss_value)
        logs["d_acc_expert"].append(acc_e)
        logs["d_acc_policy"].append(acc_p)
        logs["gail_reward"].append(float(r[buf.valid].mean()))
        for key in ("policy_loss", "value_loss", "entropy", "approx_kl"):
            logs[key].append(float(info[key]))
        eval_cpu_start = time.process_time()
        evaluator.maybe(collector.total_steps, policy_fn)
        eval_cpu += time.process_time() - eval_cpu_start
    train_seconds = time.perf_counter() - start - evaluator.seconds  # evaluations are not training time
    cpu_seconds = time.process_time() - cpu_start - eval_cpu
    evaluator.maybe(collector.total_steps, policy_fn, force=True)  # always judge the final policy too
    envs.close()
    return GAILResult(policy=policy_fn, actor=actor, critic=critic, discriminator=discriminator,
                      obs_normalizer=collector.obs_normalizer, history=finish_history(logs, collector, evaluator),
                      train_seconds=train_seconds, cpu_seconds=cpu_seconds, env_steps=collector.total_steps,
                      best_policy=evaluator.best_policy)
