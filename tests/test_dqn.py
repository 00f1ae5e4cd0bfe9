"""DQN: the networks, the targets, time-limit handling, errors, determinism and a real learning run."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from portable import assert_k_of_n, seeds

from irl_course.deep.dqn import check_dqn_env, dqn, dqn_loss, greedy_returns
from irl_course.deep.q_networks import NoisyLinear, QNetwork, double_dqn_next_values, td_targets
from irl_course.utils.envs import evaluate_policy


# -- networks ---------------------------------------------------------------------------------
def test_dueling_head_centres_the_advantages():
    torch.manual_seed(0)
    q = QNetwork(3, 5, hidden=(16, 16), dueling=True)
    obs = torch.randn(7, 3)
    with torch.no_grad():
        values, advantages, q_values = q.value(q.body(obs)), q.advantage(q.body(obs)), q(obs)
    # Q - V is the centred advantage: mean zero over actions, and A shifted by its mean
    torch.testing.assert_close((q_values - values).mean(dim=1), torch.zeros(7), atol=1e-6, rtol=0)
    torch.testing.assert_close(q_values - values, advantages - advantages.mean(dim=1, keepdim=True))
    assert not torch.allclose(advantages.mean(dim=1), torch.zeros(7), atol=1e-3)  # raw A is not centred


def test_noisy_layer_resamples_on_demand_and_is_deterministic_in_eval_mode():
    torch.manual_seed(0)
    layer = NoisyLinear(4, 3)
    x = torch.randn(2, 4)
    with torch.no_grad():
        first, again = layer(x), layer(x)
        torch.testing.assert_close(first, again)          # same noise until reset_noise()
        layer.reset_noise()
        resampled = layer(x)
        assert not torch.allclose(first, resampled)
        layer.eval()
        mean_out = layer(x)
        layer.reset_noise()
        torch.testing.assert_close(layer(x), mean_out)     # eval: the mean layer, whatever the noise
        torch.testing.assert_close(mean_out, x @ layer.weight_mu.T + layer.bias_mu)
    # the noise scales are learnable
    layer.train()
    layer(x).sum().backward()
    assert layer.weight_sigma.grad is not None and layer.weight_sigma.grad.abs().sum() > 0


def test_double_dqn_target_uses_online_argmax_and_target_values():
    online = torch.tensor([[1.0, 3.0, 2.0], [5.0, 0.0, 4.0]])
    target = torch.tensor([[10.0, 20.0, 30.0], [7.0, 8.0, 9.0]])
    torch.testing.assert_close(double_dqn_next_values(online, target), torch.tensor([20.0, 7.0]))
    # plain DQN would take max(target) = [30, 9]: double DQN is never above it
    assert torch.all(double_dqn_next_values(online, target) <= target.max(1).values)


def test_td_targets_mask_terminal_but_not_truncated_transitions():
    rewards = torch.tensor([1.0, 1.0, 2.0])
    terminated = torch.tensor([False, True, False])   # the third is, say, truncated: not terminal
    discounts = torch.tensor([0.9, 0.9, 0.81])         # gamma, gamma, gamma^2 (a 2-step transition)
    next_values = torch.tensor([10.0, 10.0, 10.0])
    torch.testing.assert_close(td_targets(rewards, terminated, discounts, next_values),
                               torch.tensor([10.0, 1.0, 10.1]))



class FixedQ(torch.nn.Module):
    """A 'network' that returns a fixed table row per observation index (obs = [[i], ...])."""

    def __init__(self, table):
        super().__init__()
        self.table = torch.nn.Parameter(torch.tensor(table))

    def forward(self, obs):
        return self.table[obs[:, 0].long()]


def test_dqn_loss_is_huber_of_the_td_error_with_a_detached_target():
    q = FixedQ([[0.0, 1.0], [4.0, 2.0]])          # online: Q(s0) = [0, 1], Q(s1) = [4, 2]
    target = FixedQ([[0.0, 0.0], [3.0, 5.0]])     # target: Q'(s1) = [3, 5]
    obs, next_obs = torch.tensor([[0.0], [0.0]]), torch.tensor([[1.0], [1.0]])
    actions, rewards = torch.tensor([1, 0]), torch.tensor([1.0, 0.5])
    terminated, discounts = torch.tensor([False, True]), torch.tensor([0.5, 0.5])
    # plain: y = r + 0.5 * max Q'(s1) = 1 + 2.5 = 3.5 and (terminal) 0.5; errors 2.5 and 0.5
    loss, td = dqn_loss(q, target, obs, actions, rewards, next_obs, terminated, discounts)
    torch.testing.assert_close(td, torch.tensor([2.5, 0.5]))
    torch.testing.assert_close(loss, torch.tensor(((2.5 - 0.5) + 0.5 * 0.5 ** 2) / 2))   # Huber, delta 1
    # double: the online net picks a' = argmax Q(s1) = 0, the target values it: y = 1 + 0.5 * 3 = 2.5
    _, td_double = dqn_loss(q, target, obs, actions, rewards, next_obs, terminated, discounts, double=True)
    torch.testing.assert_close(td_double, torch.tensor([1.5, 0.5]))
    mse, _ = dqn_loss(q, target, obs, actions, rewards, next_obs, terminated, discounts, loss="mse",
                      weights=torch.tensor([2.0, 0.0]))
    torch.testing.assert_close(mse, torch.tensor(2.0 * 2.5 ** 2 / 2))
    mse.backward()
    assert target.table.grad is None                # no gradient through the target
    torch.testing.assert_close(q.table.grad, torch.tensor([[0.0, -2 * 2.5], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="huber"):
        dqn_loss(q, target, obs, actions, rewards, next_obs, terminated, discounts, loss="l1")


def test_learning_rate_final_is_checked():
    with pytest.raises(ValueError, match="learning_rate_final"):
        dqn("CartPole-v1", total_steps=10, learning_rate=1e-3, learning_rate_final=1e-2)

# -- time limits ------------------------------------------------------------------------------
class OneStepEnv(gym.Env):
    """Every episode is one step long with reward 1 and the same observation before and after.

    With ``truncate=True`` the step is cut off by a time limit, so Q = 1 + gamma Q, i.e. Q = 1 / (1 - gamma);
    with ``truncate=False`` it ends in a terminal state, so Q = 1.
    """

    observation_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, truncate: bool):
        self.truncate = truncate

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        return np.zeros(1, dtype=np.float32), 1.0, not self.truncate, self.truncate, {}


@pytest.mark.parametrize("truncate, expected", [(True, 2.0), (False, 1.0)])
def test_bootstrap_through_truncated_not_through_terminated(truncate, expected):
    result = dqn(lambda: OneStepEnv(truncate), total_steps=1500, seed=0, gamma=0.5, hidden=(16,), learning_rate=1e-2,
                 learning_starts=100, batch_size=32, train_freq=1, gradient_steps=1, target_update_interval=20,
                 progress=False, device="cpu")
    with torch.no_grad():
        q_values = result.q_network(torch.zeros(1, 1))
    torch.testing.assert_close(q_values, torch.full((1, 2), expected), atol=0.05, rtol=0)


def test_n_step_returns_bootstrap_through_truncation_too():
    result = dqn(lambda: OneStepEnv(True), total_steps=1500, seed=0, gamma=0.5, n_step=3, hidden=(16,),
                 learning_rate=1e-2, learning_starts=100, batch_size=32, train_freq=1, gradient_steps=1,
                 target_update_interval=20, progress=False, device="cpu")
    with torch.no_grad():
        torch.testing.assert_close(result.q_network(torch.zeros(1, 1)), torch.full((1, 2), 2.0), atol=0.05, rtol=0)


# -- errors -----------------------------------------------------------------------------------
def test_continuous_actions_point_to_ddpg_and_sac():
    with pytest.raises(ValueError, match="ddpg or sac"):
        dqn("Pendulum-v1", total_steps=10)


def test_non_flat_observations_are_refused():
    with pytest.raises(ValueError, match="1-D Box"):
        dqn("FrozenLake-v1", total_steps=10)

    class ImageEnv(OneStepEnv):
        observation_space = gym.spaces.Box(0, 255, shape=(8, 8, 3), dtype=np.uint8)

    with pytest.raises(ValueError, match="1-D Box"):
        check_dqn_env(ImageEnv(False))


@pytest.mark.parametrize("bad", [dict(total_steps=0), dict(n_step=0), dict(batch_size=1.5), dict(gamma=1.5)])
def test_bad_hyper_parameters_are_errors(bad):
    kwargs = dict(total_steps=10) | bad
    with pytest.raises(ValueError):
        dqn("CartPole-v1", **kwargs)


# -- determinism and every flag -----------------------------------------------------------------
RAINBOW = dict(double=True, dueling=True, n_step=3, prioritized=True, noisy=True)


def _short(**flags):
    return dqn("CartPole-v1", total_steps=600, seed=3, hidden=(32,), learning_starts=200, train_freq=50,
               gradient_steps=10, batch_size=32, eval_every=300, eval_episodes=2, progress=False, device="cpu",
               **flags)


@pytest.mark.parametrize("flags", [dict(), RAINBOW], ids=["plain", "all"])
def test_same_seed_same_numbers(flags):
    a, b = _short(**flags), _short(**flags)
    np.testing.assert_array_equal(a.history.episode_returns, b.history.episode_returns)
    np.testing.assert_array_equal(a.history["losses"], b.history["losses"])
    np.testing.assert_array_equal(a.history.eval_returns, b.history.eval_returns)
    h = a.history
    assert h["losses"].size == (600 - 200) // 50 * 10 + 10        # bursts at 200, 250, ..., 600
    assert h.eval_returns.shape == (2, 2) and h.episode_steps.size == h.episode_returns.size
    late = h["epsilons"][h.episode_steps > 200]                  # after the warm-up of learning_starts = 200 steps
    assert late.size and (late == 0).all() == flags.get("noisy", False)


def test_policy_is_greedy_with_respect_to_the_returned_network():
    result = _short(dueling=True, noisy=True)
    obs = np.random.default_rng(0).standard_normal((20, 4)).astype(np.float32)
    with torch.no_grad():
        expected = result.q_network(torch.from_numpy(obs)).argmax(1).numpy()
    np.testing.assert_array_equal([result.policy(o) for o in obs], expected)   # eval mode: noise-free
    np.testing.assert_array_equal(result.policy(obs), expected)


def test_batched_greedy_evaluation_matches_episode_by_episode_evaluation():
    result = _short()
    envs = [gym.make("CartPole-v1") for _ in range(3)]
    np.testing.assert_array_equal(greedy_returns(result.q_network, envs, seed=7),
                                  evaluate_policy(result.policy, "CartPole-v1", 3, 7, return_episode_returns=True))


# -- learning ---------------------------------------------------------------------------------
@pytest.mark.learning
def test_quick_dqn_learns_cartpole(capsys):
    """A real threshold: random play scores about 22; after 12k steps the greedy policy must average >= 100
    in at least 2 of up to 5 seeds. Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 22 of 25 single runs
    (the others ended at 40, 69 and 70), so 2 of 5 fails about 0.1 % of the time.

    This runs the tour's ``demo_step`` (12k steps of ``QUICK_CARTPOLE``, 10 greedy episodes), so it also checks the
    demo's output. At this budget DQN's *final* policy is seed- and CPU-sensitive (seeds 0, 1, 2 ended at
    500, 119 and 161 on the authors' machine), hence several seeds and a threshold well below solved."""
    import os
    from pathlib import Path

    from irl_course.tour.ch03 import demo_step

    def greedy_mean(s):
        mean = float(demo_step(s).mean())
        out = capsys.readouterr().out
        assert "DQN (double, Polyak target) on CartPole-v1: 12000 env steps" in out
        assert f"greedy return over 10 episodes: {mean:.1f}" in out, out
        return mean
    assert_k_of_n((greedy_mean(s) for s in seeds(0, 1, 2, 3, 4)), lambda m: m >= 100, 2, "DQN greedy mean return")
    assert any(Path(os.environ["IRL_COURSE_OUTPUTS"]).rglob("ch03_dqn_cartpole*"))


def test_the_shipped_cartpole_q_network_loads_and_a_file_for_another_env_is_refused(monkeypatch):
    """The tour's Q-network (irl_course/data/dqn_cartpole_q.npz) is CartPole's: 4 inputs, 2 actions. A file whose
    metadata says otherwise must be refused with a message naming the regenerating script, not break later."""
    from pathlib import Path

    from irl_course.deep import actor_critic_nets
    from irl_course.deep.dqn import pretrained_cartpole_q

    q = pretrained_cartpole_q()
    assert q(torch.zeros(1, 4)).shape == (1, 2)
    state, meta = actor_critic_nets.load_state_npz(Path(__file__).resolve().parents[1] / "irl_course" / "data"
                                                   / "dqn_cartpole_q.npz")
    monkeypatch.setattr(actor_critic_nets, "load_state_npz", lambda path: (state, {**meta, "obs_dim": np.array(3)}))
    with pytest.raises(ValueError, match="make_dqn_cartpole"):
        pretrained_cartpole_q()
