"""Checks for exercises/07_imitation_and_gail.ipynb (numpy versions of the pieces of irl_course.irl.bc / gail).

Hand-computed cases: with D = 1/2 everywhere the discriminator loss is 2 log 2; with D(expert) = 0.8 and
D(policy) = 0.2 it is -log 0.8 - log 0.8 = 0.4463; -log(1 - 0.8) = log 5 = 1.6094.
"""

from __future__ import annotations

import numpy as np

from irl_course.checks import call, exercise, expect_array, expect_scalar, fail, passed


@exercise("Exercise 7.1 (discriminator loss)")
def discriminator_loss(fn) -> None:
    """Exercise 7.1: ``fn(d_expert, d_policy)`` = -mean(log D(expert)) - mean(log(1 - D(policy)))."""
    ex = "Exercise 7.1 (discriminator loss)"
    cases = [
        (np.array([0.5, 0.5]), np.array([0.5, 0.5, 0.5]), 2 * np.log(2)),
        (np.array([0.8]), np.array([0.2]), -2 * np.log(0.8)),
        (np.array([0.9, 0.6]), np.array([0.3, 0.1, 0.5]),
         -np.mean(np.log([0.9, 0.6])) - np.mean(np.log([0.7, 0.9, 0.5]))),
    ]
    for d_e, d_p, answer in cases:
        got = call(ex, fn, d_e.copy(), d_p.copy())
        expect_scalar(ex, f"discriminator_loss({d_e.tolist()}, {d_p.tolist()})", got, answer, atol=1e-6)
    good = call(ex, fn, np.array([0.99]), np.array([0.01]))
    bad = call(ex, fn, np.array([0.01]), np.array([0.99]))
    if not float(good) < float(bad):
        fail(ex, "a discriminator that is right (D = 0.99 on expert, 0.01 on policy) must have a lower loss than "
                 "one that is wrong; are the labels swapped? The expert's label is 1.")
    passed(ex, len(cases) + 1)


@exercise("Exercise 7.2 (GAIL reward)")
def gail_reward(fn) -> None:
    """Exercise 7.2: ``fn(d)`` = -log(1 - d), elementwise, an array of d's shape."""
    ex = "Exercise 7.2 (GAIL reward)"
    d = np.array([0.1, 0.5, 0.8, 0.99])
    got = call(ex, fn, d.copy())
    if isinstance(got, np.ndarray) and got.shape == d.shape and np.all(np.isfinite(got)) and np.any(got < 0):
        fail(ex, f"the reward -log(1 - D) is positive for every D in (0, 1), got {got.tolist()}: is the sign flipped?")
    expect_array(ex, f"gail_reward({d.tolist()})", got, -np.log(1 - d), atol=1e-6)
    passed(ex, 1)


@exercise("Exercise 7.3 (behaviour-cloning loss)")
def bc_loss(fn) -> None:
    """Exercise 7.3: ``fn(logits, actions)`` = mean over rows of -log softmax(logits)[a] (the cross-entropy)."""
    ex = "Exercise 7.3 (behaviour-cloning loss)"
    logits = np.array([[0.0, np.log(3.0)], [2.0, 0.0], [1000.0, 0.0]])
    actions = np.array([1, 1, 0])
    p = np.array([0.75, np.exp(0.0) / (np.exp(2.0) + 1.0), 1.0])
    cases = [(logits[:1], actions[:1], -np.log(0.75)), (logits[:2], actions[:2], -np.mean(np.log(p[:2]))),
             (logits, actions, -np.mean(np.log(p)))]  # the last row needs a numerically stable log-softmax
    for lg, a, answer in cases:
        got = call(ex, fn, lg.copy(), a.copy())
        expect_scalar(ex, f"bc_loss(logits of shape {lg.shape}, actions {a.tolist()})", got, answer, atol=1e-6)
    passed(ex, len(cases))
