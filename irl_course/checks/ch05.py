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
  -log 2 * (-2 + (-1)) = 3 log 2 = 2.079442;
* SAC soft target (Exercise 5.5, torch): worked out in the comments of :func:`sac_soft_target`. Its random case
  uses a stand-in policy that records the sample it hands out, so the answer is computed from the learner's own a'.
"""

from __future__ import annotations

import math

import numpy as np

from irl_course.checks import call, exercise, expect_array, expect_scalar, fail, k_of_n, passed


def _nets(scale: float):
    """A pair of 'networks' (plain functions) on one-dimensional states and actions."""
    return (lambda s: scale * s), (lambda s, a: (1.0 if scale > 0 else 10.0) * s[:, 0] + a[:, 0])


@exercise("Exercise 5.1 (critic target y_i)")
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


@exercise("Exercise 5.2 (Polyak update)")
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


@exercise("Exercise 5.3 (tanh-Gaussian log-probability)")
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


@exercise("Exercise 5.4 (temperature loss)")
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


# -- Exercise 5.5 -------------------------------------------------------------------------------
class _RecordingPolicy:
    """A stand-in for SAC's actor: ``policy(next_obs) -> (a', log pi(a'|s'))``, sampled afresh on every call.

    Its outputs depend on a parameter that requires a gradient, as a real actor's do, and it remembers every
    sample it handed out, so the check can compute the right target from the very sample the learner drew.
    ``fixed`` (a pair of arrays) replaces the sampling with given values, for the hand-worked case."""

    def __init__(self, act_dim: int, seed: int, fixed=None):
        import torch

        self.weight = torch.nn.Parameter(torch.zeros(()))
        self.generator = torch.Generator().manual_seed(seed)
        self.act_dim, self.fixed, self.samples = act_dim, fixed, []

    def __call__(self, obs):
        import torch

        if self.fixed is not None:
            a = torch.tensor(self.fixed[0], dtype=torch.float32)
            logp = torch.tensor(self.fixed[1], dtype=torch.float32)
        else:
            mean = torch.tanh(obs[:, :1]).expand(-1, self.act_dim)
            u = mean + 0.5 * torch.randn(mean.shape, generator=self.generator)
            a = torch.tanh(u)
            logp = (-0.5 * ((u - mean) / 0.5) ** 2 - math.log(0.5) - 0.5 * math.log(2 * math.pi)
                    - torch.log(1 - a ** 2 + 1e-6)).sum(-1)
        a, logp = a + self.weight, logp + self.weight      # the outputs carry the actor's gradient
        self.samples.append((a.detach().numpy().astype(float), logp.detach().numpy().astype(float)))
        return a, logp


def _linear_q(weight, bias: float = 0.0):
    """Q(s, a) = w . [s, a] + b as a torch module with trainable parameters, returning shape (N,)."""
    import torch

    layer = torch.nn.Linear(len(weight), 1)
    with torch.no_grad():
        layer.weight.copy_(torch.tensor([weight], dtype=torch.float32))
        layer.bias.fill_(bias)
    return lambda obs, act: layer(torch.cat([obs, act], dim=-1)).squeeze(-1)


def _soft_targets(r, s2, a2, logp, term, gamma, alpha, w1, w2, *, pick=np.minimum, entropy=1.0, mask=True,
                  discount=True, no_alpha=False):
    """The target, and its classic wrong versions, in NumPy from one recorded sample."""
    x = np.concatenate([s2, a2], axis=1)
    q = pick(x @ np.asarray(w1), x @ np.asarray(w2))
    not_done = (1.0 - term) if mask else 1.0
    return r + (gamma if discount else 1.0) * not_done * (q - entropy * (1.0 if no_alpha else alpha) * logp)


_SOFT_BUGS = [
    (dict(pick=np.maximum), "this is the *max* of the two target critics. SAC takes the minimum, "
                            "min(Q1'(s', a'), Q2'(s', a')): the smaller estimate counters the max's overestimation"),
    (dict(pick=lambda a, b: 0.5 * (a + b)), "this averages the two target critics; SAC takes their minimum"),
    (dict(pick=lambda a, b: a), "only Q1' was used; SAC takes the minimum of both target critics"),
    (dict(pick=lambda a, b: b), "only Q2' was used; SAC takes the minimum of both target critics"),
    (dict(entropy=0.0), "the entropy term is missing: the soft value of s' is min Q'(s', a') - alpha log pi(a'|s')"),
    (dict(entropy=-1.0), "the entropy term has the wrong sign: it is - alpha log pi(a'|s') (the entropy is -log pi, "
                         "a bonus for randomness), not + alpha log pi"),
    (dict(no_alpha=True), "alpha is missing: the entropy term is - alpha * log pi(a'|s')"),
    (dict(mask=False), "the terminal transition was bootstrapped: multiply the bootstrap by (1 - terminated), "
                       "after a terminal state there is no future"),
    (dict(discount=False), "gamma is missing: the bootstrap is discounted, y = r + gamma (1 - d) (...)"),
]


@exercise("Exercise 5.5 (SAC soft target)")
def sac_soft_target(fn) -> None:
    """Exercise 5.5: ``fn(rewards, next_obs, terminated, gamma, alpha, policy, q1_targ, q2_targ)`` returns the
    tensor y (N,) = r + gamma (1 - d) (min(Q1', Q2')(s', a') - alpha log pi(a'|s')), a' ~ pi(.|s'), no gradient."""
    import torch

    ex = "Exercise 5.5 (SAC soft target)"
    # Hand-worked: Q1'(s, a) = s + a, Q2'(s, a) = 2 s - a, gamma = 0.5, alpha = 0.2; the sample (a', log pi) is fixed.
    #   s' = 1,  a' = 0,    log pi = -1:  Q' = (1, 2),    min 1,    V = 1 + 0.2 = 1.2,     y = 1 + 0.5 * 1.2 = 1.6
    #   s' = 2,  a' = -0.5, log pi = 0.5: Q' = (1.5, 4.5), min 1.5, V = 1.5 - 0.1 = 1.4,  y = 0 + 0.7 = 0.7
    #   s' = -1, a' = 1,    log pi = -2:  Q' = (0, -3),   min -3,   V = -3 + 0.4 = -2.6,  y = 2 - 1.3 = 0.7
    #   s' = 3,  a' = 0,    log pi = 0:   terminal,                                      y = -1
    w1, w2 = [1.0, 1.0], [2.0, -1.0]
    r = np.array([1.0, 0.0, 2.0, -1.0])
    s2 = np.array([[1.0], [2.0], [-1.0], [3.0]])
    a2, logp = np.array([[0.0], [-0.5], [1.0], [0.0]]), np.array([-1.0, 0.5, -2.0, 0.0])
    term = np.array([False, False, False, True])
    cases = [("the hand-worked case (gamma = 0.5, alpha = 0.2, last transition terminal)",
              r, s2, term, 0.5, 0.2, w1, w2, _RecordingPolicy(1, 0, fixed=(a2, logp)),
              np.array([1.6, 0.7, 0.7, -1.0]))]
    rng = np.random.default_rng(55)
    n, obs_dim, act_dim = 16, 3, 2
    w1r, w2r = rng.normal(size=obs_dim + act_dim).tolist(), rng.normal(size=obs_dim + act_dim).tolist()
    cases.append((f"{n} random transitions (obs_dim 3, act_dim 2, gamma = 0.9, alpha = 0.3), with a' sampled by "
                  "the policy", rng.normal(size=n), rng.normal(size=(n, obs_dim)), rng.random(n) < 0.25, 0.9, 0.3,
                  w1r, w2r, _RecordingPolicy(act_dim, 7), None))
    for what, r, s2, term, gamma, alpha, w1, w2, policy, answer in cases:
        got = call(ex, fn, torch.tensor(r, dtype=torch.float32), torch.tensor(s2, dtype=torch.float32),
                   torch.tensor(term), gamma, alpha, policy, _linear_q(w1), _linear_q(w2))
        if not isinstance(got, torch.Tensor):
            fail(ex, f"y should be a torch.Tensor of shape ({len(r)},), but it is {type(got).__name__}")
        if tuple(got.shape) != (len(r),):
            fail(ex, f"y should have shape ({len(r)},) (one target per transition), but it has shape "
                     f"{tuple(got.shape)}. Do the critics' outputs broadcast against (N, 1) somewhere?")
        if got.requires_grad:
            fail(ex, "y still requires a gradient, so the critic loss would also move the target critics and the "
                     "actor. The target is a label: compute it inside `with torch.no_grad():` (or .detach() it).")
        if not policy.samples:
            fail(ex, "the policy was never called: a' must be sampled from the *current* policy at s', "
                     "a', log_pi = policy(next_obs)")
        if len(policy.samples) > 1:
            fail(ex, f"the policy was called {len(policy.samples)} times; call it once, so that a' and log pi(a'|s') "
                     "belong to the same sample")
        a2, logp = policy.samples[0]
        values = got.numpy().astype(float)
        right = _soft_targets(r, s2, a2, logp, term, gamma, alpha, w1, w2)
        if answer is not None:
            assert np.allclose(right, answer), "the hand-worked answer disagrees with the formula"
        if not np.allclose(values, right, atol=1e-4):
            for bug, diagnosis in _SOFT_BUGS:
                wrong = _soft_targets(r, s2, a2, logp, term, gamma, alpha, w1, w2, **bug)
                if not np.allclose(wrong, right, atol=1e-4) and np.allclose(values, wrong, atol=1e-4):
                    fail(ex, f"{what}: got {np.round(values, 4).tolist()}: {diagnosis}.")
        expect_array(ex, f"y for {what}", values, right, atol=1e-4)
    passed(ex, len(cases))


# -- Exercise 5.6 -------------------------------------------------------------------------------
# TD3 (the notebook's solution: 64 x 64, lr 3e-3, batch 64, one critic update per env step, the actor and the targets
# every second one; OMP_NUM_THREADS=1), held-out deterministic means: -158, -756, -213, -163 for seeds 0-3 after
# 5,000 steps (-686, -961, -416, -485 after 4,000; -1185, -1135, -1188, -975 after 3,000: the delayed actor starts
# slower than SAC). Untrained actors score -1200 to -1700 and random play about -1200; the planted bugs of
# tests/test_checks_ch05.py stay there (actor loss with the wrong sign: -1666, -1684, -1657). Pendulum's per-episode
# returns are bimodal early on (-130 for a start the actor already swings up from, -1100 for one it does not), so the
# bar of -800 asks for a policy that swings up from some starts, far from random play and from "solved" (-200). A run
# takes 15-35 s of CPU. Two of four seeds must clear the bar.
TD3_STEPS = 5000          # environment steps per training run
TD3_THRESHOLD = -800.0    # held-out deterministic mean return over 5 episodes (random play: about -1200; solved: -200)
EX56 = "Exercise 5.6 (assemble TD3)"
REFUSED_56 = [("irl_course.deep.td3", "td3"), ("irl_course.deep.td3", "td3_update"), ("irl_course.deep.ddpg", "ddpg"),
              ("irl_course.deep.ddpg", "ddpg_update"), ("irl_course.deep.sac", "sac"),
              ("irl_course.deep.sac", "sac_critic_loss"), ("irl_course.deep.sac", "sac_actor_loss")]


def _deterministic_action(agent, obs: np.ndarray) -> np.ndarray:
    """What the trained actor does at ``obs``, without exploration: ``agent(x, deterministic=True)`` for SAC's
    actor (the mean action, squashed), else the first output of ``agent(x)``."""
    import torch

    x = torch.as_tensor(np.asarray(obs, dtype=np.float32)[None])
    with torch.no_grad():
        try:
            out = agent(x, deterministic=True)
        except TypeError:
            out = agent(x)
    if isinstance(out, (tuple, list)):
        out = out[0]
    return np.asarray(torch.as_tensor(out).detach(), dtype=np.float32).reshape(-1)


def _heldout_return(agent, env_id: str, episodes: int) -> float:
    """Mean return of ``episodes`` deterministic episodes, reset with the held-out seeds no training sees."""
    from irl_course.utils.envs import HELDOUT_SEED, evaluate_policy

    mean, _ = evaluate_policy(lambda obs: _deterministic_action(agent, obs), env_id, episodes, HELDOUT_SEED)
    return mean


@exercise(EX56)
def train_td3(fn, *, seeds=(0, 1, 2, 3)) -> None:
    """Exercise 5.6: ``fn(env, total_steps, seed)`` trains TD3 on ``env`` (Pendulum-v1) for ``total_steps`` env steps
    and returns the deterministic actor; its mean return over 5 held-out episodes must reach TD3_THRESHOLD in 2 of
    the 4 seeds (training stops once two have passed). The library's trainers (``td3``, ``ddpg``, ``sac``), their
    update functions and SAC's losses are refused. Torch runs on one thread during training (the networks are tiny:
    one thread is fastest), and the learner's thread setting is restored."""
    import time

    import gymnasium as gym
    import torch

    from irl_course.checks import _StepCounter
    from irl_course.checks.ch03 import watching

    k, name = 2, getattr(fn, "__name__", "your function")

    def run(s: int) -> float:
        env = _StepCounter(gym.make("Pendulum-v1"))
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            start = time.perf_counter()
            with watching(EX56, fn, refuse=REFUSED_56):
                agent = call(EX56, fn, env, TD3_STEPS, s)
            seconds = time.perf_counter() - start
        finally:
            torch.set_num_threads(threads)
        if env.steps == 0:
            fail(EX56, f"{name} never stepped the environment it was given; train on `env` (env.reset(seed=seed), "
                       "then env.step(action))")
        if env.steps > TD3_STEPS:
            fail(EX56, f"the loop took {env.steps} environment steps with seed {s}; the budget is total_steps = "
                       f"{TD3_STEPS}. Count the env.step calls and stop there")
        if agent is None or not callable(agent):
            fail(EX56, f"return the trained actor (the DeterministicActor), got {type(agent).__name__}")
        try:
            with torch.no_grad():
                out = agent(torch.zeros(1, 3))
        except Exception as exc:
            fail(EX56, f"could not act with what your function returned ({type(exc).__name__}: {exc}); return the "
                       "actor, which maps a (1, 3) float tensor to a (1, 1) action")
        if not isinstance(out, torch.Tensor):
            fail(EX56, f"the actor returned {type(out).__name__}, not a tensor of actions: TD3's policy is the "
                       "deterministic mu(s) of a DeterministicActor (a stochastic SAC actor returns (action, log_prob))")
        mean = _heldout_return(agent, "Pendulum-v1", 5)
        print(f"  seed {s}: held-out deterministic mean return {mean:.0f} after {env.steps} steps ({seconds:.0f} s)")
        return mean

    ok, means = k_of_n(run, tuple(seeds), k=k, threshold=TD3_THRESHOLD)
    if ok:
        passed(EX56, len(means))
        return
    fail(EX56, f"the trained actor did not learn: held-out mean returns {[round(m) for m in means]} over seeds "
               f"{list(seeds)[:len(means)]}; {k} of them should reach {TD3_THRESHOLD:g} (random play scores about "
               "-1200, an untrained actor -1200 to -1700). The usual causes: the actor's loss has the wrong sign "
               "(the actor *maximises* Q, so its loss is -Q(s, mu(s))); the critics' optimizer never steps, so Q "
               "stays random and the actor climbs noise.")
