import numpy as np
import pytest

from irl_course.irl.apprenticeship import apprenticeship, mixture_weights, projection_step
from irl_course.irl.demonstrations import collect
from irl_course.irl.features import exact_feature_expectations, one_hot
from irl_course.irl.gridworlds import macro_cell_features, windy_gridworld
from irl_course.irl.lp_irl import value_iteration_solver
from irl_course.tabular import FiniteMDP, value_iteration
from irl_course.utils import budget

GAMMA = 0.99


def macro_cell_problem(size, seed=1):
    mdp = windy_gridworld(size, size, wind=0.3, gamma=GAMMA, sparse=True)  # uniform start distribution
    Phi = macro_cell_features(size, size, 4) * (1 - GAMMA)
    rng = np.random.default_rng(seed)
    k = Phi.shape[1]
    w_true = np.where(rng.random(k) < 0.1, rng.random(k), 0.0)
    solver = value_iteration_solver(mdp, Phi, tol=1e-6)
    evaluate = lambda pi: exact_feature_expectations(mdp, pi, Phi)  # noqa: E731
    return solver, evaluate, evaluate(solver(w_true))


def test_projection_converges_on_macro_cell_gridworld():
    size = budget(full=32, quick=32)
    solver, evaluate, mu_E = macro_cell_problem(size)
    res = apprenticeship(None, None, mu_E, solver=solver, evaluate=evaluate, method="projection", iterations=30,
                         epsilon=1e-6, seed=1, progress=False)
    t = res.history["t"]
    assert np.all(np.diff(t) <= 1e-12)                   # the margin never increases
    assert min(t[-1], res.history["distance"][-1]) <= 0.005
    assert np.linalg.norm(mu_E - res.mu_mixture) <= 0.005
    assert np.isclose(res.mixture.sum(), 1) and np.all(res.mixture >= 0)


def test_max_margin_beats_or_matches_projection_early():
    solver, evaluate, mu_E = macro_cell_problem(16)
    kw = dict(solver=solver, evaluate=evaluate, iterations=8, epsilon=1e-6, seed=1, progress=False)
    proj = apprenticeship(None, None, mu_E, method="projection", **kw)
    mm = apprenticeship(None, None, mu_E, method="max_margin", **kw)
    assert np.all(np.diff(mm.history["t"]) <= 1e-7)
    assert mm.history["distance"][-1] <= proj.history["distance"][-1] + 1e-9


def test_max_margin_dual_equals_primal():
    rng = np.random.default_rng(0)
    mus = rng.random((4, 3))
    mu_E = np.array([2.0, 2.0, 2.0])  # outside the hull
    lam = mixture_weights(mu_E, mus)
    t = np.linalg.norm(mu_E - lam @ mus)
    w = (mu_E - lam @ mus) / t
    assert np.isclose(np.min((mu_E - mus) @ w), t, atol=1e-6)  # the hull distance is the max margin
    for _ in range(200):  # no unit w does better
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        assert np.min((mu_E - mus) @ v) <= t + 1e-6


def test_projection_step_by_hand():
    out = projection_step(np.array([1.0, 1.0]), np.array([0.0, 0.0]), np.array([2.0, 0.0]))
    np.testing.assert_allclose(out, [1.0, 0.0])


def test_cliffwalking_one_hot_follows_expert_path():
    mdp = FiniteMDP.from_gymnasium("CliffWalking-v1", gamma=GAMMA)
    _, pi_E = value_iteration(mdp)
    expert = collect("CliffWalking-v1", pi_E, episodes=1, seed=0, max_steps=100)
    solver = value_iteration_solver(mdp, np.eye(48))
    res = apprenticeship("CliffWalking-v1", one_hot(48), expert, solver=solver, gamma=GAMMA, episodes=1,
                         max_steps=100, iterations=30, seed=0, progress=False)
    greedy = solver(res.w)
    path = collect("CliffWalking-v1", greedy, episodes=1, seed=0, max_steps=100).observations
    np.testing.assert_array_equal(path, expert.observations)


def test_bad_input():
    with pytest.raises(ValueError, match="method"):
        apprenticeship(None, None, np.ones(2), solver=lambda w: 0, evaluate=lambda p: np.ones(2), method="svm")
    with pytest.raises(ValueError, match="shape"):
        apprenticeship(None, None, np.ones(2), solver=lambda w: 0, evaluate=lambda p: np.ones(3))
    with pytest.raises(ValueError, match="finite"):
        apprenticeship(None, None, np.array([np.nan]), solver=lambda w: 0, evaluate=lambda p: np.ones(1))


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
def test_reward_wrapper_passes_check_env_and_keeps_original_reward():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    from irl_course.irl.reward_wrapper import LinearRewardWrapper

    w = np.arange(48.0)
    env = LinearRewardWrapper(gym.make("CliffWalking-v1"), lambda s, a, s2: one_hot(48)(s2), w)
    check_env(env, skip_render_check=True)
    env.reset(seed=0)
    s2, r, *_, info = env.step(0)  # up from the start (36) to 24
    assert s2 == 24 and r == 24.0 and info["original_reward"] == -1
    bad = LinearRewardWrapper(gym.make("CliffWalking-v1"), lambda s, a, s2: np.ones(3), w)
    bad.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        bad.step(0)
