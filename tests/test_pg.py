"""VPG, TRPO and PPO: the pieces (distributions, CG, Fisher products, the TRPO step) and short trainings."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from portable import assert_k_of_n, float_tol, seed, seeds

from irl_course.deep.distributions import CategoricalDist, DiagGaussianDist, GaussianPolicy, check_spaces, make_policy
from irl_course.deep.normalization import ObsNormalizer, RunningMeanStd
from irl_course.deep.ppo import ppo, ppo_clip_loss
from irl_course.deep.trpo import conjugate_gradient, fisher_vector_product, flat_params, trpo, trpo_step
from irl_course.deep.vpg import vpg


@pytest.fixture(autouse=True)
def one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


# -- distributions -----------------------------------------------------------------------------
def test_distributions_agree_with_torch():
    torch.manual_seed(0)
    mean, log_std = torch.randn(5, 3), torch.randn(3) * 0.3
    ours = DiagGaussianDist(mean, log_std)
    ref = torch.distributions.Normal(mean, log_std.exp())
    a = ours.sample()
    torch.testing.assert_close(ours.log_prob(a), ref.log_prob(a).sum(-1))
    torch.testing.assert_close(ours.entropy(), ref.entropy().sum(-1))
    other = DiagGaussianDist(mean + 0.5, log_std - 0.2)
    ref_other = torch.distributions.Normal(mean + 0.5, (log_std - 0.2).exp())
    torch.testing.assert_close(ours.kl(other), torch.distributions.kl_divergence(ref, ref_other).sum(-1))

    logits = torch.randn(5, 4)
    cat, cat_ref = CategoricalDist(logits), torch.distributions.Categorical(logits=logits)
    b = torch.tensor([0, 1, 2, 3, 1])
    torch.testing.assert_close(cat.log_prob(b), cat_ref.log_prob(b))
    torch.testing.assert_close(cat.entropy(), cat_ref.entropy())
    other_cat = torch.distributions.Categorical(logits=logits.flip(-1))
    torch.testing.assert_close(cat.kl(CategoricalDist(logits.flip(-1))),
                               torch.distributions.kl_divergence(cat_ref, other_cat))


def test_categorical_samples_follow_the_probabilities():
    torch.manual_seed(0)
    logits = torch.log(torch.tensor([[0.1, 0.2, 0.7]])).expand(20_000, 3)
    counts = torch.bincount(CategoricalDist(logits).sample(), minlength=3).numpy() / 20_000
    np.testing.assert_allclose(counts, [0.1, 0.2, 0.7], atol=0.015)


def test_gaussian_actions_are_clipped_only_for_the_env():
    space = spaces.Box(-2.0, 2.0, (1,), np.float32)
    actor = make_policy(spaces.Box(-1, 1, (3,), np.float32), space, log_std_init=2.0)
    assert isinstance(actor, GaussianPolicy)
    with torch.no_grad():
        raw = actor(torch.zeros(100, 3)).sample().numpy()
    assert np.abs(raw).max() > 2.0                      # the learner keeps the unclipped sample
    sent = actor.to_env(raw)
    assert sent.min() >= -2.0 and sent.max() <= 2.0 and sent.dtype == np.float32


# -- bad input ---------------------------------------------------------------------------------
class SpacesEnv(gym.Env):
    def __init__(self, obs_space, act_space, nan_at=None):
        self.observation_space, self.action_space, self.nan_at, self.t = obs_space, act_space, nan_at, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.observation_space.sample() * 0, {}

    def step(self, action):
        self.t += 1
        obs = np.zeros(self.observation_space.shape, np.float32)
        if self.t == self.nan_at:
            obs[0] = np.nan
        return obs, 0.0, False, False, {}


BOX = spaces.Box(-1, 1, (2,), np.float32)


@pytest.mark.parametrize("algorithm", [ppo, trpo, vpg])
@pytest.mark.parametrize("obs_space, act_space, named", [
    (spaces.Dict({"x": BOX}), spaces.Discrete(2), "observation space"),
    (spaces.Discrete(5), spaces.Discrete(2), "observation space"),
    (BOX, spaces.MultiBinary(3), "MultiBinary"),
    (BOX, spaces.Box(-np.inf, np.inf, (1,)), "finite"),
])
def test_unsupported_spaces_get_a_clear_error(algorithm, obs_space, act_space, named):
    with pytest.raises(ValueError, match=named):
        algorithm(lambda: SpacesEnv(obs_space, act_space), total_steps=64, n_envs=1, progress=False)


def test_check_spaces_accepts_the_supported_ones():
    check_spaces(BOX, spaces.Discrete(3))
    check_spaces(BOX, spaces.Box(-1, 1, (2,)))


def test_nan_observations_are_detected():
    with pytest.raises(FloatingPointError, match=r"non-finite observations .* env step 5"):
        ppo(lambda: SpacesEnv(BOX, spaces.Discrete(2), nan_at=5), total_steps=64, n_envs=1, n_steps=16,
            progress=False)


def test_bad_hyperparameters_are_named():
    with pytest.raises(ValueError, match="n_envs"):
        ppo("CartPole-v1", total_steps=100, n_envs=0)
    with pytest.raises(ValueError, match="advantage"):
        vpg("CartPole-v1", total_steps=100, advantage="td")


# -- normalisation -----------------------------------------------------------------------------
def test_running_mean_std_matches_numpy():
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, size=(n, 2)) for n in (5, 17, 1, 40)]
    stats = RunningMeanStd((2,))
    for b in batches:
        stats.update(b)
    everything = np.concatenate(batches)
    np.testing.assert_allclose(stats.mean, everything.mean(0), atol=1e-4)
    np.testing.assert_allclose(stats.var, everything.var(0), atol=1e-3)
    norm = ObsNormalizer((2,))
    norm.update(everything)
    z = norm(everything)
    np.testing.assert_allclose(z.mean(0), 0, atol=1e-3) and np.testing.assert_allclose(z.std(0), 1, atol=1e-3)


# -- conjugate gradient and TRPO ---------------------------------------------------------------
def test_conjugate_gradient_solves_a_random_spd_system():
    rng = np.random.default_rng(0)
    M = rng.normal(size=(30, 30))
    A = torch.tensor(M @ M.T + 30 * np.eye(30))
    b = torch.tensor(rng.normal(size=30))
    x = conjugate_gradient(lambda v: A @ v, b, iters=30, tol=1e-20)
    assert torch.max(torch.abs(A @ x - b)) < 1e-6
    x_np = conjugate_gradient(lambda v: A.numpy() @ v, b.numpy(), iters=30, tol=1e-20)
    np.testing.assert_allclose(x_np, torch.linalg.solve(A, b).numpy(), atol=1e-6)


def test_fisher_vector_product_is_the_hessian_of_the_kl():
    torch.manual_seed(0)
    actor = make_policy(spaces.Box(-1, 1, (2,)), spaces.Discrete(3), hidden=(4,))
    obs = torch.randn(16, 2)
    theta0 = flat_params(actor).clone()

    def mean_kl(theta):  # KL(pi_theta0 || pi_theta) as a function of the flat parameters
        from torch.func import functional_call
        names = [n for n, _ in actor.named_parameters()]
        shapes = [p.shape for _, p in actor.named_parameters()]
        def unflat(t):
            out, i = {}, 0
            for n, s in zip(names, shapes):
                out[n] = t[i:i + s.numel()].view(s)
                i += s.numel()
            return out
        old = functional_call(actor, unflat(theta0), (obs,))
        new = functional_call(actor, unflat(theta), (obs,))
        return CategoricalDist(old.logits.detach()).kl(new).mean()

    H = torch.autograd.functional.hessian(mean_kl, theta0)
    v = torch.randn_like(theta0)
    torch.testing.assert_close(fisher_vector_product(actor, obs, v, damping=0.0), H @ v, atol=1e-5, rtol=1e-4)


@pytest.mark.learning
@pytest.mark.parametrize("action_space", [spaces.Discrete(2), spaces.Box(-1, 1, (2,), np.float32)])
@pytest.mark.parametrize("max_kl", [0.001, 0.01])
def test_trpo_step_respects_its_kl_bound_and_improves(action_space, max_kl):
    """One TRPO step from a random policy: accepted, inside its KL bound, using it, and improving.

    The KL the step reports and the one measured here are float32 means over 512 states, summed in orders
    that differ between kernels: they agree to ``float_tol`` (64 float32 ulps), not to an absolute 1e-9.
    Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 44 of 44 (4 cases x 11 offsets)."""
    torch.manual_seed(seed(0))
    actor = make_policy(spaces.Box(-1, 1, (4,)), action_space)
    obs = torch.randn(512, 4)
    with torch.no_grad():
        old = actor(obs)
        actions = old.sample()
        old_log_probs = old.log_prob(actions)
    advantages = torch.randn(512) + 2.0 * actions.float().reshape(512, -1)[:, 0]  # a learnable preference
    info = trpo_step(actor, obs, actions, advantages, old_log_probs, max_kl=max_kl)
    with torch.no_grad():
        kl = float(old.kl(actor(obs)).mean())
    assert info["accepted"] == 1.0
    assert 0.0 < kl <= max_kl * (1 + float_tol(np.float32)), (kl, max_kl)
    assert abs(kl - info["kl"]) <= float_tol(np.float32, kl), (kl, info["kl"])
    assert kl > 0.2 * max_kl  # the step uses its trust region rather than crawling
    assert info["improvement"] > 0.0


def test_library_pieces_pass_the_exercise_checks(capsys):
    """The exercises and the library implement the same formulas."""
    from irl_course.checks import ch04
    from irl_course.deep.rollout_buffer import gae

    ch04.gae(gae)
    ch04.ppo_clip_loss(lambda *args: ppo_clip_loss(*args)[0])
    ch04.conjugate_gradient(lambda A_times, b, iters: conjugate_gradient(A_times, b, iters=iters, tol=1e-30))
    assert capsys.readouterr().out.count("\u2714") == 3


# -- training ----------------------------------------------------------------------------------
@pytest.mark.learning
def test_ppo_learns_cartpole_on_a_quick_budget():
    """16k steps of PPO on CartPole; random play scores about 22, solved is 475.

    A run passes when its best 10-episode deterministic evaluation reaches 120 and its last 20 training
    episodes average 3x its first 20; 2 of up to 4 runs must. At this budget the best evaluation of one run
    lands anywhere from 145 to 500 (one seed reached 500 on the authors' machine and 225 on an AVX2 one), so
    asking for "solved", or for 300 (4 of 6 single runs), tested the CPU, not PPO.
    Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 26 of 26 single runs."""
    def best_and_ratio(s):
        result = ppo("CartPole-v1", total_steps=16_384, seed=s, eval_every=2048, progress=False)
        h = result.history
        assert h["steps"][-1] == result.env_steps == 16_384
        assert h["eval_steps"].tolist() == list(range(2048, 16_385, 2048))
        assert len(h["policy_loss"]) == len(h["steps"]) == 64 and np.all(np.isfinite(h["approx_kl"]))
        assert h["lr"][0] == 1e-3 and h["lr"][-1] < 5e-5                 # linear annealing
        return h["eval_mean"].max(), h["episode_returns"][-20:].mean() / h["episode_returns"][:20].mean()
    assert_k_of_n((best_and_ratio(s) for s in seeds(0, 1, 2, 3)), lambda br: br[0] >= 120 and br[1] > 3, 2,
           "PPO (best evaluation, late/early ratio)")


def test_ppo_is_deterministic_for_a_seed_and_the_policy_takes_batches():
    a = ppo("CartPole-v1", total_steps=512, seed=3, progress=False)
    b = ppo("CartPole-v1", total_steps=512, seed=3, progress=False)
    np.testing.assert_array_equal(a.history["policy_loss"], b.history["policy_loss"])
    obs = np.zeros((5, 4), np.float32)
    assert a.policy(obs).shape == (5,) and a.policy(obs[0]) in (0, 1)
    assert a.policy(obs, deterministic=False).dtype == np.int64


def test_ppo_kl_early_stop_cuts_epochs():
    result = ppo("CartPole-v1", total_steps=1024, seed=0, target_kl=1e-6, progress=False)
    assert np.all(result.history["epochs"] < 20)


@pytest.mark.parametrize("algorithm, kwargs", [
    (vpg, dict(n_envs=2, n_steps=64)),
    (trpo, dict(n_envs=2, n_steps=64)),
    (ppo, dict(n_envs=2, n_steps=64, batch_size=64, n_epochs=2, normalize_obs=True, normalize_reward=True)),
])
def test_every_algorithm_runs_on_pendulum_with_bounded_actions(algorithm, kwargs):
    result = algorithm("Pendulum-v1", total_steps=256, seed=0, progress=False, eval_every=128, eval_episodes=1,
                       **kwargs)
    action = result.policy(np.zeros(3, np.float32))
    assert action.shape == (1,) and -2.0 <= action[0] <= 2.0
    assert result.history["eval_steps"].tolist() == [128, 256]
    assert result.obs_normalizer is None or result.obs_normalizer.stats.count > 200


@pytest.mark.learning
def test_vpg_learns_on_cartpole():
    """20k steps of VPG, three seeds: in at least 2 of 3 the last 20 episodes average over 60 and twice the first 20.

    Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 22 of 22 single runs."""
    def late_early(s):
        returns = vpg("CartPole-v1", total_steps=20_480, seed=s, progress=False).history["episode_returns"]
        return returns[-20:].mean(), returns[:20].mean()
    assert_k_of_n((late_early(s) for s in seeds(0, 1, 2)), lambda le: le[0] > 60 and le[0] > 2 * le[1], 2,
           "VPG (late, early) mean returns")


def test_evaluating_on_the_training_env_instance_is_refused():
    with pytest.raises(ValueError, match="eval_env"):
        ppo(gym.make("CartPole-v1"), total_steps=64, n_envs=1, n_steps=32, eval_every=32, progress=False)
    result = ppo(gym.make("CartPole-v1"), total_steps=64, n_envs=1, n_steps=32, eval_every=32,
                 eval_env="CartPole-v1", eval_episodes=1, progress=False)
    assert result.history["eval_steps"].tolist() == [32, 64]


def test_vpg_reward_to_go_without_baseline_uses_the_returns():
    result = vpg("CartPole-v1", total_steps=512, n_envs=2, n_steps=128, advantage="reward_to_go", baseline=False,
                 seed=0, progress=False)
    assert len(result.history["steps"]) == 2 and np.all(np.isfinite(result.history["grad_norm"]))
    with_baseline = vpg("CartPole-v1", total_steps=512, n_envs=2, n_steps=128, advantage="reward_to_go",
                        baseline=True, seed=0, progress=False)
    # same seed, same first rollout: only the weights of the log-probabilities differ, so the losses must
    assert result.history["policy_loss"][0] != pytest.approx(with_baseline.history["policy_loss"][0])
    with pytest.raises(ValueError, match="baseline=False"):
        vpg("CartPole-v1", total_steps=512, baseline=False, advantage="gae", progress=False)
