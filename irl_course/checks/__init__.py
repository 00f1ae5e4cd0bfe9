"""Exercise checks, shared by the exercise notebooks and the test suite.

A check takes the learner's function, runs it on cases whose answers were solved by hand (and, where
useful, on cases solved by the library), and either prints a one-line pass message or raises
:class:`ExerciseCheckFailed` with a message that says what was expected and what came back.

Rules every check follows:

* an untouched stub (``raise NotImplementedError``) gives "not implemented yet", not a traceback;
* type, shape and dtype are checked before values, so broadcasting cannot let a wrong shape pass;
* each check is tested in ``tests/`` against at least one planted classic bug;
* every failure message starts with the exercise's number and title ("Exercise 5.5 (SAC soft target): ..."),
  because nbval names a failing cell only by its position among the code cells, which Jupyter does not show.
  The :func:`exercise` decorator guarantees it, also when the check itself trips over an odd return value.
"""

from __future__ import annotations

import functools
import re
from typing import Any, Callable

import numpy as np

_RETURNS = [0]   # how many times a learner's function, called through call(), has returned
_LABEL = re.compile(r"^Exercise \d+\.\d+ \(.+\)$")


class ExerciseCheckFailed(AssertionError):
    """A check did not pass. In a notebook only the message is shown, not a traceback."""

    def _render_traceback_(self) -> list[str]:  # IPython calls this instead of printing a traceback
        return [f"\u2718 {self}"]


def exercise(label: str) -> Callable[[Callable], Callable]:
    """Mark a check function as the check of exercise ``label`` ("Exercise 5.5 (SAC soft target)").

    Whatever goes wrong inside the check, the learner sees an :class:`ExerciseCheckFailed` whose message starts
    with ``label``: a failure raised without it gets it prepended, and an unexpected error in the check's own code
    (the learner's function returned something the check could not even compare) becomes such a failure too, once
    the learner's function has returned at least once; an error before that is the course's own and propagates.
    The label is kept as ``check.exercise``."""
    if not _LABEL.match(label):
        raise ValueError(f"an exercise label looks like 'Exercise 5.5 (SAC soft target)', not {label!r}")

    def decorate(check: Callable) -> Callable:
        @functools.wraps(check)
        def run(*args: Any, **kwargs: Any) -> Any:
            returns_before = _RETURNS[0]
            try:
                return check(*args, **kwargs)
            except ExerciseCheckFailed as exc:
                if str(exc).startswith(label):
                    raise
                raise ExerciseCheckFailed(f"{label}: {exc}") from exc
            except Exception as exc:
                if _RETURNS[0] == returns_before:     # the learner's code never ran to the end: not its fault
                    raise
                raise ExerciseCheckFailed(
                    f"{label}: the check could not use what your function returned ({type(exc).__name__}: {exc}). "
                    "Compare its type and shape with what the exercise asks for."
                ) from exc

        run.exercise = label
        return run

    return decorate


def call(exercise: str, fn: Callable, *args: Any, **kwargs: Any) -> Any:
    """Call the learner's ``fn``; turn the stub's NotImplementedError and crashes into clear failures."""
    name = getattr(fn, "__name__", "your function")
    try:
        result = fn(*args, **kwargs)
        _RETURNS[0] += 1
        return result
    except NotImplementedError:
        raise ExerciseCheckFailed(
            f"{exercise}: {name} is not implemented yet. Replace `raise NotImplementedError` with your code, "
            "run that cell, then run this check again."
        ) from None
    except ExerciseCheckFailed:
        raise
    except Exception as exc:  # the learner's code crashed: show where, briefly
        raise ExerciseCheckFailed(
            f"{exercise}: {name}{_short_args(args)} raised {type(exc).__name__}: {exc}"
        ) from exc


def fail(exercise: str, message: str) -> None:
    raise ExerciseCheckFailed(f"{exercise}: {message}")


def expect_scalar(exercise: str, what: str, got: Any, expected: float, *, atol: float = 1e-8) -> None:
    """``got`` must be a real number close to ``expected``."""
    if isinstance(got, (bool, np.bool_)) or not isinstance(got, (int, float, np.integer, np.floating)) \
            and not (isinstance(got, np.ndarray) and got.shape == ()):
        fail(exercise, f"{what} should be a single number, but it is {type(got).__name__} {_brief(got)}")
    if not np.isfinite(float(got)) or abs(float(got) - expected) > atol:
        fail(exercise, f"{what}: expected {expected:.6g}, got {float(got):.6g}")


def expect_array(exercise: str, what: str, got: Any, expected: np.ndarray, *, kind: str = "f",
                 atol: float = 1e-8) -> None:
    """``got`` must be an ndarray of ``expected``'s shape, of dtype kind ``kind`` ('f' float, 'i' int),
    and close to ``expected``; each failure says which of these it was."""
    expected = np.asarray(expected)
    if not isinstance(got, np.ndarray):
        fail(exercise, f"{what} should be a numpy array of shape {expected.shape}, but it is {type(got).__name__}")
    if got.shape != expected.shape:
        fail(exercise, f"{what} should have shape {expected.shape}, but it has shape {got.shape}")
    if kind == "i" and got.dtype.kind not in "iu":
        fail(exercise, f"{what} should hold integers (action indices), but its dtype is {got.dtype}")
    if kind == "f" and got.dtype.kind not in "fiu":
        fail(exercise, f"{what} should hold numbers, but its dtype is {got.dtype}")
    if kind == "i":
        if not np.array_equal(got, expected):
            fail(exercise, f"{what}: expected {expected.tolist()}, got {got.tolist()}")
        return
    if not np.all(np.isfinite(got)):
        fail(exercise, f"{what} contains NaN or infinite values: {_brief(got)}")
    if not np.allclose(got, expected, atol=atol, rtol=0):
        worst = np.unravel_index(np.argmax(np.abs(got - expected)), expected.shape)
        fail(exercise, f"{what}: expected {_brief(expected)}, got {_brief(got)} "
                       f"(largest error at index {tuple(int(i) for i in worst)})")


def passed(exercise: str, n_cases: int) -> None:
    print(f"\u2714 {exercise}: all {n_cases} checks passed.")


def _brief(x: Any) -> str:
    if isinstance(x, np.ndarray):
        return np.array2string(x, precision=4, threshold=12, suppress_small=True)
    return repr(x)[:80]


def _short_args(args: tuple) -> str:
    return "(" + ", ".join(_brief(a) if not isinstance(a, np.ndarray) else f"array{a.shape}" for a in args) + ")"


# -- "assemble the agent" exercises: does the learner's training loop learn? ---------------------
class _StepCounter:
    """Wrap a gymnasium env and count the steps the learner's loop takes (the budget is part of the task)."""

    def __init__(self, env):
        self.env, self.steps = env, 0

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step(self, action):
        self.steps += 1
        return self.env.step(action)

    def reset(self, **kwargs):
        return self.env.reset(**kwargs)


def greedy_action(agent: Any, obs: np.ndarray) -> int:
    """The greedy action of what a training loop returned: a Q-network (its argmax), a policy returning a
    distribution (its ``mode()``), or a plain function ``obs -> action``."""
    import torch

    with torch.no_grad():
        out = agent(torch.as_tensor(np.asarray(obs, dtype=np.float32)[None]))
    if not isinstance(out, torch.Tensor) and hasattr(out, "mode"):   # a distribution: its most likely action
        return int(torch.as_tensor(out.mode()).reshape(-1)[0])
    out = torch.as_tensor(out)
    if out.dim() == 2:                       # Q-values (1, n_actions): the best action
        return int(out[0].argmax())
    return int(out.reshape(-1)[0])


def sampled_action(policy: Any, obs: np.ndarray) -> int:
    """An action drawn from the distribution that ``policy`` returns for ``obs``."""
    import torch

    with torch.no_grad():
        dist = policy(torch.as_tensor(np.asarray(obs, dtype=np.float32)[None]))
        return int(torch.as_tensor(dist.sample()).reshape(-1)[0])


def mean_return(agent: Any, env_id: str, *, episodes: int = 5, seed: int = 10_000, sample: bool = False) -> float:
    """Mean undiscounted return of ``episodes`` episodes (seeded ``seed``, ``seed + 1``, ...), acting greedily, or
    with ``sample`` by drawing from the policy's distribution (torch's global generator is seeded inside a fork, so
    the learner's random state is left as it was)."""
    import gymnasium as gym
    import torch

    act = sampled_action if sample else greedy_action
    env, returns = gym.make(env_id), []
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            total, done = 0.0, False
            while not done:
                obs, reward, terminated, truncated, _ = env.step(act(agent, obs))
                total += float(reward)
                done = terminated or truncated
            returns.append(total)
    env.close()
    return float(np.mean(returns))


def k_of_n(run: Callable[[int], float], seeds: tuple[int, ...], *, k: int,
           threshold: float) -> tuple[bool, list[float]]:
    """The k-of-n rule of every learning check: ``run(seed)`` trains and scores one seed; seeds are tried in order
    until ``k`` scores reach ``threshold`` (passed) or the seeds left cannot make up the count (failed). Returns
    whether it passed and the scores seen, so the check can say what it measured.

    A seeded training run is only repeatable on one machine (another CPU picks other float kernels), so a check
    asks for k of n seeds, not for one lucky seed."""
    scores, hits = [], 0
    for s in seeds:
        scores.append(float(run(s)))
        hits += scores[-1] >= threshold
        if hits >= k:
            return True, scores
        if hits + len(seeds) - len(scores) < k:      # the remaining seeds cannot make up the count
            break
    return False, scores


def check_learns(exercise: str, fn: Callable, *, env_id: str, total_steps: int, seeds: tuple[int, ...], k: int,
                 threshold: float, random_level: float, hints: str, step_slack: int = 0,
                 sample: bool = False) -> list[float]:
    """Train ``fn(env, total_steps, seed)`` on each seed (stopping once ``k`` have passed) and require that the
    greedy policy (with ``sample``: the stochastic policy) of at least ``k`` runs averages ``threshold`` or more over
    5 episodes; return the means seen. A stochastic policy is judged by its samples because an untrained policy
    network, acted on greedily, is a fixed deterministic controller that balances CartPole for 100-200 steps by
    chance for some seeds.

    ``fn`` may take at most ``total_steps + step_slack`` env steps. A training run is only repeatable on one
    machine (other CPUs pick other kernels), hence the k-of-n rule and a threshold far from both random play
    (``random_level``) and the solved level."""
    import time

    import gymnasium as gym

    def run(s: int) -> float:
        env = _StepCounter(gym.make(env_id))
        start = time.perf_counter()
        agent = call(exercise, fn, env, total_steps, s)
        seconds = time.perf_counter() - start
        if env.steps == 0:
            fail(exercise, f"{getattr(fn, '__name__', 'your function')} never stepped the environment it was given; "
                           "train on `env` (env.reset(seed=seed), then env.step(action))")
        if env.steps > total_steps + step_slack:
            fail(exercise, f"the loop took {env.steps} environment steps with seed {s}; the budget is total_steps = "
                           f"{total_steps}. Count the env.step calls and stop there")
        if agent is None or not callable(agent):
            fail(exercise, f"return the trained network (a torch module to call on a batch of observations), got "
                           f"{type(agent).__name__}")
        try:
            mean = mean_return(agent, env_id, sample=sample)
        except Exception as exc:
            fail(exercise, f"could not act greedily with what your function returned ({type(exc).__name__}: {exc}); "
                           "it should map a (1, obs_dim) float tensor to Q-values or an action distribution")
        print(f"  seed {s}: {'sampled' if sample else 'greedy'} mean return {mean:.1f} after {env.steps} steps "
              f"({seconds:.0f} s)")
        return mean

    ok, means = k_of_n(run, seeds, k=k, threshold=threshold)
    if ok:
        return means
    fail(exercise, f"the trained policy did not learn: {'sampled' if sample else 'greedy'} mean returns {[round(m, 1) for m in means]} over seeds "
                   f"{list(seeds)[:len(means)]}; {k} of them should reach {threshold:g} (random play scores about "
                   f"{random_level:g}). {hints}")
