"""Chapter 06, continuous linear IRL (thesis section 8.1.2-8.1.3): features, the solver plug-in, one learning check."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from portable import assert_k_of_n, seeds

from irl_course.irl import continuous_irl as cirl
from irl_course.irl.apprenticeship import projection_step
from irl_course.irl.demonstrations import Trajectories, collect
from irl_course.irl.experts import load_expert
from irl_course.irl.features import state_action_feature_expectations
from irl_course.irl.lp_irl import lp_irl_sampled, sampled_lp_step
from irl_course.utils.envs import evaluate_policy


def obs_of(theta, theta_dot):
    return np.array([[np.cos(theta), np.sin(theta), theta_dot]])


def test_pendulum_features_on_hand_computed_values():
    phi = cirl.pendulum_features(np.vstack([obs_of(np.pi / 3, 2.0), obs_of(-np.pi, -0.5), obs_of(0.0, 0.0)]),
                                 np.array([[1.5], [3.0], [-2.0]]))
    expected = np.array([[np.pi ** 2 / 9, 4.0, 2.25],
                         [np.pi ** 2, 0.25, 4.0],       # torque 3 is clipped to 2 by the env
                         [0.0, 0.0, 4.0]])
    np.testing.assert_allclose(phi, expected, atol=1e-12)
    assert cirl.pendulum_features(obs_of(0.5, 1.0), np.array([0.5])).shape == (1, 3)   # actions (n,) work too


def test_pendulum_true_weights_reproduce_the_env_reward():   # thesis Eq. 8.2 as w . phi(s, a)
    env = gym.make("Pendulum-v1")
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-2.5, 2.5, size=1).astype(np.float32)
        next_obs, r, *_ = env.step(a)
        assert cirl.pendulum_features(obs[None], a[None])[0] @ cirl.PENDULUM_TRUE_WEIGHTS == pytest.approx(r, abs=1e-4)
        obs = next_obs


def test_pendulum_features_reject_bad_shapes():
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        cirl.pendulum_features(np.zeros((4, 2)), np.zeros(4))
    with pytest.raises(ValueError, match="actions"):
        cirl.pendulum_features(np.zeros((4, 3)), np.zeros(3))


def test_state_action_feature_expectations_by_hand():
    # two episodes: s = 1, 2, 3 with actions 10, 20 ; s = 5, 6 with action 30;  phi(s, a) = [s, a]
    traj = Trajectories.from_episodes([np.array([1.0, 2.0, 3.0]), np.array([5.0, 6.0])],
                                      [np.array([10.0, 20.0]), np.array([30.0])])
    mu = state_action_feature_expectations(traj, lambda s, a: np.stack([s, a], axis=1), gamma=0.5)
    np.testing.assert_allclose(mu, [(1 + 0.5 * 2 + 5) / 2, (10 + 0.5 * 20 + 30) / 2])   # the last states take no action
    with pytest.raises(ValueError, match="features"):
        state_action_feature_expectations(traj, lambda s, a: np.ones(3), gamma=0.5)
    with pytest.raises(TypeError, match="Trajectories"):
        state_action_feature_expectations([], lambda s, a: s, gamma=0.5)


def test_mountaincar_features_are_gaussian_bumps_over_position():
    phi = cirl.mountaincar_features(50, sigma=0.5)
    assert phi.n_features == 50 and phi.centres[0] == pytest.approx(-1.2) and phi.centres[-1] == pytest.approx(0.6)
    x = np.array([[phi.centres[10], 0.03], [phi.centres[10] + 0.5, -0.01]])
    out = phi(x)
    assert out.shape == (2, 50)
    assert out[0, 10] == pytest.approx(1.0) and out[1, 10] == pytest.approx(np.exp(-0.5))   # one sigma away
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        phi(np.zeros((3, 3)))


def test_energy_pumping_expert_reaches_the_flag():
    runs = collect("MountainCar-v0", cirl.energy_pumping_policy, episodes=5, seed=0)
    assert runs.terminated.all()
    assert runs.rewards.sum() / runs.n_episodes > -130


def test_wrapped_env_pays_the_linear_reward_and_keeps_the_true_one():
    w = np.array([-0.3, 0.2, -0.7])
    env = cirl.wrapped_env("Pendulum-v1", cirl.pendulum_features, w, uses_actions=True)
    obs, _ = env.reset(seed=0)
    a = np.array([1.2], dtype=np.float32)
    _, r, _, _, info = env.step(a)
    assert r == pytest.approx(float(cirl.pendulum_features(obs[None], a[None])[0] @ w))
    assert info["original_reward"] == pytest.approx(float(cirl.pendulum_features(obs[None], a[None])[0]
                                                          @ cirl.PENDULUM_TRUE_WEIGHTS), abs=1e-4)


def test_solver_plug_in_contract_with_a_hand_made_solver():
    """Any ``solver(w) -> policy`` fits: here a 'solver' that picks among three fixed torque policies the one
    that is best for w on a few episodes. The loop's bookkeeping must line up with the calls it made."""
    candidates = [lambda o: np.zeros(1, dtype=np.float32), lambda o: np.full(1, 2.0, dtype=np.float32),
                  lambda o: np.clip(-8.0 * np.arctan2(o[1], o[0]) - 2.0 * o[2], -2, 2).astype(np.float32)[None]]
    mus = [cirl.expert_feature_expectations(collect("Pendulum-v1", p, episodes=2, seed=7), cirl.pendulum_features,
                                            0.99, uses_actions=True) for p in candidates]

    def solver(w):
        best = int(np.argmax([m @ w for m in mus]))
        solver.log.append({"w": np.asarray(w, dtype=float), "seconds": 0.0})
        return candidates[best]
    solver.log = []
    expert = collect("Pendulum-v1", candidates[2], episodes=2, seed=11)
    res = cirl.continuous_irl("Pendulum-v1", cirl.pendulum_features, expert, solver=solver, method="lp",
                              uses_actions=True, iterations=3, episodes=2, eval_episodes=3, progress=False)
    h = res.history
    assert h["w"].shape == (4, 3) and h["mu"].shape == (3, 3) and h["margin"].shape == (3,)
    assert h["true_return"].shape == (3,) and res.true_returns.shape == (3,)
    assert np.all(np.abs(res.w) <= 1 + 1e-9)
    np.testing.assert_allclose(h["w"][-1], res.w)          # the final policy was trained on the final weights
    assert res.policy is candidates[int(np.argmax([m @ res.w for m in mus]))]   # the solver's answer is returned
    assert res.index == 3
    with pytest.raises(ValueError, match="method"):
        cirl.continuous_irl("Pendulum-v1", cirl.pendulum_features, expert, solver=solver, method="qp")


def test_lp_irl_sampled_takes_an_expert_mu_array_only_with_evaluate():
    with pytest.raises(ValueError, match="evaluate"):
        lp_irl_sampled(None, None, np.zeros(3), solver=lambda w: None)
    with pytest.raises(ValueError, match="1-D"):
        lp_irl_sampled(None, None, np.zeros((2, 3)), solver=lambda w: None, evaluate=lambda p: np.zeros(3))


def test_positive_features_put_the_lp_on_the_corner():
    """mu_E smaller than every other policy's in each positive feature -> w = (-1, -1, -1): -0.577 once normalised."""
    mu_E = np.array([1.0, 2.0, 0.5])
    others = mu_E + np.array([[3.0, 0.1, 0.2], [0.5, 4.0, 0.01], [1.0, 1.0, 1.0]])
    w = sampled_lp_step(mu_E, others, 2.0)
    np.testing.assert_allclose(w / np.linalg.norm(w), -np.ones(3) / np.sqrt(3), atol=1e-9)


def test_projection_step_from_hand_made_policies_points_near_the_true_reward():
    """Algorithm 5's first step from a braking and a spinning policy: w = mu_E - mu_bar is within 10 degrees of the
    true direction of Eq. 8.2, while the LP step from the same two policies lands on the corner (-0.577 each)."""
    mu = lambda runs: state_action_feature_expectations(runs, cirl.pendulum_features, 0.99)   # noqa: E731
    mu_E = mu(load_expert("pendulum"))
    mu_brake = mu(collect("Pendulum-v1", cirl.pendulum_brake_policy, episodes=10, seed=0))
    mu_spin = mu(collect("Pendulum-v1", cirl.pendulum_spin_policy, episodes=10, seed=0))
    w = mu_E - projection_step(mu_E, mu_brake, mu_spin)
    true = cirl.PENDULUM_TRUE_WEIGHTS
    cosine = w @ true / (np.linalg.norm(w) * np.linalg.norm(true))
    assert cosine > np.cos(np.radians(10)), cosine
    w_lp = sampled_lp_step(mu_E, np.array([mu_brake, mu_spin]), 2.0)
    np.testing.assert_allclose(w_lp / np.linalg.norm(w_lp), -np.ones(3) / np.sqrt(3), atol=1e-9)


@pytest.mark.learning
def test_sac_on_the_projection_reward_swings_the_pendulum_up():
    """A real learning check: SAC trained for 4,000 steps on the reward of one projection step (above) swings
    up and holds the pendulum, measured on the true reward (random policy about -1200, expert -136).

    Swing-up is all or nothing at this budget: a run either holds the pendulum (about -150 to -250) or never
    finds the swing (about -1200); which one a seed gets changes with the CPU. So three seeds train and at
    least one must swing up (training stops at the first that does).
    Measured pass rate (seed offsets 0-10 under the base, generic, AVX2 and one-thread variants): 11 of 12 single runs swing up, so 1 of 3 fails about 0.06 % of the time."""
    torch.set_num_threads(1)
    mu = lambda runs: state_action_feature_expectations(runs, cirl.pendulum_features, 0.99)   # noqa: E731
    mu_E = mu(load_expert("pendulum"))
    mu_brake = mu(collect("Pendulum-v1", cirl.pendulum_brake_policy, episodes=10, seed=0))
    mu_spin = mu(collect("Pendulum-v1", cirl.pendulum_spin_policy, episodes=10, seed=0))
    w = mu_E - projection_step(mu_E, mu_brake, mu_spin)

    def true_return(s):
        policy = cirl.sac_solver("Pendulum-v1", cirl.pendulum_features, total_steps=4_000, seed=s)(w / np.linalg.norm(w))
        return evaluate_policy(policy, "Pendulum-v1", 5, 50_000)[0]
    assert_k_of_n((true_return(s) for s in seeds(1, 2, 3)), lambda m: m > -300, 1, "SAC on the projection reward, true return")
