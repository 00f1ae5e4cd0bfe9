"""Checks for exercises/07_imitation_and_gail.ipynb (numpy versions of the pieces of irl_course.irl.bc / gail).

Hand-computed cases: with D = 1/2 everywhere the discriminator loss is 2 log 2; with D(expert) = 0.8 and
D(policy) = 0.2 it is -log 0.8 - log 0.8 = 0.4463; -log(1 - 0.8) = log 5 = 1.6094.
"""

from __future__ import annotations

import numpy as np

from irl_course.checks import call, exercise, expect_array, expect_scalar, fail, k_of_n, passed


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


# -- Exercise 7.4 -------------------------------------------------------------------------------
# Measured with the notebook's solution (DAgger with the mixed policy, beta = 0.5 ** round; OMP_NUM_THREADS=1):
# held-out deterministic means -170, -193, -194, -194 for seeds 0-3 after 8 rounds, about 4 s of CPU per run (BC on
# the one expert episode, DAgger's first clone: -1308, -1369, -1379; a random policy about -1200). The planted bugs
# of tests/test_checks_ch07.py end far below the bar of -600.
DAGGER_ROUNDS = 8          # learner episodes labelled by the expert (200 states each)
DAGGER_THRESHOLD = -600.0  # held-out deterministic mean return over 5 episodes (BC on 1 episode: about -1300)


class _CountingExpert:
    """The expert the learner may ask: ``expert(obs_batch) -> actions``; counts the states it labelled."""

    def __init__(self, policy):
        self.policy, self.labelled = policy, 0

    def __call__(self, obs):
        obs = np.asarray(obs, dtype=np.float32)
        self.labelled += 1 if obs.ndim == 1 else len(obs)
        return self.policy(obs)


def pendulum_demos(n: int = 1):
    """The first ``n`` shipped Pendulum demonstrations, with the torques as float32 (N, 1) Box actions."""
    from irl_course.irl.bc import first_episodes
    from irl_course.irl.demonstrations import Trajectories
    from irl_course.irl.experts import load_expert

    t = first_episodes(load_expert("pendulum"), n)
    return Trajectories(t.observations, np.asarray(t.actions, np.float32).reshape(-1, 1), t.lengths)


EX74 = "Exercise 7.4 (assemble DAgger with a mixed policy)"


def executed_fraction(data) -> float:
    """The fraction of a Pendulum-v1 data set's (state, action, next state) triples whose stored action is the one
    that was executed: applied to the state by Pendulum's dynamics (Gymnasium's pendulum.py: g = 10, m = l = 1,
    dt = 0.05, torque clipped to 2, speed to 8), it gives the stored next state. Recorded rollouts score 1; DAgger's
    relabelled states, whose actions are the expert's answers rather than the actions taken, score less wherever the
    two differ."""
    starts = data.obs_starts()
    rows = np.concatenate([start + np.arange(length) for start, length in zip(starts, data.lengths)])
    obs, next_obs = np.asarray(data.observations[rows], float), np.asarray(data.observations[rows + 1], float)
    torque = np.clip(np.asarray(data.actions, float).reshape(len(rows), -1)[:, 0], -2.0, 2.0)
    theta, theta_dot = np.arctan2(obs[:, 1], obs[:, 0]), obs[:, 2]
    new_theta_dot = np.clip(theta_dot + (3 * 10.0 / 2 * np.sin(theta) + 3.0 * torque) * 0.05, -8.0, 8.0)
    new_theta = theta + new_theta_dot * 0.05
    predicted = np.stack([np.cos(new_theta), np.sin(new_theta), new_theta_dot], axis=1)
    return float(np.mean(np.all(np.abs(predicted - next_obs) < 1e-3, axis=1)))


@exercise(EX74)
def train_dagger(fn, *, seeds=(0, 1, 2)) -> None:
    """Exercise 7.4: ``fn(env_id, expert, demos, rounds, seed)`` runs DAgger with a mixed policy on Pendulum-v1 from
    one expert episode for ``rounds`` rounds and returns the final policy (obs -> action). The final policy must come
    from ``behaviour_cloning`` on data of which at most 90 % are actions that were executed (behaviour cloning of
    the expert's own rollouts scores 100 %: it never labels a state the expert did not choose); acting with it, it must
    average >= -600 over 5 held-out episodes in 2 of the 3 seeds (training stops once two have passed)."""
    import time

    import torch

    from irl_course.checks.ch03 import watching
    from irl_course.deep.actor_critic_nets import ActorPolicy
    from irl_course.deep.sac import pretrained_pendulum_actor
    from irl_course.utils.envs import HELDOUT_SEED, evaluate_policy

    k, name = 2, getattr(fn, "__name__", "your function")
    demos, budget = pendulum_demos(1), DAGGER_ROUNDS * 200

    def run(s: int) -> float:
        expert = _CountingExpert(ActorPolicy(pretrained_pendulum_actor(), deterministic=True))
        threads = torch.get_num_threads()
        torch.set_num_threads(1)      # small networks and batches: one thread is fastest
        try:
            start = time.perf_counter()
            with watching(EX74, fn, count=[("irl_course.irl.bc", "behaviour_cloning")]) as calls:
                policy = call(EX74, fn, "Pendulum-v1", expert, demos, DAGGER_ROUNDS, s)
            seconds = time.perf_counter() - start
        finally:
            torch.set_num_threads(threads)
        if expert.labelled == 0:
            fail(EX74, f"{name} never asked the expert: DAgger labels the states the *learner* visited with the "
                       "expert's actions, expert(observations); keeping the learner's own actions, or only the "
                       "demonstrations, is behaviour cloning")
        if expert.labelled > budget:
            fail(EX74, f"the expert labelled {expert.labelled} states with seed {s}; the budget is rounds = "
                       f"{DAGGER_ROUNDS} episodes of 200 states (one question per visited state: its answer is both "
                       "the label and, with probability beta, the action taken)")
        if policy is None or not callable(policy):
            fail(EX74, f"return the final policy (a function obs -> action, e.g. behaviour_cloning(...).policy), got "
                       f"{type(policy).__name__}")
        cloned = calls["behaviour_cloning"]
        if not cloned:
            fail(EX74, "behaviour_cloning never ran: each round's clone, and the final policy, are behaviour_cloning("
                       "data, env_id, ...) on all the data gathered so far")
        args, kwargs = cloned[-1]
        data = args[0] if args else kwargs["expert"]
        executed = executed_fraction(data)
        if executed > 0.9:
            fail(EX74, f"in the data the final policy was cloned from, {executed:.0%} of the actions are the ones that "
                       "were executed: those are rollouts, not DAgger's labels. Play the mixture of clone and expert, "
                       "and store the *expert's* answer for every visited state, also where the clone acted")
        try:
            mean, _ = evaluate_policy(policy, "Pendulum-v1", 5, HELDOUT_SEED)
        except Exception as exc:
            fail(EX74, f"could not act with what your function returned ({type(exc).__name__}: {exc}); return a "
                       "function from an observation (3,) to an action (1,)")
        print(f"  seed {s}: held-out mean return {mean:.0f}, {expert.labelled} states labelled by the expert, "
              f"{executed:.0%} of the final data executed as labelled ({seconds:.0f} s)")
        return mean

    ok, means = k_of_n(run, tuple(seeds), k=k, threshold=DAGGER_THRESHOLD)
    if ok:
        passed(EX74, len(means))
        return
    fail(EX74, f"the final policy did not learn: held-out mean returns {[round(m) for m in means]} over seeds "
               f"{list(seeds)[:len(means)]}; {k} of them should reach {DAGGER_THRESHOLD:g} (BC on the one expert "
               "episode scores about -1300, a random policy about -1200). The usual causes: each round trains on the "
               "latest episode only instead of on *all* the data gathered so far (demonstrations included); the "
               "episodes are played by the first clone (or always by the expert) instead of the newest mixture.")
