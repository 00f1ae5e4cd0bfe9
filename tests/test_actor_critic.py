"""Chapter 05: actor-critic networks, noise, DDPG and SAC."""

from __future__ import annotations

import importlib
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from portable import assert_k_of_n, seeds
from scipy.stats import norm

from irl_course.deep.actor_critic_nets import (
    ActorPolicy,
    DeterministicActor,
    EnsembleQ,
    QCritic,
    SquashedGaussianActor,
    squashed_log_prob,
)
from irl_course.deep.ddpg import ddpg, eval_env_copies, evaluate_actor
from irl_course.deep.nets import polyak_update
from irl_course.deep.noise import GaussianNoise, OrnsteinUhlenbeckNoise
from irl_course.deep.sac import sac
from irl_course.deep.td3 import td3
from irl_course.utils.envs import evaluate_policy


@pytest.fixture(autouse=True)
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def test_polyak_update_is_exact():
    torch.manual_seed(0)
    source, target = QCritic(3, 1, (8, 8)), QCritic(3, 1, (8, 8))
    before = [p.detach().clone().double() for p in target.parameters()]
    polyak_update(target, source, 0.25)
    for b, t, s in zip(before, target.parameters(), source.parameters()):
        expected = 0.75 * b + 0.25 * s.detach().double()
        assert torch.allclose(t.double(), expected, atol=1e-7, rtol=0)
    polyak_update(target, source, 1.0)   # tau = 1 is a hard copy
    for t, s in zip(target.parameters(), source.parameters()):
        assert torch.equal(t, s)


def test_ensemble_members_are_independent_networks():
    torch.manual_seed(0)
    ens = EnsembleQ(3, 2, (16, 16), n=2)
    o, a = torch.randn(5, 3), torch.randn(5, 2)
    q = ens(o, a)
    assert q.shape == (2, 5)
    assert not torch.allclose(q[0], q[1])
    # member 0 computed by hand with its slice of the stacked weights
    x = torch.cat([o, a], -1)
    for layer in ens.layers[:-1]:
        x = torch.relu(x @ layer.weight[0] + layer.bias[0])
    last = ens.layers[-1]
    assert torch.allclose((x @ last.weight[0] + last.bias[0]).squeeze(-1), q[0], atol=1e-6)


def _tanh_gaussian_cdf(x, mu, sigma, c, h):
    return norm.cdf((np.arctanh((x - c) / h) - mu) / sigma)


@pytest.mark.parametrize("mu,sigma,low,high", [(0.3, 0.8, -1.0, 1.0), (-1.2, 1.5, -2.0, 2.0), (0.5, 0.4, -1.0, 3.0)])
def test_squashed_log_prob_matches_numerical_density(mu, sigma, low, high):
    c, h = (high + low) / 2, (high - low) / 2
    xs = np.linspace(low + 0.05 * h, high - 0.05 * h, 41)
    eps = 1e-5 * h
    numerical = (_tanh_gaussian_cdf(xs + eps, mu, sigma, c, h) - _tanh_gaussian_cdf(xs - eps, mu, sigma, c, h)) / (2 * eps)
    u = torch.as_tensor(np.arctanh((xs - c) / h))[:, None]
    logp = squashed_log_prob(u, torch.full_like(u, mu), torch.full_like(u, math.log(sigma)), h)
    assert np.allclose(np.exp(logp.numpy()), numerical, rtol=1e-4, atol=1e-6)
    # and the uncorrected Gaussian log-density is far off (the correction matters)
    plain = norm.logpdf(u.numpy()[:, 0], mu, sigma)
    assert np.max(np.abs(np.exp(plain) - numerical)) > 0.05


def test_squashed_actor_log_prob_matches_histogram_of_its_samples():
    torch.manual_seed(0)
    actor = SquashedGaussianActor(2, np.array([-1.0]), np.array([3.0]), hidden=(8, 8))
    obs = torch.zeros(200_000, 2)
    with torch.no_grad():
        a, logp = actor(obs)
    density, edges = np.histogram(a.numpy()[:, 0], bins=40, range=(-0.9, 2.9), density=False)
    density = density / (len(a) * np.diff(edges))
    # the model density at the bin centres, from the same actor
    centres = torch.as_tensor((edges[:-1] + edges[1:]) / 2, dtype=torch.float32)[:, None]
    mean, log_std = actor.distribution(obs[:1])
    u = torch.atanh((centres - 1.0) / 2.0)
    model = np.exp(squashed_log_prob(u, mean.expand_as(u), log_std.expand_as(u), 2.0).detach().numpy())
    assert np.allclose(density, model, rtol=0.08, atol=0.01)


def test_actions_are_rescaled_exactly_to_asymmetric_bounds():
    low, high = np.array([-1.0, 0.0], dtype=np.float32), np.array([3.0, 0.5], dtype=np.float32)
    actor = DeterministicActor(4, low, high, hidden=(8,))
    last = actor.net[-2]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.tensor([0.5, -0.25]))
    a = ActorPolicy(actor)(np.zeros(4, dtype=np.float32))
    assert np.allclose(a, [1.0 + 2.0 * np.tanh(0.5), 0.25 + 0.25 * np.tanh(-0.25)], atol=1e-6)
    with torch.no_grad():       # saturated: exactly on the bounds
        last.bias.copy_(torch.tensor([50.0, -50.0]))
    assert np.array_equal(ActorPolicy(actor)(np.zeros((3, 4), dtype=np.float32)), np.tile([3.0, 0.0], (3, 1)))
    with torch.no_grad():
        last.bias.copy_(torch.tensor([-50.0, 50.0]))
    assert np.array_equal(ActorPolicy(actor)(np.zeros(4, dtype=np.float32)), [-1.0, 0.5])
    sq = SquashedGaussianActor(4, low, high, hidden=(16, 16))
    samples = ActorPolicy(sq, deterministic=False)(np.random.default_rng(0).normal(size=(5000, 4)) * 10)
    assert np.all(samples >= low) and np.all(samples <= high)
    assert samples[:, 0].min() < 0.0 and samples[:, 0].max() > 2.0   # uses the asymmetric range


def test_noise_is_seeded_and_ou_resets():
    g1, g2 = GaussianNoise((2,), sigma=0.3, seed=4), GaussianNoise((2,), sigma=0.3, seed=4)
    assert np.array_equal(g1(), g2())
    ou = OrnsteinUhlenbeckNoise((1,), sigma=0.2, theta=0.15, seed=0)
    xs = np.array([ou()[0] for _ in range(20_000)])
    assert abs(xs.std() - 0.2 / math.sqrt(2 * 0.15 - 0.15 ** 2)) < 0.06     # stationary std of the AR(1)
    assert np.corrcoef(xs[:-1], xs[1:])[0, 1] > 0.8                          # correlated in time
    ou.reset()
    assert np.all(ou.x == 0.0)


def test_discrete_action_space_gets_a_clear_error():
    for fn in (sac, ddpg, td3):
        with pytest.raises(ValueError, match="dqn"):
            fn("CartPole-v1", total_steps=10)


def test_evaluate_actor_matches_sequential_evaluation():
    torch.manual_seed(0)
    actor = DeterministicActor(3, np.array([-2.0]), np.array([2.0]), hidden=(8,))
    batched = evaluate_actor(actor, eval_env_copies(gym.make("Pendulum-v1"), 3), seed=7)
    sequential = evaluate_policy(ActorPolicy(actor), "Pendulum-v1", 3, 7, return_episode_returns=True)
    assert np.allclose(batched, sequential, atol=1e-3)


def test_ddpg_runs_and_is_reproducible():
    kw = dict(total_steps=220, seed=3, actor_hidden=(16, 16, 16), critic_hidden=(32, 32, 32), learning_starts=100,
              batch_size=32, eval_every=0, noise="ou", progress=False)
    r1, r2 = ddpg("Pendulum-v1", **kw), ddpg("Pendulum-v1", **kw)
    assert np.array_equal(r1.history["critic_loss"], r2.history["critic_loss"])
    assert r1.history.episode_returns.shape == (1,)
    a = r1.policy(np.zeros(3, dtype=np.float32))
    assert a.shape == (1,) and -2.0 <= a[0] <= 2.0


def test_td3_runs():
    r = td3("Pendulum-v1", total_steps=250, seed=0, hidden=(16, 16), learning_starts=100, batch_size=32,
            eval_every=0, log_every=10, progress=False)
    assert np.all(np.isfinite(r.history["critic_loss"])) and np.all(np.isfinite(r.history["actor_loss"]))
    assert r.critic(torch.zeros(4, 3), torch.zeros(4, 1)).shape == (2, 4)


def test_truncation_is_bootstrapped_and_termination_is_not():
    """A 3-step env that terminates on action > 0 and is truncated otherwise: the buffer keeps the difference."""
    ddpg_module = importlib.import_module("irl_course.deep.ddpg")  # the module, not the function of the same name

    class Tiny(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.t = 0
            return np.zeros(1, np.float32), {}

        def step(self, action):
            self.t += 1
            terminated = bool(action[0] > 0.5)
            return np.zeros(1, np.float32), 1.0, terminated, self.t >= 3 and not terminated, {}

    seen = {}
    original = ddpg_module.ReplayBuffer

    class Spy(original):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            seen["buffer"] = self

    ddpg_module.ReplayBuffer = Spy
    try:
        ddpg(Tiny(), total_steps=60, seed=0, learning_starts=60, eval_every=0, actor_hidden=(4,), critic_hidden=(4,),
             progress=False)
    finally:
        ddpg_module.ReplayBuffer = original
    buf = seen["buffer"]
    actions, term = buf.actions[:len(buf), 0], buf.terminated[:len(buf)]
    assert np.array_equal(term, actions > 0.5)          # time limits are not stored as terminal
    assert term.any() and (~term).any()


def test_sac_v1_runs():
    r = sac("Pendulum-v1", total_steps=300, seed=0, variant="v1", hidden=(16, 16), learning_starts=100,
            batch_size=32, eval_every=0, progress=False)
    assert "value" in r.extra and np.all(np.isfinite(r.history["critic_loss"]))
    assert np.all(r.history["alpha"] == pytest.approx(0.2))


@pytest.mark.learning
def test_quick_sac_beats_a_random_policy_on_pendulum():
    """2,500 steps of SAC on Pendulum: at least 2 of up to 5 runs end more than 120 above random play.

    Random play scores about -1,300 on these starts. SAC at this budget is still early in learning: measured
    single-run gains range from -74 to +897 (13 of 15 above 120, over seed offsets 0-8 and the generic, AVX2
    and one-thread variants), and one AVX2 machine saw +224 for a seed that gains +425 here.
    Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 21 of 25 single runs, so "2 of up to 5" fails about 0.3 % of the time."""
    rng = np.random.default_rng(0)
    random_policy = lambda obs: rng.uniform(-2.0, 2.0, size=1).astype(np.float32)  # noqa: E731
    baseline = evaluate_policy(random_policy, "Pendulum-v1", 5, 100)[0]

    def gain(s):
        r = sac("Pendulum-v1", total_steps=2_500, seed=s, hidden=(64, 64), lr=3e-3, batch_size=64, eval_every=0,
                progress=False)
        assert r.history["alpha"][-1] < 1.0    # the learned temperature moved down from its start at 1, in every run
        return evaluate_policy(r.policy, "Pendulum-v1", 5, 100)[0] - baseline
    assert_k_of_n((gain(s) for s in seeds(0, 1, 2, 3, 4)), lambda g: g > 120, 2,
           f"SAC return gain over random ({baseline:.0f})")


def test_ddpg_evaluates_at_start_and_records_final_info_keys():
    r = ddpg("Pendulum-v1", total_steps=300, seed=0, learning_starts=100, batch_size=32, actor_hidden=(16,),
             critic_hidden=(16,), eval_every=300, eval_episodes=2, eval_at_start=True,
             eval_info=("is_success",), progress=False)
    assert list(r.history.eval_steps) == [0, 300]
    # Pendulum reports no "is_success": recorded as nan, not as a made-up 0
    assert r.history.eval_info["is_success"].shape == (2,) and np.isnan(r.history.eval_info["is_success"]).all()
    assert ddpg("Pendulum-v1", total_steps=10, learning_starts=5, progress=False, eval_every=0).history.eval_info == {}


# -- the named update functions (issue 18) ------------------------------------------------------------
def _pendulum_batch(n=16, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.randn(n, 3, generator=g), torch.rand(n, 1, generator=g) * 4 - 2, torch.randn(n, generator=g),
            torch.randn(n, 3, generator=g), torch.ones(n))


def test_sac_critic_loss_uses_the_twin_min_and_no_gradient_reaches_the_target_side():
    from irl_course.deep.sac import sac_critic_loss

    torch.manual_seed(0)
    actor = SquashedGaussianActor(3, np.array([-2.0]), np.array([2.0]), (16,))
    critic, critic_targ = EnsembleQ(3, 1, (16,), 2), EnsembleQ(3, 1, (16,), 2)
    batch = _pendulum_batch()
    o, a, r, o2, not_done = batch
    torch.manual_seed(1)
    loss = sac_critic_loss(critic, critic_targ, actor, batch, alpha=0.3, gamma=0.9)
    torch.manual_seed(1)                          # the same fresh next action a' ~ pi(.|s')
    with torch.no_grad():
        a2, logp2 = actor(o2)
        y = r + 0.9 * not_done * (critic_targ(o2, a2).min(0).values - 0.3 * logp2)
    torch.testing.assert_close(loss, ((critic(o, a) - y) ** 2).mean(1).sum())
    loss.backward()
    assert all(p.grad is None for p in actor.parameters()) and all(p.grad is None for p in critic_targ.parameters())


def test_sac_actor_and_alpha_losses():
    from irl_course.deep.sac import sac_actor_loss, sac_alpha_loss

    torch.manual_seed(0)
    actor = SquashedGaussianActor(3, np.array([-2.0]), np.array([2.0]), (16,))
    critic = EnsembleQ(3, 1, (16,), 2)
    loss, logp, q_pi = sac_actor_loss(actor, critic, _pendulum_batch()[0], alpha=0.2)
    loss.backward()
    assert all(p.grad is None for p in critic.parameters())          # the critic is held fixed
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.parameters())
    assert all(p.requires_grad for p in critic.parameters())          # and unfrozen afterwards
    torch.testing.assert_close(loss, (0.2 * logp - q_pi).mean())
    log_alpha = torch.zeros((), requires_grad=True)
    sac_alpha_loss(log_alpha, torch.full((8,), 5.0), target_entropy=-1.0).backward()
    assert log_alpha.grad < 0     # entropy -log pi = -5 is below the target -1: the step raises alpha


def test_td3_update_delays_the_actor_and_the_targets():
    from irl_course.deep.nets import make_adam
    from irl_course.deep.td3 import td3_update

    torch.manual_seed(0)
    actor, critic = DeterministicActor(3, np.array([-2.0]), np.array([2.0]), (16,)), EnsembleQ(3, 1, (16,), 2)
    actor_targ, critic_targ = DeterministicActor(3, np.array([-2.0]), np.array([2.0]), (16,)), EnsembleQ(3, 1, (16,), 2)
    opts = make_adam(actor.parameters(), 1e-2), make_adam(critic.parameters(), 1e-2)
    snapshot = [[p.detach().clone() for p in m.parameters()] for m in (actor, actor_targ, critic_targ)]
    box = dict(half=torch.tensor([2.0]), low=torch.tensor([-2.0]), high=torch.tensor([2.0]))
    args = dict(gamma=0.9, tau=0.5, target_noise=0.2, target_noise_clip=0.5, **box)
    critic_loss, actor_loss = td3_update(actor, critic, actor_targ, critic_targ, *opts, _pendulum_batch(),
                                         update_actor=False, **args)
    assert actor_loss is None and critic_loss.requires_grad is False
    for module, before in zip((actor, actor_targ, critic_targ), snapshot):
        assert all(torch.equal(p, b) for p, b in zip(module.parameters(), before))
    _, actor_loss = td3_update(actor, critic, actor_targ, critic_targ, *opts, _pendulum_batch(seed=1),
                               update_actor=True, **args)
    assert actor_loss is not None
    for module, before in zip((actor, actor_targ, critic_targ), snapshot):
        assert not all(torch.equal(p, b) for p, b in zip(module.parameters(), before))


@pytest.mark.parametrize("name", ["ddpg", "td3", "sac"])
def test_each_trainer_holds_its_own_loop(name):
    """DDPG, TD3 and SAC read top to bottom: act, step, store and update are in the trainer itself."""
    import importlib
    import inspect

    source = inspect.getsource(getattr(importlib.import_module(f"irl_course.deep.{name}"), name))
    for step in ("env.action_space.sample()", "env.step(", "buffer.add(", "buffer.sample(", "update_due("):
        assert step in source, f"{name}() does not call {step}"
    assert not hasattr(importlib.import_module("irl_course.deep.off_policy"), "run_off_policy")
