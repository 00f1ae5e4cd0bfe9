"""Checks for exercises/04_policy_gradients.ipynb.

Hand-worked cases (gamma = 0.5 unless stated):

* reward-to-go of rewards [1, 2, 4] (one complete episode): R_2 = 4, R_1 = 2 + 0.5 * 4 = 4,
  R_0 = 1 + 0.5 * 4 = 3, so [3, 4, 4];
* GAE with lambda = 1, gamma = 1 over two episodes. Rows 0-1: rewards [1, 1], V = [0, 0], the second
  step is truncated with V(s_T) = 10, so A = [12, 11]. Rows 2-3: rewards [1, 1], V = [0, 0], the
  second step terminates, so A = [2, 1] (nothing is bootstrapped after a terminal state);
* PPO clip, eps = 0.2, one sample per case: ratio 1.5 and A = +1 gives min(1.5, 1.2) = 1.2; ratio 0.5
  and A = -1 gives min(-0.5, -0.8) = -0.8; ratio 1.1 and A = +1 gives 1.1 (inside the clip range);
* conjugate gradient on A = [[4, 1], [1, 3]], b = [1, 2]: x = [1/11, 7/11].
"""

from __future__ import annotations

import contextlib
import functools

import numpy as np

from irl_course.checks import call, check_learns, exercise, expect_array, expect_scalar, fail, passed


def _gae_loop(rewards, values, next_values, terminated, truncated, gamma, lam, *, truncation_ends=False,
              cut=True, gamma_in_trace=True, gamma_in_delta=True):
    """Slow reference: A_t = sum_l (gamma lambda)^l delta_{t+l}, summed until the episode ends.

    The keyword arguments plant the classic bugs, so a check can name them: ``truncation_ends`` treats a time
    limit as a terminal state, ``cut=False`` sums on across episode boundaries, ``gamma_in_trace=False`` decays
    by lambda alone, ``gamma_in_delta=False`` bootstraps r + V(s') without gamma."""
    T = len(rewards)
    out = np.zeros(T)
    for t in range(T):
        for k in range(t, T):
            stop = terminated[k] or (truncation_ends and truncated[k])
            future = 0.0 if stop else next_values[k]
            delta = rewards[k] + (gamma if gamma_in_delta else 1.0) * future - values[k]
            out[t] += ((gamma if gamma_in_trace else 1.0) * lam) ** (k - t) * delta
            if cut and (terminated[k] or truncated[k]):
                break
    return out


_GAE_BUGS = [
    (dict(truncation_ends=True), "treats truncation as termination: where `truncated` is True the episode was cut "
                                 "off by a time limit, s' still has a value, so delta bootstraps from next_values "
                                 "there; only `terminated` zeroes V(s')"),
    (dict(cut=False), "runs on across episode boundaries: the sum must restart after every step where the episode "
                      "ended (terminated or truncated), since the next row belongs to a new episode"),
    (dict(gamma_in_trace=False), "decays the sum by lambda alone: the factor is (gamma * lambda)^l, so gamma is "
                                 "forgotten in the backward recursion A_t = delta_t + gamma * lambda * A_{t+1}"),
    (dict(gamma_in_delta=False), "forgets gamma in the TD error: delta_t = r_t + gamma * V(s_{t+1}) - V(s_t)"),
]


def _diagnose_gae(ex, what, got, expected, args) -> None:
    """Name the classic GAE bug whose numbers the learner's are, before the bare comparison."""
    if not isinstance(got, np.ndarray) or got.shape != expected.shape or got.dtype.kind not in "fiu" \
            or np.allclose(got, expected, atol=1e-8):
        return
    for bug, diagnosis in _GAE_BUGS:
        wrong = _gae_loop(*args, **bug)
        if not np.allclose(wrong, expected, atol=1e-8) and np.allclose(got, wrong, atol=1e-8):
            fail(ex, f"{what}: got {np.round(got, 4).tolist()}. Your GAE {diagnosis}.")


@exercise("Exercise 4.1 (reward-to-go)")
def reward_to_go(fn) -> None:
    """Exercise 4.1: ``fn(rewards, gamma)`` returns R_t = sum_{t' >= t} gamma^(t'-t) r_t' for one episode."""
    ex = "Exercise 4.1 (reward-to-go)"
    cases = [
        (np.array([1.0, 2.0, 4.0]), 0.5, np.array([3.0, 4.0, 4.0])),
        (np.array([1.0, 1.0, 1.0, 1.0]), 1.0, np.array([4.0, 3.0, 2.0, 1.0])),
        (np.array([0.0, 0.0, 8.0]), 0.5, np.array([2.0, 4.0, 8.0])),
        (np.array([5.0]), 0.9, np.array([5.0])),
        (np.array([1.0, -1.0, 2.0]), 0.0, np.array([1.0, -1.0, 2.0])),
    ]
    for rewards, gamma, answer in cases:
        got = call(ex, fn, rewards.copy(), gamma)
        what = f"reward_to_go({rewards.tolist()}, gamma={gamma})"
        if isinstance(got, np.ndarray) and got.shape == answer.shape and got.dtype.kind in "fiu" \
                and not np.allclose(got, answer):
            undiscounted = np.cumsum(rewards[::-1])[::-1]
            if np.allclose(got, undiscounted):
                fail(ex, f"{what}: got {got.tolist()}, the undiscounted sums: gamma is forgotten. Each later reward "
                         "is discounted by gamma^(t' - t), R_t = r_t + gamma * R_{t+1}")
            if np.allclose(got, np.full(len(rewards), answer[0])):
                fail(ex, f"{what}: got {got.tolist()}, the whole episode's return at every step. Reward-to-go starts "
                         "at t: rewards before t cannot be credited to the action at t")
        expect_array(ex, what, got, answer)
    passed(ex, len(cases))


@exercise("Exercise 4.2 (GAE)")
def gae(fn) -> None:
    """Exercise 4.2: ``fn(rewards, values, next_values, terminated, truncated, gamma, lam)`` returns A (T,)."""
    ex = "Exercise 4.2 (GAE)"
    r, v = np.ones(4), np.zeros(4)
    nv = np.array([0.0, 10.0, 0.0, 7.0])  # V(s_T) of the truncated episode is 10; 7 must be ignored (terminal)
    term = np.array([False, False, False, True])
    trunc = np.array([False, True, False, False])
    got = call(ex, fn, r.copy(), v.copy(), nv.copy(), term.copy(), trunc.copy(), 1.0, 1.0)
    _diagnose_gae(ex, "A for the hand-worked case", got, np.array([12.0, 11.0, 2.0, 1.0]), (r, v, nv, term, trunc, 1.0, 1.0))
    expect_array(ex, "A for the hand-worked case (truncated then terminated, gamma = lambda = 1)", got,
                 np.array([12.0, 11.0, 2.0, 1.0]))
    got = call(ex, fn, r.copy(), v.copy(), nv.copy(), term.copy(), trunc.copy(), 1.0, 0.0)
    _diagnose_gae(ex, "A with lambda = 0", got, np.array([1.0, 11.0, 1.0, 1.0]), (r, v, nv, term, trunc, 1.0, 0.0))
    expect_array(ex, "A with lambda = 0 (the one-step TD errors)", got, np.array([1.0, 11.0, 1.0, 1.0]))

    rng = np.random.default_rng(4)
    n_cases = 2
    for gamma, lam in [(0.99, 0.95), (0.9, 0.5), (1.0, 0.0)]:
        T = 30
        rewards, values, next_values = rng.normal(size=T), rng.normal(size=T), rng.normal(size=T)
        terminated = rng.random(T) < 0.1
        truncated = (rng.random(T) < 0.1) & ~terminated
        expected = _gae_loop(rewards, values, next_values, terminated, truncated, gamma, lam)
        got = call(ex, fn, rewards.copy(), values.copy(), next_values.copy(), terminated.copy(), truncated.copy(),
                   gamma, lam)
        _diagnose_gae(ex, f"A for a random 30-step stretch (gamma={gamma}, lambda={lam})", got, expected,
                      (rewards, values, next_values, terminated, truncated, gamma, lam))
        expect_array(ex, f"A for a random 30-step stretch with several episodes (gamma={gamma}, lambda={lam}), "
                         "compared with a slow loop", got, expected, atol=1e-8)
        n_cases += 1
    passed(ex, n_cases)


@exercise("Exercise 4.3 (PPO clipped objective)")
def ppo_clip_loss(fn) -> None:
    """Exercise 4.3: ``fn(log_probs, old_log_probs, advantages, clip)`` returns the loss -E[min(rA, clip(r)A)]."""
    import torch

    ex = "Exercise 4.3 (PPO clipped objective)"
    ratios = torch.tensor([1.5, 0.5, 1.1, 0.7], dtype=torch.float64)
    adv = torch.tensor([1.0, -1.0, 1.0, 1.0], dtype=torch.float64)
    old = torch.tensor([-1.0, -0.5, -2.0, -0.3], dtype=torch.float64)
    # min(r A, clip(r) A) per sample: 1.2, -0.8, 1.1, 0.7 (0.7 < 0.8: the pessimistic, unclipped term wins)
    per_sample = torch.tensor([1.2, -0.8, 1.1, 0.7], dtype=torch.float64)
    new = (old + torch.log(ratios)).clone().requires_grad_(True)
    old_leaf = old.clone().requires_grad_(True)  # as if it came from the network without no_grad()
    loss = call(ex, fn, new, old_leaf, adv.clone(), 0.2)
    if not isinstance(loss, torch.Tensor) or loss.dim() != 0:
        shape = f" of shape {tuple(loss.shape)}" if isinstance(loss, torch.Tensor) else ""
        fail(ex, f"the loss should be a 0-dimensional torch tensor (a scalar to call .backward() on), got "
                 f"{type(loss).__name__}{shape}")
    expected = -float(per_sample.mean())
    if abs(float(loss.detach()) + expected) < 1e-9 and abs(expected) > 1e-9:
        fail(ex, f"the loss has the wrong sign: got {float(loss.detach()):.6g}, expected {expected:.6g}. The optimiser "
                 "minimises, so return the *negative* of the clipped objective")
    expect_scalar(ex, "the loss for four hand-worked samples (clip 0.2)", float(loss.detach()), expected, atol=1e-9)
    if not loss.requires_grad:
        fail(ex, "the loss carries no gradient: compute it from log_probs with torch operations (no .item(), numpy)")
    loss.backward()
    if old_leaf.grad is not None and torch.any(old_leaf.grad != 0):
        fail(ex, "a gradient flows into old_log_probs: pi_old is a constant of the rollout, so detach it in the "
                 "ratio, exp(log_probs - old_log_probs.detach())")
    # d loss / d log pi: -r A / n where the unclipped term is active, 0 where the clip is active.
    expected_grad = np.array([0.0, 0.0, -1.1 / 4, -0.7 / 4])
    grad = new.grad.numpy() if new.grad is not None else None
    expect_array(ex, "the gradient of the loss with respect to log_probs (zero where the clip is active)", grad,
                 expected_grad, atol=1e-9)
    passed(ex, 3)


@exercise("Exercise 4.4 (conjugate gradient)")
def conjugate_gradient(fn) -> None:
    """Exercise 4.4: ``fn(A_times, b, iters)`` solves A x = b for SPD A, using only v -> A v."""
    ex = "Exercise 4.4 (conjugate gradient)"
    A = np.array([[4.0, 1.0], [1.0, 3.0]])
    b = np.array([1.0, 2.0])
    got = call(ex, fn, lambda v: A @ v, b.copy(), 2)
    expect_array(ex, "x for A = [[4, 1], [1, 3]], b = [1, 2] after 2 iterations", got, np.array([1.0, 7.0]) / 11,
                 atol=1e-10)
    rng = np.random.default_rng(0)
    Q, _ = np.linalg.qr(rng.normal(size=(12, 12)))
    A = Q @ np.diag(np.geomspace(1.0, 100.0, 12)) @ Q.T  # condition number 100: steepest descent crawls
    b = rng.normal(size=12)
    calls = []

    def A_times(v):
        calls.append(1)
        return A @ v

    got = call(ex, fn, A_times, b.copy(), 12)
    expect_array(ex, "x for a random 12 x 12 SPD system (condition number 100) after 12 iterations", got,
                 np.linalg.solve(A, b), atol=1e-6)
    if len(calls) > 13:
        fail(ex, f"used {len(calls)} matrix-vector products for 12 iterations; one per iteration is enough")
    passed(ex, 2)


# -- Exercise 4.5 -------------------------------------------------------------------------------
# The policy is judged by its *sampled* actions: acted on greedily, an untrained policy network is a fixed
# controller that balanced CartPole for 100 and 207 steps on two of three seeds. Sampled, untrained policies score
# 16-20. Measured (OMP_NUM_THREADS=1, 10,240 steps, sampled means over 5 episodes): the notebook's solution 388, 366,
# 500, 500, 397, 160, 463, 394 on seeds 0-7 (about 9 s of CPU per run); the planted bugs of tests/test_checks_ch04.py
# 16, 16, 16 (log-probabilities swapped) and 9, 58, 9 (loss maximised) on seeds 0-2. The bar of 150 sits far from
# both, and two of four seeds must clear it.
PPO_STEPS = 10_240        # environment steps per training run (20 rollouts of 512)
PPO_THRESHOLD = 150.0     # mean return over 5 episodes, sampling actions (untrained: 16-20; the maximum: 500)
EX45 = "Exercise 4.5 (assemble PPO with an entropy bonus)"


@contextlib.contextmanager
def _entropy_calls():
    """Count the calls of the categorical policy's entropy() whose result carries a gradient (it entered a loss)."""
    from irl_course.deep.distributions import CategoricalDist

    original, calls = CategoricalDist.entropy, []

    def entropy(self):
        value = original(self)
        if value.requires_grad:
            calls.append(1)
        return value

    CategoricalDist.entropy = entropy
    try:
        yield calls
    finally:
        CategoricalDist.entropy = original


@exercise(EX45)
def train_ppo(fn, *, seeds=(0, 1, 2, 3)) -> None:
    """Exercise 4.5: ``fn(env, total_steps, seed)`` trains PPO with an entropy bonus and KL early stopping on ``env``
    (CartPole-v1) for ``total_steps`` env steps and returns the policy (observations -> action distribution). The
    library's ``ppo()`` and ``ppo_update()`` are refused; the policy's entropy must enter the loss, with its
    gradient, at least once per rollout; acting by sampling from the policy, it must average >= 150 over 5 episodes
    in 2 of the 4 seeds (training stops once two have passed)."""
    from irl_course.checks.ch03 import watching

    refuse = [("irl_course.deep.ppo", "ppo"), ("irl_course.deep.ppo", "ppo_update")]
    with watching(EX45, fn, refuse=refuse), _entropy_calls() as entropy:
        @functools.wraps(fn)
        def watched(env, total_steps, seed):
            entropy.clear()
            agent = fn(env, total_steps, seed)
            rollouts = total_steps // 512
            if 0 < env.steps <= total_steps and callable(agent) and len(entropy) < rollouts:
                fail(EX45, f"the policy's entropy entered the loss {len(entropy)} times in {rollouts} rollouts: add "
                           "the bonus to every minibatch's loss, loss = policy_loss + 0.5 * value_loss - ent_coef * "
                           "policy(obs).entropy().mean(), computed with its gradient (not under torch.no_grad())")
            return agent

        means = check_learns(
            EX45, watched, env_id="CartPole-v1", total_steps=PPO_STEPS, seeds=tuple(seeds), k=2,
            threshold=PPO_THRESHOLD, random_level=20, sample=True,
            hints="The usual causes: the log-probabilities go to library_ppo_clip_loss in the wrong order (it takes "
                  "the new ones first, then pi_old's; swapped, the ratio is pi_old / pi_theta and every step goes the "
                  "wrong way); the loss is maximised instead of minimised (ppo_clip_loss already returns the negative "
                  "objective, and the entropy bonus is subtracted from the loss).")
    passed(EX45, len(means))
