"""The ProMP baseline of chapter 11 (:mod:`irl_course.robot.movement_primitives`)."""

import numpy as np
import pytest

from irl_course.capstone.demonstrations import expert_paths
from irl_course.capstone.methods import imitation
from irl_course.robot import movement_primitives as mp
from irl_course.robot.envs.meat_hook_env import TCPMeatHookEnv
from irl_course.robot.envs.meat_hook_task import GOAL, MAX_STEPS, STEP_SIZE

# a start well outside the human spread (std 14, 16, 2 mm): 5 cm, 5 cm and 3 cm off the human mean
OFFSET = np.array([0.05, -0.05, 0.03])


@pytest.fixture(scope="module")
def demos():
    return expert_paths()


@pytest.fixture(scope="module")
def promp(demos):
    return mp.fit_promp(demos)


def on_phase_grid(path, n):
    """A demonstration at n evenly spaced phases z = t / (T - 1), by linear interpolation: (n, 3)."""
    z = np.linspace(0.0, 1.0, len(path))
    return np.stack([np.interp(np.linspace(0.0, 1.0, n), z, path[:, d]) for d in range(path.shape[1])], axis=1)


def test_fit_reproduces_the_demonstrations_mean(demos, promp):
    assert promp.mean.shape == (3 * mp.N_BASIS,)
    assert promp.cov.shape == (3 * mp.N_BASIS, 3 * mp.N_BASIS)
    assert promp.weights.shape == (len(demos), 3 * mp.N_BASIS)
    np.testing.assert_allclose(promp.cov, promp.cov.T)
    assert np.all(np.linalg.eigvalsh(promp.cov) > 0)             # the regulariser makes it positive definite
    target = np.mean([on_phase_grid(d, 100) for d in demos], axis=0)
    # measured: 0.76 mm worst coordinate with 40 basis functions
    assert np.abs(mp.mean_path(promp, 100) - target).max() < 0.002


def test_fit_of_smooth_curves_is_exact_and_the_spread_is_theirs():
    z = np.linspace(0.0, 1.0, 50)[:, None]
    base = np.hstack([z, z**2, np.sin(3 * z)])
    shifts = np.array([[-0.01, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, -0.02, 0.0]])
    paths = [base + s for s in shifts]
    p = mp.fit_promp(paths, n_basis=15, cov_reg=1e-10)
    np.testing.assert_allclose(mp.mean_path(p, 50), base, atol=2e-4)
    # the normalised basis represents constant offsets exactly, so the path's std is the shifts' std
    np.testing.assert_allclose(mp.path_std(p, 50)[25], shifts.std(axis=0, ddof=1), atol=1e-4)


def test_conditioning_passes_through_the_point(promp):
    before = mp.mean_path(promp, 101)[50]
    point = before + np.array([0.04, -0.03, 0.05])
    c = mp.condition(promp, 0.5, point)
    after = mp.mean_path(c, 101)
    np.testing.assert_allclose(after[50], point, atol=1e-3)
    assert np.all(mp.path_std(c, 101)[50] < 0.001)                # pinned there ...
    assert np.all(mp.path_std(c, 101)[50] < mp.path_std(promp, 101)[50])
    assert np.all(np.linalg.eigvalsh(c.cov) > 0)                 # ... and still a distribution
    # several points at once: the start and the hook
    start = mp.mean_path(promp, 2)[0] + OFFSET
    both = mp.mean_path(mp.condition(promp, [0.0, 1.0], np.stack([start, GOAL])), 11)
    np.testing.assert_allclose(both[0], start, atol=1e-3)
    np.testing.assert_allclose(both[-1], GOAL, atol=1e-3)


def test_a_path_from_elsewhere_reaches_the_hook(demos, promp):
    env = TCPMeatHookEnv()
    start = env.task.spread.mean + OFFSET
    path = mp.rollout_promp(promp, start)
    assert np.linalg.norm(path[0] - start) < 1e-3
    assert np.linalg.norm(path[-1] - GOAL) < 1e-3
    assert len(path) - 1 <= MAX_STEPS
    assert env.task.success_along(path).any()
    # and the same in the env, as a policy
    policy = mp.ProMPPolicy(promp)
    obs, info = env.reset(options={"start": start})
    done = trunc = False
    while not (done or trunc):
        obs, _, done, trunc, info = env.step(policy(obs))
    assert info["is_success"]
    assert env.steps <= MAX_STEPS


def test_actions_are_within_the_env_limit(promp):
    start = TCPMeatHookEnv().task.spread.mean - OFFSET
    path = mp.rollout_promp(promp, start)
    actions = mp.promp_actions(path)
    assert actions.shape == (len(path) - 1, 3)
    assert np.linalg.norm(actions, axis=1).max() <= STEP_SIZE + 1e-12
    assert np.abs(actions).max() <= STEP_SIZE
    np.testing.assert_allclose(path[0] + np.cumsum(actions, axis=0), path[1:], atol=1e-12)


def test_evaluate_promp_succeeds_on_unseen_starts():
    # measured over seeds 0-4 (100 episodes): 100% success, Fréchet to the nearest demonstration
    # 2.3-2.8 cm per seed (the median between two demonstrations is 8.7 cm)
    r = imitation.evaluate_promp(seed=0, n_eval=20)
    assert r["success_rate"] >= 0.9
    assert r["frechet"] < r["human_spread_frechet"]
    assert r["final_distance"] <= 0.02 + 1e-9
    assert len(r["episodes"]["success"]) == 20
    assert max(r["episodes"]["steps"]) <= MAX_STEPS


GOOD = [np.zeros((5, 3)), np.ones((6, 3))]


@pytest.mark.parametrize("call, message", [
    (lambda p: mp.fit_promp(np.zeros((5, 3))), "list of demonstrations"),
    (lambda p: mp.fit_promp([np.zeros((5, 3))]), "at least 2 demonstrations"),
    (lambda p: mp.fit_promp([np.zeros((5, 3)), np.zeros((5, 2))]), "same D"),
    (lambda p: mp.fit_promp([np.zeros((5, 3)), np.full((5, 3), np.nan)]), "NaN"),
    (lambda p: mp.fit_promp([np.zeros(5), np.zeros(5)]), r"\(T, D\)"),
    (lambda p: mp.fit_promp(GOOD, n_basis=1), "n_basis must be an integer >= 2"),
    (lambda p: mp.fit_promp(GOOD, ridge=-1.0), "ridge must be a non-negative"),
    (lambda p: mp.fit_promp(GOOD, cov_reg=0.0), "cov_reg must be a positive"),
    (lambda p: mp.condition(p, 1.5, GOAL), r"in \[0, 1\]"),
    (lambda p: mp.condition(p, 0.5, np.zeros(2)), "point must be 1 finite point"),
    (lambda p: mp.condition(p, [0.0, 1.0], GOAL), "point must be 2 finite point"),
    (lambda p: mp.condition(p, 0.5, GOAL, sigma_y=0.0), "sigma_y must be a positive"),
    (lambda p: mp.mean_path(p, 1), "n_steps must be an integer >= 2"),
    (lambda p: mp.promp_actions(np.array([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0]])), "longer than the action limit"),
])
def test_bad_input_raises(promp, call, message):
    with pytest.raises(ValueError, match=message):
        call(promp)
