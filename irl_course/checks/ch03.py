"""Checks for exercises/03_deep_q_learning.ipynb.

The networks in these checks are single linear layers with hand-picked weights, so every Q-value and
every target below is worked out by hand in the comments. The one statistical check (Exercise 3.4)
draws 40,000 uniform numbers from a generator with a fixed seed; its tolerance is about eight binomial
standard deviations, so a correct answer fails with a probability far below one in a million.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import numbers
import sys

import numpy as np
import torch
from torch import nn

from irl_course.checks import call, check_learns, exercise, expect_array, fail, passed


def linear_net(weight, bias=None) -> nn.Linear:
    """A linear layer ``Q(s, .) = W s + b`` with the given weights; its parameters require gradients,
    like a real Q-network's."""
    weight = torch.tensor(weight, dtype=torch.float32)
    layer = nn.Linear(weight.shape[1], weight.shape[0])
    with torch.no_grad():
        layer.weight.copy_(weight)
        layer.bias.copy_(torch.zeros(weight.shape[0]) if bias is None else torch.tensor(bias, dtype=torch.float32))
    return layer


def _expect_target_tensor(ex: str, what: str, got, expected: np.ndarray) -> np.ndarray:
    """The target must be a float tensor of the batch's shape that carries no gradient."""
    if not isinstance(got, torch.Tensor):
        fail(ex, f"{what} should be a torch.Tensor of shape {tuple(expected.shape)}, but it is {type(got).__name__}")
    if tuple(got.shape) != expected.shape:
        fail(ex, f"{what} should have shape {tuple(expected.shape)} (one target per transition), "
                 f"but it has shape {tuple(got.shape)}")
    if not got.is_floating_point():
        fail(ex, f"{what} should be a float tensor, but its dtype is {got.dtype}")
    if got.requires_grad:
        fail(ex, f"{what} still requires a gradient, so the loss would also push the target towards Q(s, a). The "
                 "target is a label: compute it inside `with torch.no_grad():` (or call .detach()).")
    return got.numpy().astype(float)


# Four transitions shared by Exercises 3.1 and 3.2.
REWARDS = [1.0, -1.0, 0.5, 2.0]
NEXT_OBS = [[1.0, 2.0], [3.0, -1.0], [0.0, 0.0], [2.0, 2.0]]
TERMINATED = [False, True, False, False]
TRUNCATED = [False, False, True, True]      # cut off by a time limit: the next state still has a value


def _batch():
    return (torch.tensor(REWARDS), torch.tensor(NEXT_OBS), torch.tensor(TERMINATED), torch.tensor(TRUNCATED))


# -- Exercise 3.1 -------------------------------------------------------------------------------
@exercise("Exercise 3.1 (TD target)")
def td_target(fn) -> None:
    """Exercise 3.1: ``fn(target_net, rewards, next_obs, terminated, truncated, gamma)`` returns the DQN
    target ``r + gamma * max_a' Q(s', a' | theta')``, without the bootstrap where ``terminated`` (Eq. 3.2)."""
    ex = "Exercise 3.1 (TD target)"
    # W = [[1, 0], [0, 1], [1, 1]]: Q(s', .) = (x, y, x + y) for s' = (x, y)
    #   s' = (1, 2) -> (1, 2, 3), max 3;   (3, -1) -> (3, -1, 2), max 3
    #   s' = (0, 0) -> (0, 0, 0), max 0;   (2, 2)  -> (2, 2, 4),  max 4
    net = linear_net([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    cases = [
        # (gamma, targets worked out by hand)
        # 1 + 0.9 * 3 = 3.7;  terminal: -1;  0.5 + 0.9 * 0 = 0.5;  truncated, still 2 + 0.9 * 4 = 5.6
        (0.9, [3.7, -1.0, 0.5, 5.6]),
        # gamma = 0.5: 1 + 1.5 = 2.5;  -1;  0.5;  2 + 2 = 4
        (0.5, [2.5, -1.0, 0.5, 4.0]),
        # gamma = 0: the rewards alone
        (0.0, REWARDS),
    ]
    for gamma, answer in cases:
        rewards, next_obs, terminated, truncated = _batch()
        got = call(ex, fn, net, rewards, next_obs, terminated, truncated, gamma)
        what = f"td_target(..., gamma={gamma})"
        expected = np.array(answer)
        values = _expect_target_tensor(ex, what, got, expected)
        if gamma > 0:
            _diagnose_masks(ex, what, values, expected, rewards.numpy(), gamma * np.array([3.0, 3.0, 0.0, 4.0]))
            _diagnose_backup(ex, what, values, expected, rewards.numpy(), gamma)
        expect_array(ex, what, values, expected, atol=1e-5)
    passed(ex, len(cases))


def _diagnose_backup(ex, what, values, expected, rewards, gamma) -> None:
    """Name a mean over actions in place of the max, and a forgotten gamma."""
    if np.allclose(values, expected, atol=1e-5):
        return
    not_term = ~np.array(TERMINATED)
    means = np.array([2.0, 4.0 / 3.0, 0.0, 8.0 / 3.0])      # mean_a' Q(s', a') of the four next states
    if np.allclose(values, rewards + gamma * means * not_term, atol=1e-5):
        fail(ex, f"{what}: got {values.round(4).tolist()}, which bootstraps from the *mean* of Q(s', .) over the "
                 "actions. DQN's target takes the best next action: max over a' (`.max(dim=1).values`).")
    if gamma != 1.0 and np.allclose(values, rewards + np.array([3.0, 3.0, 0.0, 4.0]) * not_term, atol=1e-5):
        fail(ex, f"{what}: got {values.round(4).tolist()}: gamma is forgotten. The bootstrap is discounted, "
                 "r + gamma * max_a' Q(s', a').")


def _diagnose_masks(ex, what, values, expected, rewards, bootstrap) -> None:
    """Name the two classic masking mistakes when the learner's numbers are exactly theirs."""
    if np.allclose(values, expected, atol=1e-5):
        return
    term, trunc = np.array(TERMINATED), np.array(TRUNCATED)
    if np.allclose(values, rewards + bootstrap, atol=1e-5):
        fail(ex, f"{what}: got {values.round(4).tolist()}, which bootstraps after the terminal transition "
                 f"(index 1). There is no next state after termination: mask the bootstrap with (1 - terminated).")
    if np.allclose(values, rewards + bootstrap * ~(term | trunc), atol=1e-5):
        fail(ex, f"{what}: got {values.round(4).tolist()}, which stops bootstrapping where `truncated` is True "
                 "(index 3). A time limit is not a terminal state: the next state still has a value, so only "
                 "`terminated` masks the bootstrap.")
    if np.allclose(values, rewards + bootstrap * ~trunc, atol=1e-5):
        fail(ex, f"{what}: got {values.round(4).tolist()}: the mask uses `truncated` where it should use `terminated`.")


# -- Exercise 3.2 -------------------------------------------------------------------------------
@exercise("Exercise 3.2 (Double DQN target)")
def double_dqn_target(fn) -> None:
    """Exercise 3.2: ``fn(online_net, target_net, rewards, next_obs, terminated, gamma)`` returns the
    Double DQN target: the online net picks ``a* = argmax_a' Q(s', a' | theta)``, the target net values
    it, ``r + gamma * Q(s', a* | theta')``, with no bootstrap where ``terminated`` (Eq. 3.4)."""
    ex = "Exercise 3.2 (Double DQN target)"
    # online W = [[1, 0], [0, 1], [1, 1]]: Q(s', .) = (x, y, x + y)
    #   (1, 2) -> (1, 2, 3): a* = 2;   (3, -1) -> (3, -1, 2): a* = 0
    #   (0, 0) -> (0, 0, 0): a* = 0 (first maximum);   (2, 2) -> (2, 2, 4): a* = 2
    online = linear_net([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    # target W = [[2, 0], [0, 3], [-1, 0]], b = (0, 0, 1): Q'(s', .) = (2x, 3y, 1 - x)
    #   (1, 2) -> (2, 6, 0): Q'(a* = 2) = 0, while max Q' = 6
    #   (3, -1) -> (6, -3, -2): Q'(a* = 0) = 6 (terminal anyway)
    #   (0, 0) -> (0, 0, 1): Q'(a* = 0) = 0, while max Q' = 1
    #   (2, 2) -> (4, 6, -1): Q'(a* = 2) = -1, while max Q' = 6
    target = linear_net([[2.0, 0.0], [0.0, 3.0], [-1.0, 0.0]], bias=[0.0, 0.0, 1.0])
    chosen = np.array([0.0, 6.0, 0.0, -1.0])       # Q'(s', a*)
    plain = np.array([6.0, 6.0, 1.0, 6.0])         # max Q'(s', .): plain DQN (Eq. 3.3)
    online_own = np.array([3.0, 3.0, 0.0, 4.0])    # max Q(s', .): no target network at all
    not_term = ~np.array(TERMINATED)
    cases = [
        # 0.9: 1 + 0 = 1;  terminal: -1;  0.5 + 0 = 0.5;  2 + 0.9 * (-1) = 1.1
        (0.9, [1.0, -1.0, 0.5, 1.1]),
        # 0.5: 1;  -1;  0.5;  2 - 0.5 = 1.5
        (0.5, [1.0, -1.0, 0.5, 1.5]),
    ]
    for gamma, answer in cases:
        rewards, next_obs, terminated, _ = _batch()
        got = call(ex, fn, online, target, rewards, next_obs, terminated, gamma)
        what = f"double_dqn_target(..., gamma={gamma})"
        expected = np.array(answer)
        values = _expect_target_tensor(ex, what, got, expected)
        r = rewards.numpy()
        if not np.allclose(values, expected, atol=1e-5):
            if np.allclose(values, r + gamma * plain * not_term, atol=1e-5):
                fail(ex, f"{what}: got {values.round(4).tolist()}, the plain DQN target max_a' Q(s', a' | theta') "
                         "(Eq. 3.3). Double DQN picks a* with the *online* network and evaluates it with the target.")
            if np.allclose(values, r + gamma * online_own * not_term, atol=1e-5):
                fail(ex, f"{what}: got {values.round(4).tolist()}: both the choice of a* and its value came from the "
                         "online network. Take the value Q(s', a*) from target_net.")
            if np.allclose(values, r + gamma * chosen, atol=1e-5):
                fail(ex, f"{what}: got {values.round(4).tolist()}, which bootstraps after the terminal transition "
                         "(index 1): mask the bootstrap with (1 - terminated).")
        expect_array(ex, what, values, expected, atol=1e-5)
    passed(ex, len(cases))


# -- Exercise 3.3 -------------------------------------------------------------------------------
def tree_of(priorities) -> np.ndarray:
    """The sum tree over ``priorities`` (a power-of-two count), built by summing children bottom-up:
    node i has children 2i + 1 and 2i + 2; the leaves are the last ``len(priorities)`` entries."""
    n = len(priorities)
    tree = np.zeros(2 * n - 1)
    tree[n - 1:] = priorities
    for i in range(n - 2, -1, -1):
        tree[i] = tree[2 * i + 1] + tree[2 * i + 2]
    return tree


@exercise("Exercise 3.3 (sum-tree update)")
def sum_tree_update(fn) -> None:
    """Exercise 3.3: ``fn(tree, n_leaves, index, priority)`` sets slot ``index``'s priority to
    ``priority`` in place and repairs every sum above it."""
    ex = "Exercise 3.3 (sum-tree update)"
    cases = [
        # (leaves, index, priority, tree afterwards worked out by hand)
        # [1, 2, 3, 4] -> [1, 5, 3, 4]: inner nodes 1 + 5 = 6, 3 + 4 = 7, root 13
        ([1.0, 2.0, 3.0, 4.0], 1, 5.0, [13.0, 6.0, 7.0, 1.0, 5.0, 3.0, 4.0]),
        # slot 3 to 0: 3 + 0 = 3, root 3 + 3 = 6
        ([1.0, 2.0, 3.0, 4.0], 3, 0.0, [6.0, 3.0, 3.0, 1.0, 2.0, 3.0, 0.0]),
        # slot 0 from 4 to 1 (a decrease): 1 + 4 = 5, root 5 + 4 = 9
        ([4.0, 4.0, 2.0, 2.0], 0, 1.0, [9.0, 5.0, 4.0, 1.0, 4.0, 2.0, 2.0]),
        # eight leaves (inner nodes 3..6 = 2, 1, 1, 0; 1, 2 = 3, 1; root 4), slot 6 = leaf 13 from 0 to 2.5:
        # node 6 = 2.5 + 0, node 2 = 1 + 2.5 = 3.5, root 3 + 3.5 = 6.5
        ([1.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0], 6, 2.5,
         [6.5, 3.0, 3.5, 2.0, 1.0, 1.0, 2.5, 1.0, 1.0, 1.0, 0.0, 1.0, 0.0, 2.5, 0.0]),
        # the same value again: nothing changes
        ([1.0, 2.0, 3.0, 4.0], 2, 3.0, [10.0, 3.0, 7.0, 1.0, 2.0, 3.0, 4.0]),
    ]
    for leaves, index, priority, answer in cases:
        tree = tree_of(leaves)
        n = len(leaves)
        what = f"the tree after sum_tree_update(tree_of({leaves}), n_leaves={n}, index={index}, priority={priority})"
        call(ex, fn, tree, n, index, priority)
        expected = np.array(answer)
        if not isinstance(tree, np.ndarray) or tree.shape != expected.shape:
            fail(ex, f"the tree must stay the array it was, of shape {expected.shape}")
        if np.allclose(tree, tree_of(leaves)) and not np.allclose(expected, tree_of(leaves)):
            fail(ex, f"{what}: the tree did not change. Update the array you were given in place.")
        leaf = n - 1 + index
        if not np.isclose(tree[leaf], priority):
            old = tree_of(leaves)[leaf]
            if np.isclose(tree[leaf], old + priority):
                fail(ex, f"{what}: the leaf holds {tree[leaf]:g} = old priority + new one. Set it, do not add to it.")
            fail(ex, f"{what}: slot {index} is leaf {leaf} = n_leaves - 1 + index, which should hold {priority:g} "
                     f"but holds {tree[leaf]:g}")
        stale = tree_of(leaves)
        stale[leaf] = priority
        if np.allclose(tree, stale) and not np.allclose(stale, expected):
            fail(ex, f"{what}: only the leaf changed; every node on its path to the root must become the sum of its "
                     "two children again (node i's parent is (i - 1) // 2).")
        expect_array(ex, what, tree, expected)
    passed(ex, len(cases))


# -- Exercise 3.4 -------------------------------------------------------------------------------
@exercise("Exercise 3.4 (sum-tree sampling)")
def sum_tree_find(fn) -> None:
    """Exercise 3.4: ``fn(tree, n_leaves, u)`` returns the slot whose cumulative-priority interval
    holds ``u`` (0 <= u < total): walk down, going right (and subtracting the left sum) when
    ``u >= left sum``."""
    ex = "Exercise 3.4 (sum-tree sampling)"
    cases = [
        # (leaves, u, slot worked out by hand)
        # [1, 2, 3, 4]: slot intervals [0, 1) [1, 3) [3, 6) [6, 10)
        ([1.0, 2.0, 3.0, 4.0], 0.0, 0), ([1.0, 2.0, 3.0, 4.0], 0.5, 0), ([1.0, 2.0, 3.0, 4.0], 1.0, 1),
        ([1.0, 2.0, 3.0, 4.0], 2.99, 1), ([1.0, 2.0, 3.0, 4.0], 3.0, 2), ([1.0, 2.0, 3.0, 4.0], 5.5, 2),
        ([1.0, 2.0, 3.0, 4.0], 6.0, 3), ([1.0, 2.0, 3.0, 4.0], 9.9, 3),
        # [2, 0, 3, 5]: [0, 2) [2, 2) is empty [2, 5) [5, 10): slot 1 can never be drawn
        ([2.0, 0.0, 3.0, 5.0], 2.0, 2), ([2.0, 0.0, 3.0, 5.0], 1.999, 0), ([2.0, 0.0, 3.0, 5.0], 4.0, 2),
        # eight leaves: cumulative 1, 1, 4, 4, 6, 6, 6, 7 -> u = 5.5 lies in [4, 6), slot 4; u = 6.5 in [6, 7), slot 7
        ([1.0, 0.0, 3.0, 0.0, 2.0, 0.0, 0.0, 1.0], 5.5, 4), ([1.0, 0.0, 3.0, 0.0, 2.0, 0.0, 0.0, 1.0], 6.5, 7),
        ([1.0, 0.0, 3.0, 0.0, 2.0, 0.0, 0.0, 1.0], 3.9, 2),
    ]
    for leaves, u, answer in cases:
        tree = tree_of(leaves)
        got = call(ex, fn, tree.copy(), len(leaves), u)
        what = f"sum_tree_find(tree_of({leaves}), n_leaves={len(leaves)}, u={u})"
        if isinstance(got, (bool, np.bool_)) or not isinstance(got, numbers.Integral):
            fail(ex, f"{what} should be an int (a slot index), but it is {type(got).__name__} {got!r}")
        if int(got) == answer + len(leaves) - 1:
            fail(ex, f"{what}: got {int(got)}, the index of the leaf in the tree array. Return the slot: "
                     "leaf index - (n_leaves - 1).")
        if int(got) != answer:
            fail(ex, f"{what}: expected slot {answer}, got {int(got)}. Going right, subtract the left child's sum from "
                     "u; go right when u >= that sum (u equal to it belongs to the right).")
    # Sampling: u uniform in [0, total) must draw each slot with probability priority / total.
    leaves = np.array([1.0, 2.0, 0.0, 5.0, 4.0, 0.0, 3.0, 1.0])
    tree, rng = tree_of(leaves), np.random.default_rng(3)
    draws = np.array([int(call(ex, fn, tree, 8, float(u))) for u in rng.random(40_000) * tree[0]])
    freq = np.bincount(draws, minlength=8)[:8] / draws.size
    if np.any((freq > 0) & (leaves == 0)):
        fail(ex, f"slots with priority 0 were drawn: frequencies {freq.round(3).tolist()} for priorities "
                 f"{leaves.tolist()}")
    if not np.allclose(freq, leaves / leaves.sum(), atol=0.02):
        fail(ex, f"drawing with u uniform in [0, total) gave frequencies {freq.round(3).tolist()}, "
                 f"expected priority / total = {(leaves / leaves.sum()).round(3).tolist()}")
    passed(ex, len(cases) + 1)


# -- "assemble the agent" exercises: which library functions did the learner's loop call? ----------------
@contextlib.contextmanager
def watching(ex: str, fn, *, refuse=(), count=()):
    """While the block runs, swap library functions for stand-ins wherever they are bound: in every loaded
    ``irl_course`` module and in the namespace the learner's ``fn`` was defined in (a notebook's globals).

    ``refuse`` and ``count`` are ``(module, name)`` pairs. A refused function fails the check when called (an
    assemble exercise asks for a loop the library's trainer does not write for you); a counted one runs as before
    and records the arguments of each call in the yielded dict, ``calls[name]``. Everything is put back after."""
    calls = {name: [] for _, name in count}
    stand_ins = {}                                   # id(original) -> (original, stand-in)

    def refusal(label):
        def refused(*args, **kwargs):
            fail(ex, f"{getattr(fn, '__name__', 'your function')} called the library's {label}(); this exercise asks "
                     "you to write that part of the loop yourself, from the pieces it lists")
        return refused

    def counter(original, name):
        @functools.wraps(original)
        def counted(*args, **kwargs):
            calls[name].append((args, kwargs))
            return original(*args, **kwargs)
        return counted

    for module, name in refuse:
        original = getattr(importlib.import_module(module), name)
        stand_ins[id(original)] = (original, refusal(name))
    for module, name in count:
        original = getattr(importlib.import_module(module), name)
        stand_ins[id(original)] = (original, counter(original, name))
    namespaces = [vars(m) for key, m in list(sys.modules.items()) if key.split(".")[0] == "irl_course" and m]
    namespaces.append(getattr(fn, "__globals__", {}))
    swapped = []
    for namespace in namespaces:
        for key, value in list(namespace.items()):
            entry = stand_ins.get(id(value))
            if entry is not None and entry[0] is value:
                namespace[key] = entry[1]
                swapped.append((namespace, key, value))
    try:
        yield calls
    finally:
        for namespace, key, value in swapped:
            namespace[key] = value


# -- Exercise 3.5 -------------------------------------------------------------------------------
# Measured with the notebook's solution (double DQN, Polyak tau = 0.01, 5,000 steps, OMP_NUM_THREADS=1): see
# tests/test_checks_ch03.py for the seeds it is held to. The final policy of a short DQN run swings from seed to
# seed and CPU to CPU, so the bar sits at 75 (three times random play) and two of four seeds must clear it. The
# planted bugs of the tests (target and online network swapped in polyak_update; the terminal mask inverted) end
# far below the bar.
DQN_STEPS = 5000          # environment steps per training run
DQN_THRESHOLD = 75.0      # greedy mean return over 5 episodes (random play: about 22; the maximum: 500)
EX35 = "Exercise 3.5 (assemble double DQN with Polyak averaging)"


def _expect_double_polyak(calls: dict, total_steps: int) -> None:
    """The loop's own target: double_dqn_next_values and a Polyak-averaged target network, at (nearly) every
    gradient step; a hard copy now and then, even by polyak_update(tau=1), is the chapter's loop, not this one."""
    polyak, double = calls["polyak_update"], calls["double_dqn_next_values"]
    if len(polyak) < total_steps // 10:
        fail(EX35, f"polyak_update ran {len(polyak)} times in {total_steps} env steps; Polyak averaging moves the "
                   "target network a little after every gradient step: polyak_update(q_target, q, tau=0.01)")
    taus = [kwargs["tau"] if "tau" in kwargs else args[2] for args, kwargs in polyak]
    if max(taus) > 0.1:
        fail(EX35, f"polyak_update was called with tau = {max(taus):g}: that is (close to) a hard copy; Polyak "
                   "averaging takes a small step, tau = 0.01")
    if len(double) < total_steps // 10:
        fail(EX35, f"double_dqn_next_values ran {len(double)} times in {total_steps} env steps; the double DQN target "
                   "needs it at every gradient step: the online network picks a', the target network values it")


@exercise(EX35)
def train_dqn(fn, *, seeds=(0, 1, 2, 3)) -> None:
    """Exercise 3.5: ``fn(env, total_steps, seed)`` trains double DQN with a Polyak-averaged target network on
    ``env`` (CartPole-v1) for ``total_steps`` env steps and returns the online Q-network. The library's ``dqn()`` and
    ``dqn_loss()`` are refused; ``polyak_update`` (small tau) and ``double_dqn_next_values`` must run at (nearly)
    every gradient step; the greedy policy must average >= 75 over 5 episodes in 2 of the 4 seeds (training stops
    once two have passed)."""
    refuse = [("irl_course.deep.dqn", "dqn"), ("irl_course.deep.dqn", "dqn_loss")]
    count = [("irl_course.deep.nets", "polyak_update"), ("irl_course.deep.q_networks", "double_dqn_next_values")]
    with watching(EX35, fn, refuse=refuse, count=count) as calls:
        @functools.wraps(fn)
        def watched(env, total_steps, seed):
            for record in calls.values():
                record.clear()
            agent = fn(env, total_steps, seed)
            if 0 < env.steps <= total_steps and callable(agent):   # the rest is check_learns's to report
                _expect_double_polyak(calls, total_steps)
            return agent

        means = check_learns(
            EX35, watched, env_id="CartPole-v1", total_steps=DQN_STEPS, seeds=tuple(seeds), k=2,
            threshold=DQN_THRESHOLD, random_level=22,
            hints="The usual causes: the terminal mask is inverted (the bootstrap must be cut where `terminated` is "
                  "True, and td_targets does that when given `terminated` itself); polyak_update's arguments are "
                  "swapped (the first one is the network that moves: polyak_update(q_target, q, tau)), so the "
                  "online network is dragged back to the target's initial weights.")
    passed(EX35, len(means))
