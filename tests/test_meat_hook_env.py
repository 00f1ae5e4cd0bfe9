"""Chapter 11: the meat-hook environments (thesis §8.2) in the TCP simulation and on the PyBullet UR5."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from irl_course.capstone import demonstrations as expert_data
from irl_course.robot import se3, vive
from irl_course.robot.envs import meat_hook_env as mhe
from irl_course.robot.envs import meat_hook_task as mht
from irl_course.robot.envs import meat_hook_ur5 as mhu
from irl_course.robot.envs.registration import MEAT_HOOK_ENV_IDS, register_envs

N_SETS = (2, 4, 100)


@pytest.fixture(scope="module")
def ur5():
    env = mhu.UR5MeatHookEnv(viapoints=4, render_mode="rgb_array")
    yield env
    env.close()


@pytest.fixture(scope="module")
def paths():
    return expert_data.expert_paths()


def descend_onto_tip(env, start):
    """Start at ``start`` and move straight towards the tip until the episode ends; returns the last info."""
    obs, _ = env.reset(options={"start": start})
    for _ in range(env.task.max_steps):
        obs, _, term, trunc, info = env.step(np.clip(env.task.goal - env.tcp, -0.02, 0.02))
        if term or trunc:
            return term, info
    raise AssertionError("the episode did not end")


# -- registration, check_env, rendering -------------------------------------------------------------------
def test_ids_registered():
    register_envs()
    assert MEAT_HOOK_ENV_IDS == ("irl_course/MeatHook-v0", "irl_course/UR5MeatHook-v0")
    assert all(i in gym.registry for i in MEAT_HOOK_ENV_IDS)


@pytest.mark.parametrize("n", N_SETS)
@pytest.mark.parametrize("env_id", MEAT_HOOK_ENV_IDS)
def test_check_env(env_id, n):
    register_envs()
    env = gym.make(env_id, viapoints=n)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env's warnings count as failures
        check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (n + 5,) and env.action_space.shape == (3,)
    np.testing.assert_allclose(env.action_space.high, 0.02)
    env.close()


@pytest.mark.parametrize("env_id", MEAT_HOOK_ENV_IDS)
def test_render_headless(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (240, 320, 3) and frame.std() > 5  # not blank
    env.close()


# -- seeds and starts -------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", MEAT_HOOK_ENV_IDS)
def test_same_seed_same_episode(env_id):
    def run(seed):
        env = gym.make(env_id, viapoints=4)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(12):
            obs, r, *_ = env.step(env.action_space.sample())
            out.append(np.append(obs, r))
        env.close()
        return np.concatenate(out)

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3)[:3], run(4)[:3])  # another seed, another start


def test_starts_have_the_human_spread(paths):
    env = mhe.TCPMeatHookEnv()
    starts = np.stack([env.reset(seed=s)[0][:3] for s in range(300)]).astype(float)
    human = np.stack([p[0] for p in paths])
    spread = env.task.spread
    np.testing.assert_allclose(spread.mean, human.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(starts.mean(axis=0), human.mean(axis=0), atol=3 * human.std(axis=0).max() / np.sqrt(30))
    ratio = starts.std(axis=0) / human.std(axis=0, ddof=1)
    assert np.all((ratio > 0.6) & (ratio < 1.3)), ratio  # the truncated normal keeps ~95 % of the spread
    assert np.all(np.linalg.norm(starts - spread.mean, axis=1) < 0.1)  # near the table edge
    assert env.task.workspace.contains(starts).all()
    fixed = mhe.TCPMeatHookEnv(random_start=False)
    np.testing.assert_allclose(fixed.reset(seed=1)[0][:3], spread.mean, atol=1e-6)


def _contract(batch, n, seed, steps, rng, scale=0.03):
    """Step ``batch`` (a vector env of n meat-hook envs) against n single envs reset with seed + i, both
    autoresetting the Gymnasium NEXT_STEP way; return the number of episode ends seen."""
    singles = [gym.make("irl_course/MeatHook-v0", viapoints=batch.unwrapped.n_viapoints) for _ in range(n)]
    obs_b, _ = batch.reset(seed=seed)
    obs_s = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_allclose(obs_b, obs_s, atol=1e-6)
    pending = np.zeros(n, dtype=bool)          # the single env ended last step: this step resets it
    ends = 0
    for _ in range(steps):
        a = rng.uniform(-scale, scale, (n, 3)).astype(np.float32)
        obs_b, r_b, term_b, trunc_b, _ = batch.step(a)
        for i, e in enumerate(singles):
            if pending[i]:
                o, r, te, tr = e.reset()[0], 0.0, False, False     # no seed: the env's own generator goes on
            else:
                o, r, te, tr, _ = e.step(a[i])
            np.testing.assert_allclose(obs_b[i], o, atol=1e-6)
            assert r_b[i] == pytest.approx(r, rel=1e-5, abs=1e-6)
            assert (bool(term_b[i]), bool(trunc_b[i])) == (te, tr)
            pending[i] = te or tr
        ends += int(pending.sum())
    return ends


def test_vector_env_equals_single_envs_with_autoresets():
    """Env i of the vector env after reset(seed=s) is gym.make(...).reset(seed=s + i), step for step,
    through NEXT_STEP autoresets (truncations at T = 75 and successes both)."""
    n = 4
    batch = mhe.MeatHookVectorEnv(n, viapoints=100)
    ends = _contract(batch, n, 7, 2 * mht.MAX_STEPS + 5, np.random.default_rng(0))
    assert ends >= n * 2                       # every env truncated twice, and was reset after it
    # successes too: steer towards the hook from above, so that some episodes terminate early
    batch = mhe.MeatHookVectorEnv(3, viapoints=2)
    obs, _ = batch.reset(seed=3)
    singles = [mhe.TCPMeatHookEnv(viapoints=2) for _ in range(3)]
    for i, e in enumerate(singles):
        e.reset(seed=3 + i)
    goal = batch.task.goal
    terminated_seen, pending = 0, np.zeros(3, dtype=bool)
    for t in range(2 * mht.MAX_STEPS):
        above = goal + [0, 0, 0.05]
        target = np.where(np.linalg.norm(obs[:, :2] - goal[:2], axis=1, keepdims=True) > 0.005, above, goal)
        a = np.clip(target - obs[:, :3], -0.02, 0.02)
        obs, r, term, trunc, _ = batch.step(a)
        for i, e in enumerate(singles):
            if pending[i]:
                o, te, tr = e.reset()[0], False, False
            else:
                o, _, te, tr, _ = e.step(a[i])
            np.testing.assert_allclose(obs[i], o, atol=1e-6)
            assert (bool(term[i]), bool(trunc[i])) == (te, tr)
            pending[i] = te or tr
        terminated_seen += int(term.sum())
    assert terminated_seen >= 3


def test_vector_env_make_vec_and_partial_reset():
    register_envs()
    envs = gym.make_vec("irl_course/MeatHook-v0", num_envs=5, vectorization_mode="vector_entry_point", viapoints=4)
    assert isinstance(envs.unwrapped, mhe.MeatHookVectorEnv) and envs.num_envs == 5
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (5, 4 + 5) and obs.dtype == np.float32 and envs.observation_space.contains(obs)
    obs2, *_ = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs2)
    before = obs2.copy()
    mask = np.array([True, False, True, False, False])
    obs3, _ = envs.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(obs3[~mask], before[~mask])           # the others go on where they were
    assert np.all(obs3[mask, -1] == 0.0)                                # t / T = 0: a fresh episode
    assert _contract(mhe.MeatHookVectorEnv(2, viapoints=4), 2, 11, 10, np.random.default_rng(1)) == 0
    with pytest.raises(ValueError, match="NaN"):
        envs.step(np.full((5, 3), np.nan))
    with pytest.raises(ValueError, match="shape"):
        envs.step(np.zeros(3))
    with pytest.raises(ValueError, match="num_envs"):
        mhe.MeatHookVectorEnv(0)
    with pytest.raises(ValueError, match="seeds"):
        envs.reset(seed=[1, 2])
    envs.close()


def test_scaled_vector_actions_play_unit_actions_as_metres():
    plain, scaled = mhe.MeatHookVectorEnv(2), mhe.ScaledVectorActions(mhe.MeatHookVectorEnv(2))
    assert scaled.single_action_space.low.tolist() == [-1.0] * 3
    plain.reset(seed=4), scaled.reset(seed=4)
    u = np.array([[1.0, -0.5, 0.25], [3.0, 0.0, -1.0]], dtype=np.float32)       # 3.0 is clipped to 1
    o1, *_ = plain.step(np.float32(0.02) * np.clip(u, -1, 1))
    o2, *_ = scaled.step(u)
    np.testing.assert_array_equal(o1, o2)


# -- observation, features, reward -------------------------------------------------------------------------
@pytest.mark.parametrize("n", N_SETS)
def test_reward_is_w_dot_phi_and_running_minimum(n):
    rng = np.random.default_rng(n)
    for weights in (None, rng.uniform(-1, 1, n + 1)):
        env = mhe.TCPMeatHookEnv(viapoints=n, weights=weights)
        w = mht.baseline_weights(n) if weights is None else weights
        obs, _ = env.reset(seed=0)
        positions, observations = [env.tcp.copy()], [obs]
        for _ in range(40):
            obs, r, term, trunc, _ = env.step(rng.uniform(-0.02, 0.02, 3))
            positions.append(env.tcp.copy()), observations.append(obs)
            phi = mht.meat_hook_features(obs, n)
            assert phi.shape == (n + 1,)
            assert r == pytest.approx(float(phi.astype(float) @ w), rel=1e-12, abs=1e-12)  # Eq. 8.3
        O, P = np.stack(observations), np.stack(positions)
        d = np.linalg.norm(P[:, None, :] - env.task.viapoints, axis=2)                      # (t, N)
        np.testing.assert_allclose(O[:, 3:3 + n], np.minimum.accumulate(d, axis=0), atol=1e-6)  # running min
        assert np.all(np.diff(O[:, 3:3 + n], axis=0) <= 0)
        np.testing.assert_allclose(O[:, 3 + n], np.linalg.norm(P - env.task.goal, axis=1), atol=1e-6)  # d_g
        np.testing.assert_allclose(O[:, -1], np.arange(41) / 75, atol=1e-7)                # t / T
    # batched over leading dimensions, and the one-argument form for the IRL code
    stack = np.stack([O, O])
    phi = mht.meat_hook_features(stack, n)
    assert phi.shape == (2, 41, n + 1)
    np.testing.assert_array_equal(phi[1, :, 0], O[:, 3 + n])
    fmap = mht.meat_hook_feature_map(n)
    assert fmap.n_features == n + 1
    np.testing.assert_array_equal(fmap(O), phi[0])


def test_baseline_reward_sign():
    env = mhe.TCPMeatHookEnv(viapoints=2, random_start=False)
    obs, _ = env.reset()
    _, r_toward, *_ = env.step(np.clip(env.task.goal - env.tcp, -0.02, 0.02))
    env.reset()
    _, r_away, *_ = env.step(-np.clip(env.task.goal - env.tcp, -0.02, 0.02))
    assert r_toward < 0 and r_away < r_toward  # r = -(d_g + sum d_v): closer is better
    np.testing.assert_array_equal(env.task.weights, [-1, -1, -1])


def test_observation_bounds_hold_at_the_workspace_edges():
    env = mhe.TCPMeatHookEnv(viapoints=100)
    space = env.observation_space
    env.reset(seed=0)
    for direction in np.eye(3).tolist() + (-np.eye(3)).tolist():  # push against every wall for 75 steps
        env.reset(seed=0)
        for _ in range(75):
            obs, *_ = env.step(0.02 * np.asarray(direction))
            assert space.contains(obs)


def test_viapoint_sets():
    v2, v4 = mht.viapoint_set(2), mht.viapoint_set(4)
    np.testing.assert_array_equal(v4[:2], v2)
    np.testing.assert_allclose(v2[1], mht.GOAL + [0, 0, mht.APPROACH_HEIGHT])          # top of the hook
    assert v2[0][2] > mht.NOMINAL_START[2]                                             # table edge, lifted
    np.testing.assert_allclose(v4[2][:2], (v2[0][:2] + v2[1][:2]) / 2)                 # floating between,
    assert v4[2][2] > (v2[0][2] + v2[1][2]) / 2 + 0.1                                  # well above the line
    demos = expert_data.expert_paths()
    v100 = mht.viapoint_set(100)
    np.testing.assert_array_equal(v100, mht.viapoint_set(100))                        # seeded, fixed
    for i, d in enumerate(demos):                                                     # 10 from each demo
        block = v100[10 * i:10 * i + 10]
        assert np.all(np.min(np.linalg.norm(block[:, None] - d[None], axis=2), axis=1) == 0)
    far = np.min(np.linalg.norm(np.concatenate(demos) - v4[3], axis=1))
    assert far > 0.3                                                                   # a distraction
    custom = np.array([[-0.3, 0.4, 0.3]])
    env = mhe.TCPMeatHookEnv(viapoints=custom)
    assert env.observation_space.shape == (6,)


# -- episodes: truncation and the success test ------------------------------------------------------------
def test_truncation_at_75_steps():
    env = mhe.TCPMeatHookEnv()
    env.reset(seed=0)
    for t in range(75):
        _, _, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
        assert not term and trunc == (t == 74)
    assert not info["is_success"]


def test_success_from_above_not_from_below():
    env = mhe.TCPMeatHookEnv()
    tip = env.task.goal
    term, info = descend_onto_tip(env, tip + [0.0, 0.0, 0.06])
    assert term and info["is_success"] and info["distance"] <= 0.02 and env.tcp[2] >= tip[2] - 0.01
    term, info = descend_onto_tip(env, tip - [0.0, 0.0, 0.06])    # up from below: at the tip, no success
    assert not term and info["distance"] < 1e-9
    term, info = descend_onto_tip(env, tip + [0.08, 0.0, 0.0])    # level from the side: no success
    assert not term and info["distance"] < 1e-9
    # the test itself, case by case: (previous point, point), armed (rule 5) or not
    above, at = tip + [0, 0, 0.015], tip + [0, 0, 0.001]
    assert env.task.is_success(above, at, True)
    assert not env.task.is_success(above, at, False)                              # did not come down the cylinder
    assert not env.task.is_success(at, above, True)                               # rising
    assert not env.task.is_success(tip + [0, 0, 0.0025], tip + [0, 0, 0.001], True)  # 1.5 mm: not a descent
    assert not env.task.is_success(tip + [0, 0, 0.01], tip - [0, 0, 0.012], True)   # ends under the hook
    assert not env.task.is_success(tip + [0, 0, 0.06], tip + [0, 0, 0.04], True)    # not there yet
    assert env.task.is_success(np.stack([above, at]), np.stack([at, above]), np.array([True, True])).tolist() \
        == [True, False]


def run_actions(env, start, actions):
    """Reset at ``start``, take ``actions``; returns the list of (terminated, truncated) per step."""
    env.reset(options={"start": start})
    out = []
    for a in actions:
        _, _, term, trunc, _ = env.step(np.asarray(a, dtype=np.float32))
        out.append((term, trunc))
        if term or trunc:
            break
    return out


def gaming_paths(tip):
    """(start, actions) of the two paths that gamed the one-step "from above" test: up from under the tip to
    1 mm above it, then 2.5 mm down; level at tip height + 3 mm from the side, dipping on the last step."""
    up = (tip - [0.0, 0.0, 0.02], [[0, 0, 0.02], [0, 0, 0.001], [0, 0, -0.0025]])
    side = (tip + [0.08, 0.0, 0.003], [[-0.02, 0, 0]] * 3 + [[-0.02, 0, -0.0025]])
    return {"up from below": up, "level from the side": side}


def test_success_cannot_be_gamed_in_one_step():
    env = mhe.TCPMeatHookEnv()
    tip = env.task.goal
    for name, (start, actions) in gaming_paths(tip).items():
        # the last step alone passes rules 1-4: that is what the one-step test looked at
        path = start + np.cumsum(np.vstack([[0, 0, 0], actions]), axis=0)
        assert np.linalg.norm(path[-1] - tip) <= 0.02 and path[-2, 2] - path[-1, 2] >= 0.002, name
        steps = run_actions(env, start, actions)
        assert not any(term for term, _ in steps), name
        assert not env.task.success_along(path).any(), name
        batch = mhe.MeatHookVectorEnv(2)
        batch.reset(seed=0)
        batch.tcp[:] = start
        batch.armed[:] = env.task.approach_armed(batch.tcp, False)
        for a in actions:
            _, _, term, _, _ = batch.step(np.tile(a, (2, 1)))
            assert not term.any(), name
    # the flag is reset at reset(): armed in one episode, gamed in the next
    run_actions(env, tip + [0, 0, 0.06], [[0, 0, -0.02]])
    assert env.armed
    start, actions = gaming_paths(tip)["level from the side"]
    assert not any(term for term, _ in run_actions(env, start, actions))
    # the honest descents: straight down from 6 cm, and from the side high up, then down the cylinder
    steps = run_actions(env, tip + [0, 0, 0.06], [[0, 0, -0.02]] * 4)
    assert steps[-1][0] and len(steps) <= 3
    high = tip + [0.06, 0.0, 0.05]
    steps = run_actions(env, high, [[-0.02, 0, 0]] * 3 + [[0, 0, -0.02]] * 4)
    assert steps[-1][0]
    # entering the cylinder below the arming height does not arm it; leaving it through the side disarms it
    low = tip + [0.06, 0.0, 0.025]
    assert not any(t for t, _ in run_actions(env, low, [[-0.02, 0, 0]] * 3 + [[0, 0, -0.02]] * 2))
    assert not any(t for t, _ in run_actions(env, tip + [0, 0, 0.05],
                                             [[0, 0, -0.02], [0, 0, -0.01], [0.02, 0, 0], [0.005, 0, 0],
                                              [-0.02, 0, 0], [-0.005, 0, -0.02]]))


def test_success_cannot_be_gamed_on_the_ur5(ur5):
    """The meat's collision with the goal hook is off, so nothing but the success test stops these."""
    tip = ur5.task.goal
    for name, (start, actions) in gaming_paths(tip).items():
        steps = run_actions(ur5, start, actions)
        assert len(steps) == len(actions) and not any(term for term, _ in steps), name
        assert np.linalg.norm(ur5.tcp - tip) < 0.005 and ur5.contacts == 0, name   # it got there, untouched


def test_success_from_above_on_the_ur5(ur5):
    term, info = descend_onto_tip(ur5, ur5.task.goal + [0.0, 0.0, 0.06])
    assert term and info["is_success"] and info["contacts"] == 0


# -- the tree and the demonstrations -------------------------------------------------------------------------
def test_tree_hook_tip_is_the_goal_and_the_demos_end_there(ur5, paths):
    tree = ur5.tree
    tips = tree.hook_tips()
    goal_hook = ur5.robot.goal_hook
    np.testing.assert_allclose(tips[goal_hook], vive.EXPERT_GOAL, atol=1e-12)
    np.testing.assert_allclose(tips[goal_hook], ur5.task.goal, atol=1e-12)
    assert tips[goal_hook][2] == tips[:, 2].max()                         # on the top tier
    post = np.asarray(tree.position)
    to_base = -tips[goal_hook][:2] / np.linalg.norm(tips[goal_hook][:2])
    pointing = (tips[goal_hook][:2] - post) / np.linalg.norm(tips[goal_hook][:2] - post)
    assert pointing @ to_base > 0.999                                     # the hook points at the robot
    ends = np.stack([p[-1] for p in paths])
    d = np.linalg.norm(ends - tips[goal_hook], axis=1)
    assert d.max() <= mht.SUCCESS_RADIUS and ends[:, 2].min() >= tips[goal_hook][2] - mht.BELOW_TOLERANCE
    assert np.linalg.norm(ends.mean(axis=0) - tips[goal_hook]) < 0.005
    last_moves = np.stack([p[-1] - p[-2] for p in paths])
    assert np.all(last_moves[:, 2] < 0)                                   # the demos come down onto it
    # the reach envs keep chapter 10's rack
    from irl_course.robot.envs.ur5_pybullet import RACK_POSITION, ChristmasTree
    np.testing.assert_array_equal(ChristmasTree().position, RACK_POSITION)


def test_replay_succeeds_in_both_envs(ur5, paths):
    for env in (mhe.TCPMeatHookEnv(viapoints=4), ur5):
        result = mhe.replay(env, paths)
        assert result["success"].mean() >= 0.95, result
        assert np.all(result["steps"] <= 75) and np.all(result["final_distance"] <= 0.02)
    assert result["contacts"].sum() == 0  # the UR5 carries the meat along every demonstration untouched


def test_demonstrations_to_trajectories(paths):
    from irl_course.irl.features import feature_expectations

    for n in N_SETS:
        traj = mhe.demonstrations_to_trajectories(paths, viapoints=n)
        env = mhe.TCPMeatHookEnv(viapoints=n)
        assert traj.n_episodes == len(paths) and traj.terminated.all()  # every demo ends in success
        assert traj.observations.shape[1:] == (n + 5,) and traj.actions.shape[1:] == (3,)
        assert all(env.observation_space.contains(o) for o in traj.observations)
        assert np.abs(traj.actions).max() <= 0.02 and traj.actions.dtype == np.float32
        obs, acts = traj.episode(3)  # replaying its actions in the env gives its observations and rewards
        o, _ = env.reset(options={"start": obs[0][:3].astype(float)})
        np.testing.assert_allclose(o, obs[0], atol=1e-6)
        for t, a in enumerate(acts):
            o, r, *_ = env.step(a)
            np.testing.assert_allclose(o, obs[t + 1], atol=1e-6)
        mu = feature_expectations(traj, mht.meat_hook_feature_map(n), 0.99)
        assert mu.shape == (n + 1,) and np.all(mu > 0)
        np.testing.assert_allclose(traj.rewards, mht.meat_hook_features(traj.observations, n)
                                   [np.concatenate([np.arange(s + 1, s + L + 1) for s, L in
                                                    zip(traj.obs_starts(), traj.lengths)])] @ -np.ones(n + 1),
                                   rtol=1e-6)


def discounted_returns(traj, gamma):
    ends = np.cumsum(traj.lengths)
    return np.array([np.asarray(traj.rewards[e - L:e]) @ gamma ** np.arange(L) for e, L in zip(ends, traj.lengths)])


def random_episodes(env, n_episodes, seed):
    """Random-action episodes as Trajectories, with the env's rewards and terminated flags (the package's own collect)."""
    from irl_course.irl.demonstrations import collect

    return collect(env, None, episodes=n_episodes, seed=seed)


@pytest.mark.parametrize("n", (2, 4))
def test_return_equals_w_dot_mu(paths, n):
    """The env pays w . phi(s_{t+1}); meat_hook_feature_expectations sums those states, so the mean
    discounted return is w . mu on the same episodes: replayed demonstrations (they end in success) and
    random-action episodes (truncated at T = 75, and at a cap of 30). The rewards are float64 dot products
    of the float32 observations mu is also computed from, so they agree to float32 rounding of the sums
    (rtol 1e-6, atol 1e-6 on returns of order 10-100)."""
    from irl_course.irl.features import feature_expectations

    gamma = 0.97
    w = -np.random.default_rng(n).uniform(0.1, 1.0, n + 1)
    sets = {"demonstrations": mhe.demonstrations_to_trajectories(paths, viapoints=n, weights=w),
            "random": random_episodes(mhe.TCPMeatHookEnv(viapoints=n, weights=w), 3, seed=5),
            "random, cap 30": random_episodes(mhe.TCPMeatHookEnv(viapoints=n, weights=w, max_steps=30), 2, seed=9)}
    assert sets["demonstrations"].terminated.all() and not sets["random"].terminated.any()
    assert set(sets["random, cap 30"].lengths.tolist()) == {30}
    for name, traj in sets.items():
        V = discounted_returns(traj, gamma).mean()
        mu = mht.meat_hook_feature_expectations(traj, n, gamma)
        assert mu.shape == (n + 1,) and mu.dtype == np.float64
        np.testing.assert_allclose(w @ mu, V, rtol=1e-6, atol=1e-6, err_msg=name)
        # the s_0 .. s_T convention of features.feature_expectations is not this env's return
        assert abs(w @ feature_expectations(traj, mht.meat_hook_feature_map(n), gamma) - V) > 1e-3 * abs(V)
    with pytest.raises(TypeError):
        mht.meat_hook_feature_expectations(np.zeros((3, n + 5)), n, gamma)


def test_t_over_T_is_needed():
    m = mhe._time_matters()
    # the same observation but for t/T: different returns-to-go, and with more weight on v_4 the routes swap
    assert m[("baseline", 10, "straight")] < m[("baseline", 60, "straight")] - 20
    assert m[("weights", 10, "straight")] > m[("weights", 10, "detour")]
    assert m[("weights", 60, "straight")] < m[("weights", 60, "detour")]


# -- contacts on the UR5 ----------------------------------------------------------------------------------
def test_ur5_meat_into_tree_counted_and_recovered(ur5):
    tip = ur5.task.goal
    ur5.reset(options={"start": tip + [0.12, 0.0, 0.02]})
    toward_post = np.append(np.asarray(ur5.tree.position) - tip[:2], 0.0)
    toward_post = 0.02 * toward_post / np.abs(toward_post).max()
    seen, q_before = [], None
    for _ in range(20):
        q_before = ur5.robot.joint_positions()
        p_before = ur5.tcp.copy()
        _, r, term, trunc, info = ur5.step(toward_post)
        if info["contact"]:
            seen.append(info["contact_pairs"])
            np.testing.assert_allclose(ur5.robot.joint_positions(), q_before, atol=1e-12)  # undone, not respawned
            np.testing.assert_allclose(ur5.tcp, p_before, atol=1e-9)
    assert seen and info["contacts"] == len(seen) and not term
    assert any(("meat", "tree") in pairs for pairs in seen)
    assert ur5.robot.contact_pairs() == []
    for _ in range(5):  # and it moves on
        _, _, _, _, info = ur5.step(-toward_post)
    assert not info["contact"] and info["contacts"] == len(seen)
    obs, info = ur5.reset(seed=0)
    assert info["contacts"] == 0


def test_ur5_meat_into_table_and_penalty():
    env = mhu.UR5MeatHookEnv(contact_penalty=2.0)
    env.reset(seed=0)
    hit = None
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.array([0.0, 0.0, -0.02]))
        if info["contact"]:
            hit = (r, info)
            break
    assert hit is not None and ("meat", "table") in hit[1]["contact_pairs"]
    phi = mht.meat_hook_features(obs, 2).astype(float)
    assert hit[0] == pytest.approx(phi @ env.task.weights - 2.0)
    env.close()


# -- bad input ----------------------------------------------------------------------------------------------
def test_bad_actions(ur5):
    for env in (mhe.TCPMeatHookEnv(), ur5):
        env.reset(seed=0)
        for bad in ([np.nan, 0, 0], [0, np.inf, 0], [0, 0, -np.inf]):
            with pytest.raises(ValueError, match="NaN or infinite"):
                env.step(np.array(bad, dtype=np.float32))
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(2))
        before = env.tcp.copy()
        env.step(np.array([-5.0, 0.0, 0.0]))  # out of the box: clipped to -0.02 m
        np.testing.assert_allclose(env.tcp - before, [-0.02, 0, 0], atol=1e-4)


def test_bad_parameters():
    for bad in (3, 0, 99, True):
        with pytest.raises(ValueError, match="2, 4 or 100"):
            mhe.TCPMeatHookEnv(viapoints=bad)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        mhe.TCPMeatHookEnv(viapoints=np.zeros((4, 2)))
    with pytest.raises(ValueError, match="weights must be 5"):
        mhe.TCPMeatHookEnv(viapoints=4, weights=[-1, -1, -1])
    with pytest.raises(ValueError, match="weights"):
        mhe.TCPMeatHookEnv(weights=[np.nan, -1, -1])
    with pytest.raises(ValueError, match="10 demonstrations"):
        mht.viapoint_set(100, demonstrations=expert_data.expert_paths()[:5])
    with pytest.raises(ValueError, match="unreachable"):
        mhe.TCPMeatHookEnv().reset(options={"start": [2.0, 0.0, 0.3]})
    with pytest.raises(ValueError, match="n_viapoints|entries"):
        mht.meat_hook_features(np.zeros(9), 2)


def test_bad_demonstrations(paths):
    p = paths[0]
    with pytest.raises(ValueError, match="millimetres"):
        mhe.demonstrations_to_trajectories([p * 1000.0])
    world = se3.transform_points(vive.DEFAULT_T_WORLD_BASE, p)
    with pytest.raises(ValueError, match="base frame"):
        mhe.demonstrations_to_trajectories([world])                     # left in the VIVE world frame
    with pytest.raises(ValueError, match="resampled"):
        mhe.demonstrations_to_trajectories([p[::3]])                    # 0.06 m steps
    with pytest.raises(ValueError, match="units|resampled"):
        mhe.demonstrations_to_trajectories([p * 10.0])                  # decimetres: within 10 m, steps too long
    with pytest.raises(ValueError, match=r"\(T, 3\)"):
        mhe.demonstrations_to_trajectories([p[:, :2]])
    with pytest.raises(ValueError, match="NaN"):
        mhe.demonstrations_to_trajectories([np.where(np.arange(len(p))[:, None] == 5, np.nan, p)])
    with pytest.raises(ValueError, match="no demonstrations"):
        mhe.demonstrations_to_trajectories([])


def test_both_validators_share_one_step_rule(paths):
    """check_paths (the env's) and validate_demonstrations (the pipeline's) apply one step rule,
    meat_hook_demos.check_steps: Euclidean <= 0.02 m. A diagonal step of 0.02 m per axis (0.035 m long) used
    to pass the env's per-axis rule and fail the pipeline's."""
    from irl_course.capstone import demonstrations as mhd

    p = paths[0].copy()
    diagonal = np.vstack([p[:5], p[4] + [-0.02, 0.02, 0.02], p[4] + [-0.02, 0.02, 0.02] + (p[6:] - p[6])])
    assert np.abs(np.diff(diagonal, axis=0)).max() <= 0.02 + 1e-12                 # inside the action box
    assert np.linalg.norm(np.diff(diagonal, axis=0), axis=1).max() > 0.03
    for check in (mht.check_paths, mhd.validate_demonstrations, lambda x: mhe.ExpertReplay(x[0])):
        with pytest.raises(ValueError, match="resampled"):
            check([diagonal])
    longer = p.copy()
    longer[5:] += (longer[5] - longer[4]) * 0.05                                       # one step 5 % long
    for check in (mht.check_paths, mhd.validate_demonstrations):
        check(paths)                                                                    # the shipped ones pass both
        with pytest.raises(ValueError, match="step 4 .* longer than 0.02"):
            check([longer])


# -- the UR5's tool-down kinematics ---------------------------------------------------------------------------
def test_tool_frames_match_link_frames_and_ik_holds_the_meat_down(ur5, paths):
    from irl_course.robot.envs.ur5_kinematics import link_frames

    for q in np.random.default_rng(0).uniform(-np.pi, np.pi, (20, 6)):
        z, o, p, r = mhu.tool_frames(q)
        F = link_frames(q)
        np.testing.assert_allclose(z, F[:6, :3, 2], atol=1e-12)
        np.testing.assert_allclose(o, F[:6, :3, 3], atol=1e-12)
        np.testing.assert_allclose(p, F[6, :3, 3], atol=1e-12)
        np.testing.assert_allclose(r, F[6, :3, 2], atol=1e-12)
    policy = mhe.ExpertReplay(paths[0])
    obs, _ = ur5.reset(options={"start": paths[0][0]})
    for _ in range(20):
        obs, _, _, _, info = ur5.step(policy(obs))
        assert info["ik_error"] <= 1e-4
        tool_axis = ur5.robot.flange_orientation()[:, 2]           # from PyBullet
        assert tool_axis[2] < -0.9999                              # the meat hangs straight down
        np.testing.assert_allclose(ur5.robot.hanging_point(ur5.robot.joint_positions()), ur5.tcp, atol=1e-9)


def test_the_envs_load_without_importing_the_package_first_and_state_their_length():
    import subprocess
    import sys

    code = ("import gymnasium as gym\n"
            "env = gym.make('irl_course:irl_course/MeatHook-v0', viapoints=4)\n"
            "print(env.spec.max_episode_steps, env.observation_space.shape)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-500:]
    assert out.stdout.split()[:1] == ["75"]
    register_envs()
    assert gym.spec("irl_course/TCPReach-v0").max_episode_steps == 100
