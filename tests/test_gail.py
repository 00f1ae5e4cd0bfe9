import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from portable import assert_k_of_n, seeds

from irl_course.irl.bc import first_episodes
from irl_course.irl.demonstrations import Trajectories
from irl_course.irl.experts import load_expert
from irl_course.irl.gail import (
    discriminator_input,
    discriminator_loss,
    expert_next_states,
    gail,
    reward_from_logits,
    transition_input,
)
from irl_course.irl.wrappers import (
    DiscreteActions,
    FixedHorizon,
    discrete_actions,
    discretize_actions,
    fixed_horizon,
)
from irl_course.utils.envs import evaluate_policy


def test_fixed_horizon_passes_check_env_and_freezes_after_termination():
    env = fixed_horizon("CartPole-v1", 50)()
    check_env(env, skip_render_check=True)
    env = FixedHorizon(gym.make("CartPole-v1"), 50)
    obs, _ = env.reset(seed=0)
    steps, absorbing, frozen, total = 0, 0, None, 0.0
    truncated = False
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(0)  # always push left: falls in ~10 steps
        assert not terminated
        steps += 1
        total += reward
        if info["absorbing"]:
            absorbing += 1
            assert reward == 0.0 and np.array_equal(obs, frozen)
        frozen = obs
    assert steps == 50 and absorbing > 30 and total == 50 - absorbing
    with pytest.raises(ValueError, match="horizon"):
        FixedHorizon(gym.make("CartPole-v1"), 0)


def test_gail_reward_is_positive_and_matches_hand_computation():
    d = 0.8  # D(s, a)
    logit = np.log(d / (1 - d))
    assert reward_from_logits(torch.tensor([logit])).item() == pytest.approx(-np.log(1 - d), rel=1e-5)
    assert reward_from_logits(torch.tensor([logit]), "log_d").item() == pytest.approx(np.log(d), rel=1e-5)
    assert reward_from_logits(torch.tensor([logit]), "logit").item() == pytest.approx(np.log(d) - np.log(1 - d))
    with pytest.warns(DeprecationWarning, match="not AIRL"):  # the old name still works, and says why it went
        assert reward_from_logits(torch.tensor([logit]), "airl").item() == pytest.approx(logit)
    assert torch.all(reward_from_logits(torch.linspace(-20, 20, 41)) > 0)
    with pytest.raises(ValueError, match="reward must be one of"):
        reward_from_logits(torch.zeros(1), "wrong")


def test_discriminator_loss_and_input():
    # expert logit +inf-ish and policy logit -inf-ish: loss ~ 0; swapped: large
    good = discriminator_loss(torch.tensor([10.0]), torch.tensor([-10.0])).item()
    bad = discriminator_loss(torch.tensor([-10.0]), torch.tensor([10.0])).item()
    assert good < 1e-3 and bad > 19
    assert discriminator_loss(torch.zeros(3), torch.zeros(3)).item() == pytest.approx(2 * np.log(2))
    x = discriminator_input(np.zeros((2, 4)), np.array([0, 1]), gym.spaces.Discrete(2))
    assert x.shape == (2, 6) and x[:, 4:].tolist() == [[1.0, 0.0], [0.0, 1.0]]


@pytest.mark.learning
def test_gail_improves_true_return_on_fixed_horizon_cartpole():
    """25k steps of GAIL from 10 expert trajectories: the policy's true return at least doubles from its
    random-ish start and reaches 40 in at least 2 of up to 4 runs (a short run: far from the expert's 500;
    one seed went 16 -> 49.5 on the authors' machine, another 20 -> 225).
    Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 22 of 24 single runs, so 2 of 4 fails about 0.2 % of the time."""
    expert = first_episodes(load_expert("cartpole"), 10)

    def run(s):
        result = gail(fixed_horizon("CartPole-v1", 500), expert, total_steps=25_000, seed=s, progress=False)
        h = result.history
        true = h["true_return"][~np.isnan(h["true_return"])]
        assert set(h) >= {"steps", "d_loss", "d_acc_expert", "gail_reward", "policy_loss"}
        final = evaluate_policy(result.policy, "CartPole-v1", 10, 123 + s)[0]
        return final, true[0], h["d_acc_policy"].max()
    # r[1] < 30: the initial, random-ish policy falls within ~20 steps
    assert_k_of_n((run(s) for s in seeds(0, 1, 2, 3)), lambda r: r[1] < 30 and r[0] >= max(40.0, 2 * r[1]) and r[2] > 0.7, 2,
           "GAIL (final true return, initial, best discriminator accuracy on policy data)")


def test_gail_runs_on_continuous_actions_and_rejects_bad_input():
    expert = first_episodes(load_expert("pendulum"), 2)
    result = gail("Pendulum-v1", expert, total_steps=1024, seed=0, n_envs=2, n_steps=256, progress=False)
    a = result.policy(np.zeros(3, dtype=np.float32))
    assert a.shape == (1,) and np.all(np.abs(a) <= 2)
    assert np.all(np.isfinite(result.history["d_loss"]))
    with pytest.raises(ValueError, match="observations have shape"):
        gail("CartPole-v1", expert, total_steps=100)
    with pytest.raises(ValueError, match="reward must be one of"):
        gail("Pendulum-v1", expert, total_steps=100, reward="nope")


def test_discrete_actions_wrapper_and_discretized_expert():
    env = DiscreteActions(gym.make("Pendulum-v1"), 5)
    check_env(env, skip_render_check=True)
    assert env.action_space == gym.spaces.Discrete(5) and env.levels.tolist() == [-2.0, -1.0, 0.0, 1.0, 2.0]
    expert = first_episodes(load_expert("pendulum"), 2)
    disc = discretize_actions(expert, env.levels)
    assert disc.actions.dtype == np.int64 and disc.actions.shape == (expert.n_steps,)
    # nearest level: the rounding error is at most half a level step (1.0 / 2)
    assert np.max(np.abs(env.levels[disc.actions] - expert.actions[:, 0])) <= 0.5 + 1e-6
    assert np.array_equal(disc.observations, expert.observations)
    with pytest.raises(ValueError, match="bins"):
        DiscreteActions(gym.make("Pendulum-v1"), 1)
    with pytest.raises(TypeError, match="Box action space"):
        DiscreteActions(gym.make("CartPole-v1"), 3)
    with pytest.raises(ValueError, match="1-D continuous actions"):
        discretize_actions(first_episodes(load_expert("cartpole"), 1), env.levels)
    result = gail(discrete_actions("Pendulum-v1", 5), disc, total_steps=512, seed=0, n_envs=2, n_steps=256,
                  progress=False)
    assert result.policy(np.zeros(3, dtype=np.float32)) in range(5)


def test_gail_trpo_normalisation_and_evaluation_options_run():
    expert = first_episodes(load_expert("cartpole"), 2)
    result = gail("CartPole-v1", expert, total_steps=2048, seed=0, policy_optimizer="trpo", n_envs=2,
                  n_steps=512, normalize_obs=True, normalize_reward=True, grad_penalty=1.0, vf_batch_size=128,
                  eval_env="CartPole-v1", eval_every=1024, eval_episodes=2, progress=False)
    h = result.history
    assert h["eval_steps"].tolist() == [1024, 2048]
    assert h["eval_returns"].shape == (2, 2) and h["eval_mean"].shape == (2,)
    assert result.obs_normalizer is not None and result.cpu_seconds > 0 and result.env_steps == 2048
    assert np.all(np.isfinite(h["policy_loss"])) and np.all(np.isfinite(h["value_loss"]))
    with pytest.raises(ValueError, match="policy_optimizer must be one of"):
        gail("CartPole-v1", expert, total_steps=100, policy_optimizer="sac")


def test_gail_same_seed_same_numbers():
    expert = first_episodes(load_expert("cartpole"), 2)
    runs = [gail("CartPole-v1", expert, total_steps=1024, seed=3, n_envs=2, n_steps=256, progress=False)
            for _ in range(2)]
    for key in ("d_loss", "gail_reward", "policy_loss"):
        assert np.array_equal(runs[0].history[key], runs[1].history[key])


def test_gail_policy_settings_are_ppos_and_trpos_own():
    import inspect

    from irl_course.deep.ppo import ppo
    from irl_course.deep.trpo import trpo
    from irl_course.irl.gail import POLICY_DEFAULTS, policy_settings

    for name, trainer in (("ppo", ppo), ("trpo", trpo)):
        settings = policy_settings(name)
        defaults = {k: p.default for k, p in inspect.signature(trainer).parameters.items() if k in settings}
        assert set(settings) == set(defaults) and "total_steps" not in settings and "seed" not in settings
        assert settings == {**defaults, **POLICY_DEFAULTS[name]}   # gail's measured settings over the trainer's
    assert policy_settings("ppo", lr=1e-3, target_kl=0.02)["target_kl"] == 0.02
    expert = first_episodes(load_expert("cartpole"), 1)
    with pytest.raises(TypeError, match="max_kl: not PPO settings"):  # a TRPO setting given to PPO is not ignored
        gail("CartPole-v1", expert, total_steps=100, max_kl=0.02)
    with pytest.raises(TypeError, match="ent_coef: not TRPO settings"):
        gail("CartPole-v1", expert, total_steps=100, policy_optimizer="trpo", ent_coef=0.01)
    with pytest.raises(TypeError, match="d_lrr"):
        gail("CartPole-v1", expert, total_steps=100, d_lrr=1e-3)
    with pytest.raises(ValueError, match="target_kl"):
        gail("CartPole-v1", expert, total_steps=100, target_kl=-1.0)
    # PPO's own options reach GAIL's policy step: clip annealing and the KL early stop
    result = gail("CartPole-v1", expert, total_steps=1024, seed=0, n_envs=2, n_steps=256, clip_anneal=True,
                  target_kl=1e-4, progress=False)
    assert np.isfinite(result.history["approx_kl"]).all() and np.isfinite(result.history["policy_loss"]).all()


def test_gail_rejects_empty_or_mismatched_expert_data():
    empty = Trajectories(np.zeros((1, 4), np.float32), np.zeros(0, np.int64), np.array([0]))
    with pytest.raises(ValueError, match="no \\(state, action\\) pairs"):
        gail("CartPole-v1", empty, total_steps=100)
    with pytest.raises(ValueError, match="outside"):
        gail("CartPole-v1", Trajectories.from_episodes([np.zeros((3, 4))], [[0, 5]]), total_steps=100)
    with pytest.raises(ValueError, match="actions have shape"):
        gail("Pendulum-v1", Trajectories.from_episodes([np.zeros((3, 3))], [np.zeros((2, 2))]), total_steps=100)
    with pytest.raises(TypeError, match="Trajectories"):
        gail("CartPole-v1", {"obs": 1}, total_steps=100)
    with pytest.raises(ValueError, match="grad_penalty"):
        gail("CartPole-v1", first_episodes(load_expert("cartpole"), 1), total_steps=100, grad_penalty=-1.0)


def test_state_only_discriminator_sees_transitions():
    # two hand-made episodes: s' of each pair is the next row of the same episode, never across episodes
    traj = Trajectories.from_episodes([np.arange(12.0).reshape(3, 4), 100 + np.arange(8.0).reshape(2, 4)],
                                      [[0, 1], [1]])
    expected = np.array([[4, 5, 6, 7], [8, 9, 10, 11], [104, 105, 106, 107]])
    np.testing.assert_array_equal(expert_next_states(traj), expected)
    x = transition_input(np.zeros((2, 4)), np.ones((2, 4)))
    assert x.shape == (2, 8) and x.dtype == torch.float32 and x[:, 4:].eq(1).all()
    result = gail(fixed_horizon("CartPole-v1", 500), first_episodes(load_expert("cartpole"), 2), total_steps=1024,
                  seed=0, n_envs=2, n_steps=256, d_input="state_next_state", progress=False)
    assert result.discriminator[0].in_features == 8          # [s, s'] for CartPole's 4-dimensional state
    assert np.isfinite(result.history["d_loss"]).all()
    with pytest.raises(ValueError, match="d_input must be one of"):
        gail("CartPole-v1", first_episodes(load_expert("cartpole"), 1), total_steps=100, d_input="actions")


def test_expert_reset_seeds_are_documented_and_evaluations_avoid_them():
    from irl_course.irl.experts import EXPERT_RESET_SEEDS
    from irl_course.irl.gail import EVAL_SEEDS_FROM

    for name, env_id in (("cartpole", "CartPole-v1"), ("pendulum", "Pendulum-v1")):
        expert, env = load_expert(name), gym.make(env_id)
        starts = expert.observations[expert.obs_starts()]
        recorded = np.stack([env.reset(seed=s)[0] for s in EXPERT_RESET_SEEDS])
        np.testing.assert_allclose(starts, recorded, atol=1e-6)      # the shipped data's starts are these seeds
        evaluated = np.stack([env.reset(seed=EVAL_SEEDS_FROM + s + i)[0] for s in range(3) for i in range(20)])
        gaps = np.abs(evaluated[:, None, :] - starts[None, :, :]).max(axis=2)
        assert gaps.min() > 1e-6                                      # no evaluation starts where the expert did


class Counter(gym.Env):
    """obs = [t]; every episode ends (terminated) after 3 steps, so obs 3 is the final observation."""

    observation_space = gym.spaces.Box(0, 10, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0], np.float32), {}

    def step(self, action):
        self.t += 1
        return np.array([float(self.t)], np.float32), 0.0, self.t == 3, False, {}


def test_policy_next_states_follow_the_env_across_episode_ends():
    from irl_course.deep.distributions import make_critic, make_policy
    from irl_course.deep.pg_common import Collector, make_vector_env
    from irl_course.irl.gail import rollout_next_obs

    envs = make_vector_env(Counter, 2, algorithm="gail")
    collector = Collector(envs, 9, seed=0, device=torch.device("cpu"))
    actor, critic = make_policy(envs.single_observation_space, envs.single_action_space, (8,)), make_critic(1, (8,))
    buf = collector.collect(actor, critic)
    s, s_next = collector.raw_rows[..., 0], rollout_next_obs(collector.raw_rows, collector.raw_obs)[..., 0]
    valid = buf.valid
    assert (~valid).any() and buf.terminated.any()                    # the rollout crosses episode ends
    np.testing.assert_array_equal(s_next[valid], s[valid] + 1)        # s' is the state the step led to, incl. s_T = 3
    np.testing.assert_array_equal(s_next[buf.terminated & valid], 3.0)
    np.testing.assert_array_equal(collector.raw_rows, buf.obs)        # no normaliser: raw rows = buffer rows


def test_discriminator_step_separates_expert_from_policy_inputs():
    from irl_course.deep.nets import mlp
    from irl_course.irl.gail import discriminator_step

    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    x_expert, x_policy = torch.randn(64, 3) + 2.0, torch.randn(64, 3) - 2.0
    d = mlp(3, 1, (16,))
    opt = torch.optim.Adam(d.parameters(), lr=1e-2)
    first = discriminator_step(d, opt, x_expert, x_policy, steps=1, batch_size=32, generator=gen)
    last = discriminator_step(d, opt, x_expert, x_policy, steps=100, batch_size=32, grad_penalty=0.1, generator=gen)
    assert last < 0.5 * first
    with torch.no_grad():
        assert (d(x_expert) > 0).all() and (d(x_policy) < 0).all()   # D > 1/2 on the expert's, < 1/2 on the policy's


def _train_d(d, steps=300, lr=1e-2, **kwargs):
    """Train ``d`` on two well-separated clouds (expert around +2, policy around -2); return their logits."""
    from irl_course.irl.gail import discriminator_step

    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    x_expert, x_policy = torch.randn(64, 3) + 2.0, torch.randn(64, 3) - 2.0
    opt = torch.optim.Adam(d.parameters(), lr=lr)
    discriminator_step(d, opt, x_expert, x_policy, steps=steps, batch_size=32, generator=gen, **kwargs)
    with torch.no_grad():
        return d(x_expert).squeeze(-1), d(x_policy).squeeze(-1)


def test_label_smoothing_keeps_the_logits_of_a_sure_discriminator_finite():
    eps = 0.1
    # the smoothed loss is minimal at logit log((1 - eps) / eps) for the expert, log(eps / (1 - eps)) for the policy
    best = float(np.log((1 - eps) / eps))
    at_best = discriminator_loss(torch.tensor([best]), torch.tensor([-best]), eps).item()
    entropy = -(eps * np.log(eps) + (1 - eps) * np.log(1 - eps))
    assert at_best == pytest.approx(2 * entropy, rel=1e-5)
    for off in (-0.5, 0.5):   # moving either logit off the minimiser costs
        assert discriminator_loss(torch.tensor([best + off]), torch.tensor([-best]), eps).item() > at_best
        assert discriminator_loss(torch.tensor([best]), torch.tensor([-best + off]), eps).item() > at_best
    assert discriminator_loss(torch.tensor([3.0]), torch.tensor([-1.0]), 0.0).item() == pytest.approx(
        discriminator_loss(torch.tensor([3.0]), torch.tensor([-1.0])).item())    # eps = 0: the plain loss
    from irl_course.deep.nets import mlp

    # on separable data a plain D drives the policy's logits far below 0 (its reward -log(1 - D) -> 0);
    # a smoothed one stays near log(eps / (1 - eps)) = -2.2
    plain_e, plain_p = _train_d(mlp(3, 1, (16,)))
    smooth_e, smooth_p = _train_d(mlp(3, 1, (16,)), label_smoothing=eps)
    assert plain_p.mean() < -8 and plain_p.max() < -3 and plain_e.min() > 3
    assert smooth_p.min() > -5 and smooth_p.max() < 0 and smooth_e.max() < 5 and smooth_e.min() > 0   # lowest policy logit measured: -3.7
    assert smooth_p.mean().item() == pytest.approx(-best, abs=0.5)
    expert = first_episodes(load_expert("cartpole"), 1)
    for bad in (-0.1, 0.5):
        with pytest.raises(ValueError, match="d_label_smoothing"):
            gail("CartPole-v1", expert, total_steps=100, d_label_smoothing=bad)


def test_spectral_norm_bounds_the_discriminators_slope():
    from irl_course.irl.gail import make_discriminator

    plain, normed = make_discriminator(3, (32, 32)), make_discriminator(3, (32, 32), spectral_norm=True)
    assert not any(hasattr(m, "parametrizations") for m in plain)
    assert sum(hasattr(m, "parametrizations") for m in normed) == 3          # every linear layer
    _train_d(plain, steps=300, lr=3e-2)
    _train_d(normed, steps=300, lr=3e-2)

    def max_slope(d):   # the largest ||grad_x logit|| over random inputs
        x = (4 * torch.randn(512, 3)).requires_grad_(True)
        grad, = torch.autograd.grad(d(x).sum(), x)
        return grad.norm(dim=1).max().item()
    with torch.no_grad():   # each layer's weight, as the forward pass uses it, has largest singular value ~1
        for m in normed:
            if isinstance(m, torch.nn.Linear):
                assert torch.linalg.matrix_norm(m.weight, ord=2).item() == pytest.approx(1.0, abs=0.05)
    assert max_slope(normed) <= 1.05 < max_slope(plain)
    result = gail(fixed_horizon("CartPole-v1", 500), first_episodes(load_expert("cartpole"), 2), total_steps=1024,
                  seed=0, n_envs=2, n_steps=256, d_spectral_norm=True, d_label_smoothing=0.1, progress=False)
    assert hasattr(result.discriminator[0], "parametrizations") and np.isfinite(result.history["d_loss"]).all()
    with pytest.raises(TypeError, match="d_spectral_norm"):
        gail("CartPole-v1", first_episodes(load_expert("cartpole"), 1), total_steps=100, d_spectral_norm="yes")


@pytest.mark.learning
def test_entropy_bonus_reaches_gails_policy_step():
    # PPO's ent_coef is GAIL's entropy bonus (lambda H(pi) of Ho & Ermon): a large one keeps the policy near uniform
    expert = first_episodes(load_expert("cartpole"), 2)
    entropy = {c: gail(fixed_horizon("CartPole-v1", 500), expert, total_steps=4096, seed=0, n_envs=2, n_steps=256,
                       ent_coef=c, lr=1e-2, progress=False).history["entropy"][-4:].mean() for c in (0.0, 1.0)}
    assert entropy[1.0] > 0.98 * np.log(2) and entropy[0.0] < entropy[1.0] - 0.02
