"""What an optimal agent does under a meat-hook reward: a cross-entropy trajectory optimiser on the TCP model.

Chapter 11 asks two different questions of every reward ``w . phi`` (thesis Eq. 8.3) that an IRL method
proposes: is the reward right (does behaving optimally under it hang the meat the way the expert did?) and
can a deep RL solver find that behaviour (DDPG, as in the thesis's Algorithm 7). The thesis only ever asked
them together, through DDPG, so a failure could be the reward's or the solver's. The TCP simulation of the
meat-hook task is deterministic and known (the hanging point moves by the clipped action, kept inside the
workspace: :class:`~irl_course.robot.envs.meat_hook_env.MeatHookVectorEnv`), so the first question can be
answered by planning, without any learning.

The plan is a path of ``knots`` points visited in order. The hanging point moves towards the current
knot at full speed - each coordinate by at most 0.02 m a step, the action limit of Table 8.2 - and turns
to the next knot once it has reached it; after the last knot it stays put. This is the fastest way to
reduce the distance to a point under per-coordinate clipping, so paths through a few well-placed knots
are near-optimal for rewards made of distances (the demonstrations themselves are close to a few
straight pieces). The knots are found by the cross-entropy method (Rubinstein 1999; de Boer et al. 2005):

1. draw ``population`` knot sets from a Gaussian (mean, per-coordinate std);
2. roll every one out in the model, batched over starts x population, for the episode's T = 75 steps,
   scoring the discounted return ``sum_t gamma^t w . phi(s_{t+1})`` that the env pays - the episode ends,
   and the payments stop, at the success test (the env's ``terminated``);
3. refit the Gaussian to the best ``elite_frac`` of them (smoothed), and repeat for ``iterations``.

The search runs twice, from two starting guesses (:func:`initial_knots`: the straight line to the hook, and
the same line ending in a descent onto the tip from above), and the best knot set seen for each start is kept. The planner plans one path per start; as a policy for a new
start it is model-predictive control with the full horizon (it plans once, since the model is exact).
Everything is vectorised over starts x population; one plan for 20 starts (N = 2) takes a few seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from irl_course.robot.envs.meat_hook_task import STEP_SIZE, MeatHookTask


@dataclass
class Plan:
    """The planner's answer for S starts: ``knots`` (S, K, 3), ``actions`` (S, T, 3), ``paths`` (S, T + 1, 3)
    (positions after each step, held at the final point after success), ``returns`` (S,) under the
    reward planned for, ``success`` (S,) and ``steps`` (S,) (episode lengths: the success step, or T)."""

    knots: np.ndarray
    actions: np.ndarray
    paths: np.ndarray
    returns: np.ndarray
    success: np.ndarray
    steps: np.ndarray
    mu: np.ndarray

    def path(self, i: int) -> np.ndarray:
        """Start i's path P_0 .. P_end, cut at the end of its episode."""
        return self.paths[i, : int(self.steps[i]) + 1]


def rollout_knots(task: MeatHookTask, starts: np.ndarray, knots: np.ndarray, weights, gamma: float,
                  *, speed: str = "step", record: bool = False):
    """Follow knot paths in the TCP model. ``starts`` (B, 3), ``knots`` (B, K, 3) -> returns (B,), success (B,),
    steps (B,), and with ``record`` the actions (B, T, 3), positions (B, T + 1, 3) and discounted feature sums
    mu (B, N + 1) (else three Nones)."""
    B, K, _ = knots.shape
    w = task.check_weights(weights)
    w_obs = np.concatenate([w[1:], w[:1]])                        # [w_v, w_g], the observation's order
    p = np.array(starts, dtype=float)
    V = task.viapoints                                            # (N, 3)
    V2 = np.einsum("ij,ij->i", V, V)

    def viapoint_distances(q):         # ||q - v||^2 = |q|^2 - 2 q.v + |v|^2: one matrix product (BLAS)
        d2 = q @ (-2.0 * V.T)
        d2 += V2
        d2 += np.einsum("ij,ij->i", q, q)[:, None]
        return np.sqrt(np.maximum(d2, 0.0, out=d2), out=d2)

    dmin = viapoint_distances(p)
    armed = task.approach_armed(p, np.zeros(B, dtype=bool))
    k = np.zeros(B, dtype=np.int64)
    done = np.zeros(B, dtype=bool)
    ret = np.zeros(B)
    steps = np.full(B, task.max_steps, dtype=np.int64)
    rows = np.arange(B)
    acts = np.zeros((B, task.max_steps, 3)) if record else None
    path = np.repeat(p[:, None], task.max_steps + 1, axis=1) if record else None
    mu = np.zeros((B, task.n + 1)) if record else None
    for t in range(task.max_steps):
        target = knots[rows, k]
        a = target - p
        if speed == "step":                                       # 0.02 m straight towards the knot
            a *= np.minimum(1.0, STEP_SIZE / np.maximum(np.linalg.norm(a, axis=1), 1e-12))[:, None]
        else:                                                     # each coordinate clipped to 0.02 m
            np.clip(a, -STEP_SIZE, STEP_SIZE, out=a)
        a[done] = 0.0
        new = task.workspace.project(p + a)
        reached = np.all(np.abs(new - target) < 1e-9, axis=1)
        k = np.minimum(k + reached, K - 1)                        # on to the next knot
        np.minimum(dmin, viapoint_distances(new), out=dmin)  # running minima (Table 8.2)
        d_goal = task.goal_distance(new)
        r = dmin @ w_obs[:-1] + d_goal * w_obs[-1]                 # Eq. 8.3 of the state entered
        ret += np.where(done, 0.0, gamma**t * r)
        armed = task.approach_armed(new, armed)
        success = ~done & task.is_success(p, new, armed, d_goal)
        steps[success] = t + 1
        if record:
            live = np.where(done, 0.0, gamma**t)[:, None]
            mu[:, 0:1] += live * d_goal[:, None]                   # phi = [d_g, d_v] (Eq. 8.3)
            mu[:, 1:] += live * dmin
            acts[:, t] = np.where(done[:, None], 0.0, new - p)
            path[:, t + 1] = np.where(done[:, None], p, new)
        p = np.where(done[:, None], p, new)
        done |= success
        if done.all():
            break
    if record:
        for i in np.flatnonzero(done):                              # hold the final point after success
            path[i, steps[i] + 1:] = path[i, steps[i]]
    return ret, done, steps, acts, path, mu


APPROACH_ABOVE = 0.04   # the "from above" starting guess ends 4 cm over the tip, then on the tip


def initial_knots(task: MeatHookTask, starts: np.ndarray, knots: int, kind: str) -> np.ndarray:
    """Starting means (S, K, 3) of the search. ``"line"``: K knots evenly on the straight line start -> goal.
    ``"from_above"``: K - 1 knots evenly on the line to 4 cm above the goal, then the goal - a guess that
    already meets the env's success test (come down onto the tip from above), which the straight line,
    arriving from the side, does not. The planner knows the env's termination rule as it knows its dynamics."""
    if kind == "line":
        frac = np.arange(1, knots + 1) / knots
        return starts[:, None] + frac[None, :, None] * (task.goal - starts)[:, None]
    if kind == "from_above":
        above = task.goal + [0.0, 0.0, APPROACH_ABOVE]
        if knots < 2:
            return np.repeat(task.goal[None, None], len(starts), axis=0)
        frac = np.arange(1, knots) / (knots - 1)
        line = starts[:, None] + frac[None, :, None] * (above - starts)[:, None]
        return np.concatenate([line, np.repeat(task.goal[None, None], len(starts), axis=0)], axis=1)
    raise ValueError(f"kind must be 'line' or 'from_above', got {kind!r}")


def cem_search(task: MeatHookTask, starts: np.ndarray, mean: np.ndarray, w: np.ndarray, gamma: float, *,
               population: int, iterations: int, n_elite: int, init_std: float, smoothing: float, speed: str,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Steps 1-3 of the module docstring from the knot means ``mean`` (S, K, 3): the best knots (S, K, 3) seen
    for each start and their returns (S,)."""
    S, K, _ = mean.shape
    std = np.full((S, K, 3), float(init_std))
    best_knots, best_ret = mean.copy(), np.full(S, -np.inf)
    rep_starts = np.repeat(starts, population, axis=0)
    for _ in range(iterations):
        samples = mean[:, None] + std[:, None] * rng.standard_normal((S, population, K, 3))   # step 1
        samples[:, 0] = mean                                                                 # keep the mean
        ret, *_ = rollout_knots(task, rep_starts, samples.reshape(S * population, K, 3), w, gamma,
                                speed=speed)                                                 # step 2
        ret = ret.reshape(S, population)
        order = np.argsort(-ret, axis=1)[:, :n_elite]
        elite = np.take_along_axis(samples, order[:, :, None, None], axis=1)                # (S, E, K, 3)
        top = ret[np.arange(S), order[:, 0]]
        better = top > best_ret
        best_ret[better] = top[better]
        best_knots[better] = elite[better, 0]
        mean = smoothing * mean + (1 - smoothing) * elite.mean(axis=1)                      # step 3
        std = smoothing * std + (1 - smoothing) * elite.std(axis=1) + 1e-4
    return best_knots, best_ret


def plan_paths(task: MeatHookTask, starts, weights, *, gamma: float = 0.99, knots: int = 4,
               population: int = 128, iterations: int = 30, elite_frac: float = 0.1, init_std: float = 0.25,
               smoothing: float = 0.5, speed: str = "step", inits=("line", "from_above"), seed: int = 0) -> Plan:
    """Cross-entropy search for the knot path that maximises the discounted return of ``weights`` from each
    start (see the module docstring). ``starts``: (S, 3) or (3,), inside the workspace. One search runs from
    each starting guess in ``inits`` (:func:`initial_knots`, ``init_std`` metres of spread per coordinate) and
    each start keeps the better answer: the search is local, and from the straight line alone it can settle
    2-3 cm beside the tip, where coming down from above would pay more (a failure mode found in review)."""
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    if starts.ndim != 2 or starts.shape[1] != 3:
        raise ValueError(f"starts must be (S, 3) points in metres, got shape {starts.shape}")
    if not np.all(np.isfinite(starts)) or not np.all(task.workspace.contains(starts)):
        raise ValueError("every start must be a finite point inside the workspace (the env refuses others)")
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {gamma}")
    for name, value, low in (("knots", knots, 1), ("population", population, 2), ("iterations", iterations, 1)):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    if speed not in ("step", "box"):
        raise ValueError(f"speed must be 'step' (0.02 m a step, the TCP step of the thesis) or 'box' (every "
                         f"coordinate up to 0.02 m, the action box), got {speed!r}")
    if not 0.0 < elite_frac <= 0.5:
        raise ValueError(f"elite_frac must be in (0, 0.5], got {elite_frac}")
    if not init_std > 0.0 or not 0.0 <= smoothing < 1.0:
        raise ValueError(f"init_std must be > 0 (metres) and smoothing in [0, 1) (1 would never move the search); "
                         f"got init_std={init_std}, smoothing={smoothing}")
    if isinstance(inits, str) or not inits:
        raise ValueError(f"inits must be a non-empty sequence of 'line' / 'from_above', got {inits!r}")
    w = task.check_weights(weights)
    rng = np.random.default_rng(seed)
    S, K, n_elite = len(starts), int(knots), max(2, int(round(elite_frac * population)))
    best_knots, best_ret = None, np.full(S, -np.inf)
    for kind in inits:
        found, ret = cem_search(task, starts, initial_knots(task, starts, K, kind), w, gamma, population=population,
                                iterations=iterations, n_elite=n_elite, init_std=init_std, smoothing=smoothing,
                                speed=speed, rng=rng)
        if best_knots is None:
            best_knots, best_ret = found, ret
        else:
            better = ret > best_ret
            best_knots[better], best_ret[better] = found[better], ret[better]
    ret, success, steps, acts, path, mu = rollout_knots(task, starts, best_knots, w, gamma, speed=speed, record=True)
    return Plan(best_knots, acts, path, ret, success, steps, mu)


__all__ = ["Plan", "rollout_knots", "initial_knots", "cem_search", "plan_paths"]
