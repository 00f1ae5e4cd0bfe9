"""The chapter 03 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import pytest
import torch

from irl_course.checks import ExerciseCheckFailed, ch03
from irl_course.deep.nets import polyak_update
from irl_course.deep.prioritized_replay import SumTree
from irl_course.deep.q_networks import double_dqn_next_values


# -- correct answers --------------------------------------------------------------------------
def good_td_target(target_net, rewards, next_obs, terminated, truncated, gamma):
    with torch.no_grad():
        next_q = target_net(next_obs).max(dim=1).values
    return rewards + gamma * (~terminated).float() * next_q


def good_double(online_net, target_net, rewards, next_obs, terminated, gamma):
    with torch.no_grad():
        best = online_net(next_obs).argmax(dim=1, keepdim=True)
        next_q = target_net(next_obs).gather(1, best).squeeze(1)
    return rewards + gamma * (1 - terminated.float()) * next_q


def good_update(tree, n_leaves, index, priority):
    i = n_leaves - 1 + index
    tree[i] = priority
    while i > 0:
        i = (i - 1) // 2
        tree[i] = tree[2 * i + 1] + tree[2 * i + 2]


def good_find(tree, n_leaves, u):
    i = 0
    while i < n_leaves - 1:
        left = 2 * i + 1
        if u >= tree[left]:
            u -= tree[left]
            i = left + 1
        else:
            i = left
    return i - (n_leaves - 1)


def stub(*args, **kwargs):
    raise NotImplementedError


CHECKS = [ch03.td_target, ch03.double_dqn_target, ch03.sum_tree_update, ch03.sum_tree_find]


def test_correct_answers_pass(capsys):
    ch03.td_target(good_td_target)
    ch03.double_dqn_target(good_double)
    ch03.sum_tree_update(good_update)
    ch03.sum_tree_find(good_find)
    assert capsys.readouterr().out.count("\u2714") == 4


def test_library_functions_pass(capsys):
    """The library's td_targets / double_dqn_next_values and SumTree agree with the hand-solved cases."""
    from irl_course.deep.q_networks import double_dqn_next_values, td_targets

    def lib_td(net, r, s2, term, trunc, gamma):
        with torch.no_grad():
            return td_targets(r, term, torch.full_like(r, gamma), net(s2).max(1).values)

    def lib_double(online, target, r, s2, term, gamma):
        with torch.no_grad():
            return td_targets(r, term, torch.full_like(r, gamma), double_dqn_next_values(online(s2), target(s2)))

    def lib_find(tree, n_leaves, u):
        st = SumTree(n_leaves)
        st.tree[:] = tree
        return int(st.find([u])[0])

    def lib_update(tree, n_leaves, index, priority):
        st = SumTree(n_leaves)
        st.tree[:] = tree
        st.update([index], [priority])
        tree[:] = st.tree

    ch03.td_target(lib_td)
    ch03.double_dqn_target(lib_double)
    ch03.sum_tree_find(lib_find)
    ch03.sum_tree_update(lib_update)
    assert capsys.readouterr().out.count("\u2714") == 4


@pytest.mark.parametrize("check", CHECKS)
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs: 3.1 TD target --------------------------------------------------------------
def bug_undetached(net, r, s2, term, trunc, gamma):
    return r + gamma * (~term).float() * net(s2).max(dim=1).values


def bug_ignores_terminated(net, r, s2, term, trunc, gamma):
    with torch.no_grad():
        return r + gamma * net(s2).max(dim=1).values


def bug_masks_truncated(net, r, s2, term, trunc, gamma):
    with torch.no_grad():
        return r + gamma * (~(term | trunc)).float() * net(s2).max(dim=1).values


def bug_uses_truncated(net, r, s2, term, trunc, gamma):
    with torch.no_grad():
        return r + gamma * (~trunc).float() * net(s2).max(dim=1).values


def bug_mean_not_max(net, r, s2, term, trunc, gamma):
    with torch.no_grad():
        return r + gamma * (~term).float() * net(s2).mean(dim=1)


def bug_keepdim(net, r, s2, term, trunc, gamma):
    with torch.no_grad():
        return (r + gamma * (~term).float() * net(s2).max(dim=1).values).unsqueeze(1)


def bug_numpy(net, r, s2, term, trunc, gamma):
    return good_td_target(net, r, s2, term, trunc, gamma).numpy()


@pytest.mark.parametrize("bug, message", [
    (bug_undetached, "requires a gradient"),
    (bug_ignores_terminated, "bootstraps after the terminal"),
    (bug_masks_truncated, "time limit is not a terminal state"),
    (bug_uses_truncated, "uses `truncated` where it should use `terminated`"),
    (bug_mean_not_max, r"the \*mean\*"),
    (bug_keepdim, "shape"),
    (bug_numpy, "torch.Tensor"),
])
def test_td_target_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch03.td_target(bug)


# -- planted bugs: 3.2 Double DQN target --------------------------------------------------------
def bug_plain_dqn(online, target, r, s2, term, gamma):
    with torch.no_grad():
        return r + gamma * (~term).float() * target(s2).max(1).values


def bug_online_values(online, target, r, s2, term, gamma):
    with torch.no_grad():
        return r + gamma * (~term).float() * online(s2).max(1).values


def bug_double_no_mask(online, target, r, s2, term, gamma):
    with torch.no_grad():
        return r + gamma * target(s2).gather(1, online(s2).argmax(1, keepdim=True)).squeeze(1)


def bug_double_undetached(online, target, r, s2, term, gamma):
    return r + gamma * (~term).float() * target(s2).gather(1, online(s2).argmax(1, keepdim=True)).squeeze(1)


def bug_swapped(online, target, r, s2, term, gamma):       # target picks, online values
    with torch.no_grad():
        return r + gamma * (~term).float() * online(s2).gather(1, target(s2).argmax(1, keepdim=True)).squeeze(1)


@pytest.mark.parametrize("bug, message", [
    (bug_plain_dqn, "plain DQN target"),
    (bug_online_values, "came from the online network"),
    (bug_double_no_mask, "bootstraps after the terminal"),
    (bug_double_undetached, "requires a gradient"),
    (bug_swapped, "expected"),
])
def test_double_dqn_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch03.double_dqn_target(bug)


# -- planted bugs: 3.3 sum-tree update ----------------------------------------------------------
def bug_leaf_only(tree, n, index, priority):
    tree[n - 1 + index] = priority


def bug_adds(tree, n, index, priority):
    i = n - 1 + index
    tree[i] += priority
    while i > 0:
        i = (i - 1) // 2
        tree[i] = tree[2 * i + 1] + tree[2 * i + 2]


def bug_off_by_one_leaf(tree, n, index, priority):      # leaf n + index instead of n - 1 + index
    good_update(tree, n + 1, index, priority)


def bug_new_array(tree, n, index, priority):
    tree = tree.copy()
    good_update(tree, n, index, priority)
    return tree


def bug_parent_only(tree, n, index, priority):             # fixes the parent but not the root
    i = n - 1 + index
    tree[i] = priority
    p = (i - 1) // 2
    tree[p] = tree[2 * p + 1] + tree[2 * p + 2]


@pytest.mark.parametrize("bug, message", [
    (bug_leaf_only, "only the leaf changed"),
    (bug_adds, "do not add to it"),
    (bug_off_by_one_leaf, "slot 1 is leaf 4"),
    (bug_new_array, "did not change"),
    (bug_parent_only, "expected"),
])
def test_sum_tree_update_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch03.sum_tree_update(bug)


# -- planted bugs: 3.4 sum-tree sampling --------------------------------------------------------
def bug_strict(tree, n, u):                                 # u equal to the left sum goes left
    i = 0
    while i < n - 1:
        left = 2 * i + 1
        if u > tree[left]:
            u -= tree[left]
            i = left + 1
        else:
            i = left
    return i - (n - 1)


def bug_no_subtract(tree, n, u):
    i = 0
    while i < n - 1:
        left = 2 * i + 1
        i = left + 1 if u >= tree[left] else left
    return i - (n - 1)


def bug_leaf_index(tree, n, u):
    return good_find(tree, n, u) + n - 1


def bug_float(tree, n, u):
    return float(good_find(tree, n, u))


@pytest.mark.parametrize("bug, message", [
    (bug_strict, "u equal to it belongs to the right"),
    (bug_no_subtract, "subtract the left child's sum"),
    (bug_leaf_index, "index of the leaf"),
    (bug_float, "should be an int"),
])
def test_sum_tree_find_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch03.sum_tree_find(bug)


# -- Exercise 3.5: assemble double DQN with Polyak averaging ---------------------------------------
EX35 = r"^Exercise 3\.5 \(assemble double DQN with Polyak averaging\): "


def _untrained(env, total_steps, seed):
    """Steps the env within budget with random actions and returns a network that never learned."""
    from irl_course.deep.q_networks import QNetwork

    torch.manual_seed(seed)
    env.reset(seed=seed)
    for _ in range(total_steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return QNetwork(4, 2, hidden=(64, 64))


def _over_budget(env, total_steps, seed):
    env.reset(seed=seed)
    for _ in range(total_steps + 50):
        _, _, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            env.reset()
    return _untrained(env, 0, seed)


def _random_loop(*, target_every=1, tau=0.01, double=True):
    """A loop that steps the env with random actions and calls the target-network pieces as a learner's loop
    would, without learning: it shows what the check sees of the variant, in a second. (The two pieces are this
    module's globals, as a notebook's imports are the learner's.)"""
    import copy

    from irl_course.deep.q_networks import QNetwork

    def loop(env, total_steps, seed):
        torch.manual_seed(seed)
        q = QNetwork(4, 2, hidden=(8,))
        q_target, probe = copy.deepcopy(q), torch.zeros(1, 4)
        env.reset(seed=seed)
        for t in range(total_steps):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
            with torch.no_grad():
                next_values = double_dqn_next_values(q(probe), q_target(probe)) if double \
                    else q_target(probe).max(dim=1).values
            if t % target_every == 0:
                polyak_update(q_target, q, tau)
        return q, next_values

    return lambda env, total_steps, seed: loop(env, total_steps, seed)[0]


def _library_trainer(env, total_steps, seed):
    from irl_course.deep.dqn import dqn

    return dqn(env, total_steps=total_steps, seed=seed, double=True).q_network


def _library_loss(env, total_steps, seed):
    import importlib

    dqn_module = importlib.import_module("irl_course.deep.dqn")   # the package's `dqn` is the trainer function
    q = _untrained(env, total_steps, seed)
    batch = torch.zeros(2, 4)
    dqn_module.dqn_loss(q, q, batch, torch.zeros(2, dtype=torch.long), torch.zeros(2), batch,
                                 torch.zeros(2, dtype=torch.bool), torch.ones(2), double=True)
    return q


@pytest.mark.parametrize("bug, message", [
    (stub, "not implemented yet"),
    (lambda env, total_steps, seed: None, "never stepped"),
    (_over_budget, "the budget is total_steps"),
    (lambda env, total_steps, seed: (env.reset(), env.step(0), None)[-1], "return the trained network"),
    (_library_trainer, r"called the library's dqn\(\)"),
    (_library_loss, r"called the library's dqn_loss\(\)"),
    (_untrained, "polyak_update ran 0 times"),
    (_random_loop(target_every=200, tau=1.0), "polyak_update ran 25 times"),          # the chapter's hard copy
    (_random_loop(tau=1.0), "tau = 1: that is .*a hard copy"),
    (_random_loop(double=False), "double_dqn_next_values ran 0 times"),              # plain DQN's target
    (_random_loop(), "did not learn"),                                               # the variant, but no learning
], ids=["stub", "never stepped", "over budget", "returns None", "calls dqn()", "calls dqn_loss()",
        "no Polyak averaging", "hard copy every 200 steps", "tau = 1", "no double DQN", "does not learn"])
def test_train_dqn_rejects_the_stub_and_broken_loops(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=EX35 + ".*" + message):
        ch03.train_dqn(bug)


def test_train_dqn_puts_the_library_back():
    """The check swaps the refused and counted library functions only while the learner's loop runs."""
    import importlib

    dqn_module, nets = importlib.import_module("irl_course.deep.dqn"), importlib.import_module("irl_course.deep.nets")
    originals = dqn_module.dqn, dqn_module.dqn_loss, nets.polyak_update, polyak_update
    with pytest.raises(ExerciseCheckFailed):
        ch03.train_dqn(_library_trainer)
    assert (dqn_module.dqn, dqn_module.dqn_loss, nets.polyak_update, polyak_update) == originals


@pytest.mark.learning
@pytest.mark.parametrize("old, new", [
    ("td_targets(r, d,", "td_targets(r, ~d,"),                                  # bootstrap only at the terminal
    ("polyak_update(q_target, q, tau)", "polyak_update(q, q_target, tau)"),    # the online net follows the target
], ids=["terminal mask inverted", "polyak_update arguments swapped"])
# Measured on seeds 0-2 (OMP_NUM_THREADS=1): the inverted mask 27, 10, 11; the swapped arguments 15, 11, 63;
# the solution 319, 89, 178, 180, 169, 139, 213, 169 on seeds 0-7.
def test_train_dqn_rejects_a_planted_bug(old, new):
    """One planted bug in the solution loop, one training run (seeds (0, 1): the first failure decides)."""
    from assembled_agents import solution_function
    from portable import seeds

    buggy = solution_function("03_deep_q_learning.ipynb", "train_dqn", replace=(old, new))
    with pytest.raises(ExerciseCheckFailed, match=EX35 + "the trained policy did not learn"):
        ch03.train_dqn(buggy, seeds=seeds(0, 1))


@pytest.mark.learning
def test_train_dqn_passes_the_notebook_solution(capsys):
    """The solution loop of exercises/solutions/03 passes the check (2 of 3 seeds reach the bar) on shifted seeds."""
    from assembled_agents import solution_function
    from portable import rerun_only, seeds

    rerun_only("exercise 3.5 (assemble double DQN), the solution")
    ch03.train_dqn(solution_function("03_deep_q_learning.ipynb", "train_dqn"), seeds=seeds(0, 1, 2))
    assert "\u2714 Exercise 3.5" in capsys.readouterr().out
