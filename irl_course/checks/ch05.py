"""Checks for exercises/05_actor_critic.ipynb.

Hand-worked cases:

* critic target (Algorithm 3, line 9), gamma = 0.5, with target actor mu'(s) = s and target critic
  Q'(s, a) = s + a (so Q'(s', mu'(s')) = 2 s'): rewards [1, 1], next states [2, 4], the second one
  terminal, gives y = [1 + 0.5 * 4, 1] = [3, 1]. The online networks mu(s) = -s, Q(s, a) = 10 s + a
  would give [1 + 0.5 * 18, ...] instead, so a target computed with them is caught;
* Polyak, tau = 0.25: target 4, source 0 gives 3;
* tanh-Gaussian log-density at u = 0, mean 0, log_std 0: log N(0; 0, 1) - log(1 - tanh(0)^2) =
  -0.5 log(2 pi) - 0 = -0.918939; at u = 1 the correction is -log(1 - tanh(1)^2) = +0.867562;
* temperature loss, log alpha = log 2, log pi = [-1, -3] (mean -2), target entropy -1:
  -log 2 * (-2 + (-1)) = 3 log 2 = 2.079442.
"""

from __future__ import annotations

import math

import numpy as np

from irl_course.checks import call, expect_array, expect_scalar, fail, passed


def _nets(scale: float):
    """A pair of 'networks' (plain functions) on one-dimensional states and actions."""
    return (lambda s: scale * s), (lambda s, a: (1.0 if scale > 0 else 10.0) * s[:, 0] + a[:, 0])


def critic_target(fn) -> None:
    """Exercise 5.1: ``fn(rewards, next_obs, terminated, gamma, actor, critic, actor_targ, critic_targ)``
    returns y (N,) = r + gamma (1 - terminated) Q'(s', mu'(s'))."""
    ex = "Exercise 5.1 (critic target y_i)"
    actor, critic = _nets(-1.0)            # mu(s) = -s, Q(s, a) = 10 s + a: must NOT be used
    actor_t, critic_t = _nets(1.0)         # mu'(s) = s, Q'(s, a) = s + a
    r, s2 = np.array([1.0, 1.0]), np.array([[2.0], [4.0]])
    term = np.array([False, True])
    got = call(ex, fn, r.copy(), s2.copy(), term.copy(), 0.5, actor, critic, actor_t, critic_t)
    # with the online mu and/or Q the first target would be 1 + 0.5 * {18, 0, 22} instead of 1 + 0.5 * 4
    if isinstance(got, np.ndarray) and got.shape == (2,) and np.any(np.isclose(got[0], [10.0, 1.0, 12.0])):
        fail(ex, "y was computed with the online actor and critic; Algorithm 3, line 9 uses the *target* networks "
                 "mu' and Q'")
    if isinstance(got, np.ndarray) and got.shape == (2,) and np.allclose(got, [3.0, 5.0]):
        fail(ex, "the terminal transition (terminated=True) was bootstrapped; after a terminal state there is no "
                 "future reward, so y = r there")
    expect_array(ex, "y for the hand-worked case (gamma = 0.5, second transition terminal)", got,
                 np.array([3.0, 1.0]))
    rng = np.random.default_rng(5)
    n = 20
    r, s2 = rng.normal(size=n), rng.normal(size=(n, 1))
    term = rng.random(n) < 0.3
    expected = r + 0.9 * (~term) * 2 * s2[:, 0]
    got = call(ex, fn, r.copy(), s2.copy(), term.copy(), 0.9, actor, critic, actor_t, critic_t)
    expect_array(ex, "y for 20 random transitions (gamma = 0.9)", got, expected, atol=1e-10)
    passed(ex, 2)


def polyak_update(fn) -> None:
    """Exercise 5.2: ``fn(target_params, source_params, tau)`` returns the new target parameters
    (a list of arrays): (1 - tau) target + tau source, element by element."""
    ex = "Exercise 5.2 (Polyak update)"
    got = call(ex, fn, [np.array([4.0])], [np.array([0.0])], 0.25)
    if not isinstance(got, (list, tuple)) or len(got) != 1:
        fail(ex, f"return a list with one array per parameter; got {type(got).__name__}")
    if isinstance(got[0], np.ndarray) and np.allclose(got[0], [1.0]):
        fail(ex, "tau and 1 - tau are swapped: the target should move only a small step (tau) towards the source")
    expect_array(ex, "target 4, source 0, tau 0.25", got[0], np.array([3.0]))
    rng = np.random.default_rng(0)
    targets = [rng.normal(size=(3, 4)), rng.normal(size=4)]
    sources = [rng.normal(size=(3, 4)), rng.normal(size=4)]
    got = call(ex, fn, [t.copy() for t in targets], [s.copy() for s in sources], 0.005)
    if not isinstance(got, (list, tuple)) or len(got) != 2:
        fail(ex, "return one array per parameter, in the same order")
    for i, (g, t, s) in enumerate(zip(got, targets, sources)):
        expect_array(ex, f"parameter {i} (shape {t.shape}), tau = 0.005", g, 0.995 * t + 0.005 * s, atol=1e-12)
    got = call(ex, fn, [t.copy() for t in targets], [s.copy() for s in sources], 1.0)
    for i, (g, s) in enumerate(zip(got, sources)):
        expect_array(ex, f"parameter {i} with tau = 1 (a hard copy)", g, s, atol=1e-12)
    passed(ex, 3)


def _reference_log_prob(u, mean, log_std):
    log_n = -0.5 * ((u - mean) / np.exp(log_std)) ** 2 - log_std - 0.5 * np.log(2 * np.pi)
    return (log_n - np.log1p(-np.tanh(u) ** 2)).sum(-1)


def tanh_gaussian_log_prob(fn) -> None:
    """Exercise 5.3: ``fn(u, mean, log_std)`` (arrays (N, d)) returns log pi(tanh(u)) (N,), summed over d."""
    ex = "Exercise 5.3 (tanh-Gaussian log-probability)"
    zero = np.zeros((1, 1))
    got = call(ex, fn, zero.copy(), zero.copy(), zero.copy())
    expect_array(ex, "u = 0, mean = 0, log_std = 0 (the correction is 0 there)", got,
                 np.array([-0.5 * math.log(2 * math.pi)]))
    one = np.ones((1, 1))
    got = call(ex, fn, one.copy(), zero.copy(), zero.copy())
    plain = -0.5 - 0.5 * math.log(2 * math.pi)
    if isinstance(got, np.ndarray) and got.shape == (1,) and np.allclose(got, [plain]):
        fail(ex, "this is the Gaussian log-density of u without the tanh correction: subtract "
                 "sum_j log(1 - tanh(u_j)^2)")
    if isinstance(got, np.ndarray) and got.shape == (1,) and np.allclose(got, [plain + math.log(1 - math.tanh(1) ** 2)]):
        fail(ex, "the correction has the wrong sign: squashing shrinks volumes, so the density goes *up*; subtract "
                 "log(1 - tanh(u)^2)")
    expect_array(ex, "u = 1, mean = 0, log_std = 0", got, np.array([plain - math.log(1 - math.tanh(1) ** 2)]))
    rng = np.random.default_rng(3)
    u, mean, log_std = rng.normal(size=(6, 3)) * 2, rng.normal(size=(6, 3)), rng.normal(size=(6, 3)) * 0.5
    got = call(ex, fn, u.copy(), mean.copy(), log_std.copy())
    expect_array(ex, "6 random samples of a 3-dimensional action (summed over the 3 dimensions)", got,
                 _reference_log_prob(u, mean, log_std), atol=1e-8)
    passed(ex, 3)


def temperature_loss(fn) -> None:
    """Exercise 5.4: ``fn(log_alpha, log_probs, target_entropy)`` returns the scalar
    -log_alpha * mean(log_probs + target_entropy)."""
    ex = "Exercise 5.4 (temperature loss)"
    got = call(ex, fn, math.log(2.0), np.array([-1.0, -3.0]), -1.0)
    if isinstance(got, (float, np.floating)) and abs(float(got) + 3 * math.log(2.0)) < 1e-9:
        fail(ex, "the sign is flipped: minimising your loss would lower alpha when the entropy is too low")
    if isinstance(got, (float, np.floating)) and abs(float(got) - (-math.log(2.0) * (-2 + 1))) < 1e-9:
        fail(ex, "the target entropy enters with the wrong sign: use log_probs + target_entropy "
                 "(the entropy is -log pi)")
    expect_scalar(ex, "log alpha = log 2, log pi = [-1, -3], target entropy -1", got, 3 * math.log(2.0))
    # direction: entropy (-mean log pi = 0.5) above the target (-1) -> d loss / d log alpha > 0 -> alpha decreases
    lp = np.array([-0.5, -0.5])
    lo, hi = call(ex, fn, -0.01, lp, -1.0), call(ex, fn, 0.01, lp, -1.0)
    if not float(hi) > float(lo):
        fail(ex, "when the entropy is above the target, the loss should grow with log alpha (so alpha shrinks)")
    passed(ex, 2)
