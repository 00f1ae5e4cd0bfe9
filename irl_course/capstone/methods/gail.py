"""Chapter 11: GAIL on the meat-hook task, continuous (what the thesis could not run) and discretised (§8.3).

:func:`run_gail` trains the library's GAIL (:func:`irl_course.irl.gail.gail`, PPO by default) on the 10 expert
demonstrations in ``TCPMeatHookEnv`` and measures the final policy the way every chapter-11 method is measured
(:func:`irl_course.capstone.protocol.evaluate_paths`: success, Fréchet / DTW to the nearest demonstration, final
distance, path length, jerk, on the 20 unseen :func:`~irl_course.capstone.protocol.evaluation_starts`).

What the policy plays in, and why:

* **Fixed horizon, absorbing state.** The env terminates on success, so GAIL's default reward
  -log(1 - D) > 0 would be a survival bonus that pays for not reaching the hook, and log D < 0 a bonus for
  ending early that pays for reaching it whatever D learned. Training therefore runs under
  :class:`~irl_course.irl.wrappers.FixedHorizon` (T = 75, the thesis's clip): a successful episode is frozen
  at its terminal observation until step 75. The expert episodes (58-64 steps, all ending in success) are
  padded the same way (:func:`pad_absorbing`: the terminal observation repeated, the "stay" action), so D sees
  absorbing states on both sides, as in DAC (Kostrikov et al. 2019) - and episode length carries no signal.
* **Absorbing flag** (``absorbing_flag=True``, DAC's other half): an absorbing state repeats the terminal
  observation, so D cannot tell "arrived at the hook" from "hovering just short of it", and the expert's
  arrivals lie on the rim of the 2 cm success ball. :class:`AbsorbingFlag` appends one coordinate, 1 in the
  frozen steps after success and 0 elsewhere, to the policy's and D's observations (the padded expert steps get
  1 too), so that D can reward being in the absorbing state itself. The evaluation appends 0.
* **Continuous** (``variant="continuous"``): the policy acts in ``Box(-1, 1, (3,))``, scaled by 0.02 m
  (:class:`ScaledActions`), so the Gaussian policy's unit-scale defaults fit; expert actions are divided by
  0.02. The evaluation runs the unwrapped env with actions scaled back to metres.
* **Discrete** (``variant="discrete"``, thesis §8.3): :class:`DiscreteTCPActions` maps ``Discrete(7)``
  (+-x, +-y, +-z by 0.02 m, stay) or ``Discrete(27)`` (each axis in {-0.02, 0, +0.02} m) to the Box action.
  The expert is discretised by tracked replay (:func:`discretize_demonstrations`): each demonstration is
  replayed in the discrete env from its own start, at step t taking the discrete action nearest (Euclidean)
  to the step the demonstration asks from where the replay is, ``clip(path[t + 1] - P_t, -0.02, 0.02)``.
  Observations then belong to the discrete dynamics, and the rounding error does not accumulate; what is
  lost is what 7 or 27 directions cannot do (the thesis's "downsampling and rounding errors").

The reported policy is the last one (no selection on evaluation starts).

Measured results: the chapter's grid table (``irl_course/data/capstone_results.md``).
"""

from __future__ import annotations

import itertools
import time

import gymnasium as gym
import numpy as np

from irl_course.capstone.demonstrations import expert_paths
from irl_course.capstone.protocol import N_EVAL, evaluation_starts, measure_policy, ur5_rollout
from irl_course.robot.envs.meat_hook_env import ScaledActions, TCPMeatHookEnv, demonstrations_to_trajectories
from irl_course.robot.envs.meat_hook_task import MAX_STEPS, STEP_SIZE

VARIANTS = ("continuous", "discrete")
N_ACTIONS = (7, 27)

# gail() settings used by run_gail (overridable through **gail_kwargs): 8 copies x 150 steps (two 75-step
# episodes each) per iteration, the thesis's gamma, observations normalised (positions ~0.5 m, t/T ~1, but the
# differences that matter are centimetres), the reward scaled, a gradient penalty on D (it took Pendulum from
# 0 to 3 of 3 seeds, irl_course.irl.gail.HYPERPARAMETERS).
GAIL_DEFAULTS = dict(n_envs=8, n_steps=150, batch_size=300, n_epochs=10, gamma=0.99, gae_lambda=0.95, lr=3e-4,
                     d_steps=5, d_batch_size=256, grad_penalty=1.0, normalize_obs=True, normalize_reward=True)
CONTINUOUS_DEFAULTS = dict(log_std_init=-1.0)       # std 0.37 of the unit action: 7 mm per step to begin with
DEFAULT_STEPS = {"continuous": 300_000, "discrete": 300_000}


# -- action spaces ------------------------------------------------------------------------------------------
class AbsorbingFlag(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The observation of a :class:`~irl_course.irl.wrappers.FixedHorizon` env with one more coordinate: 1.0 in
    its absorbing steps (``info["absorbing"]``, after success), 0.0 at reset and in every live step."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        space = env.observation_space
        self.observation_space = gym.spaces.Box(np.append(space.low, 0.0).astype(np.float32),
                                                np.append(space.high, 1.0).astype(np.float32), dtype=np.float32)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return with_flag(obs, 0.0), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return with_flag(obs, float(info.get("absorbing", False))), reward, terminated, truncated, info


def with_flag(obs, flag: float) -> np.ndarray:
    """``obs`` (..., d) with ``flag`` appended as coordinate d (float32)."""
    obs = np.asarray(obs, dtype=np.float32)
    return np.concatenate([obs, np.full(obs.shape[:-1] + (1,), flag, dtype=np.float32)], axis=-1)


def discrete_action_table(n_actions: int = 7, step: float = STEP_SIZE) -> np.ndarray:
    """The moves (n_actions, 3), float32 metres. 7: +x, -x, +y, -y, +z, -z, stay (index 6);
    27: every (i, j, k) in {-1, 0, 1}^3 times ``step`` (stay is index 13)."""
    if n_actions == 7:
        table = np.vstack([np.array([s * e for e in np.eye(3) for s in (1.0, -1.0)]), np.zeros((1, 3))])
    elif n_actions == 27:
        table = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=3)))
    else:
        raise ValueError(f"n_actions must be one of {N_ACTIONS}, got {n_actions!r}")
    return (step * table + 0.0).astype(np.float32)          # + 0.0: no negative zeros


class DiscreteTCPActions(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """``Discrete(7)`` or ``Discrete(27)`` moves of 0.02 m per axis (:func:`discrete_action_table`) for the
    meat-hook env's ``Box(-0.02, 0.02, (3,))`` action. :meth:`nearest` maps Box actions to indices."""

    def __init__(self, env: gym.Env, n_actions: int = 7):
        gym.utils.RecordConstructorArgs.__init__(self, n_actions=n_actions)
        gym.ActionWrapper.__init__(self, env)
        space = env.action_space
        if not (isinstance(space, gym.spaces.Box) and space.shape == (3,)):
            raise TypeError(f"DiscreteTCPActions needs a Box action space of shape (3,), got {space}")
        self.table = discrete_action_table(n_actions, float(space.high[0]))
        self.stay = int(np.flatnonzero(~self.table.any(axis=1))[0])
        self.action_space = gym.spaces.Discrete(len(self.table))

    def action(self, action):
        i = int(action)
        if not 0 <= i < len(self.table):
            raise ValueError(f"action {action!r} outside {self.action_space}")
        return self.table[i].copy()

    def nearest(self, actions) -> np.ndarray:
        """Index of the nearest move (Euclidean) for each Box action (..., 3); ties go to the lower index."""
        a = np.asarray(actions, dtype=np.float64)
        d = np.linalg.norm(a[..., None, :] - self.table.astype(np.float64), axis=-1)
        return d.argmin(axis=-1).astype(np.int64)


# -- expert data ----------------------------------------------------------------------------------------------
def pad_absorbing(expert, horizon: int = MAX_STEPS, pad_action=None, *, flag: bool = False):
    """Every terminated episode shorter than ``horizon`` extended to ``horizon`` steps in its absorbing state:
    the terminal observation repeated, ``pad_action`` played (default: zeros of the action shape), reward 0 -
    what :class:`~irl_course.irl.wrappers.FixedHorizon` shows the policy after its own success. ``flag=True``
    appends :class:`AbsorbingFlag`'s coordinate: 1 on the repeated observations, 0 on the recorded ones."""
    from irl_course.irl.demonstrations import Trajectories

    obs, act, rew = [], [], []
    for i, start in enumerate(expert.obs_starts()):
        n, first = int(expert.lengths[i]), int(start) - i          # episode i's actions begin at start - i
        o = np.asarray(expert.observations[start:start + n + 1])
        a = np.asarray(expert.actions[first:first + n])
        r = np.zeros(n) if expert.rewards is None else np.asarray(expert.rewards[first:first + n])
        extra = horizon - n if bool(expert.terminated[i]) else 0
        if flag:
            o = with_flag(o, 0.0)
        if extra > 0:
            fill = np.zeros(a.shape[1:], dtype=a.dtype) if pad_action is None else np.asarray(pad_action, a.dtype)
            repeated = np.repeat(o[-1:], extra, axis=0)
            if flag:
                repeated[:, -1] = 1.0
            o = np.concatenate([o, repeated])
            a = np.concatenate([a, np.broadcast_to(fill, (extra, *a.shape[1:]))])
            r = np.concatenate([r, np.zeros(extra)])
        obs.append(o), act.append(a), rew.append(r)
    return Trajectories.from_episodes(obs, act, rew, [False] * len(obs))


def discretize_demonstrations(paths, viapoints=2, n_actions: int = 7, max_steps: int = MAX_STEPS):
    """The demonstrations replayed in ``DiscreteTCPActions(TCPMeatHookEnv)`` by tracked nearest-action replay
    (module docstring): ``Trajectories`` with int64 actions; after a path's last point the replay keeps
    aiming at it, until success or ``max_steps``. Also returns the replayed paths (P_0 .. P_end)."""
    from irl_course.irl.demonstrations import Trajectories

    env = DiscreteTCPActions(TCPMeatHookEnv(viapoints=viapoints, max_steps=max_steps), n_actions)
    base = env.unwrapped
    ws = base.task.workspace
    obs_l, act_l, rew_l, term_l, replayed = [], [], [], [], []
    for p in expert_paths() if paths is None else paths:
        p = np.asarray(p, dtype=float)
        obs, _ = env.reset(options={"start": ws.project(p[0])})
        o, a, r, pts, done, trunc = [obs], [], [], [base.tcp.copy()], False, False
        while not (done or trunc):
            target = p[min(base.steps + 1, len(p) - 1)]
            i = int(env.nearest(np.clip(target - base.tcp, -STEP_SIZE, STEP_SIZE)))
            obs, rew, done, trunc, _ = env.step(i)
            o.append(obs), a.append(i), r.append(rew), pts.append(base.tcp.copy())
        obs_l.append(np.stack(o)), act_l.append(np.array(a, dtype=np.int64)), rew_l.append(r), term_l.append(done)
        replayed.append(np.stack(pts))
    return Trajectories.from_episodes(obs_l, act_l, rew_l, term_l), replayed


def expert_for(variant: str, viapoints=2, n_actions: int = 7, *, absorbing: bool = True, absorbing_flag: bool = False):
    """The expert ``Trajectories`` in the action space of ``variant`` (padded with absorbing states unless
    ``absorbing=False``; with :class:`AbsorbingFlag`'s coordinate if ``absorbing_flag``)."""
    if absorbing_flag and not absorbing:
        raise ValueError("absorbing_flag=True marks the absorbing states: it needs absorbing=True")
    if variant == "continuous":
        raw = demonstrations_to_trajectories(expert_paths(), viapoints)
        from irl_course.irl.demonstrations import Trajectories
        expert = Trajectories(raw.observations, (np.asarray(raw.actions) / STEP_SIZE).astype(np.float32),
                              raw.lengths, raw.rewards, raw.terminated)
        pad = np.zeros(3, dtype=np.float32)
    elif variant == "discrete":
        expert, _ = discretize_demonstrations(None, viapoints, n_actions)
        pad = discrete_action_table(n_actions).any(axis=1).argmin()       # the "stay" move
    else:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    return pad_absorbing(expert, MAX_STEPS, pad, flag=absorbing_flag) if absorbing else expert


def make_env_factory(variant: str, viapoints=2, n_actions: int = 7, *, fixed_horizon: bool = True,
                     absorbing_flag: bool = False):
    """A zero-argument factory of the training env: the action wrapper of ``variant``, under
    ``FixedHorizon(75)`` unless ``fixed_horizon=False``, under :class:`AbsorbingFlag` if ``absorbing_flag``."""
    if absorbing_flag and not fixed_horizon:
        raise ValueError("absorbing_flag=True marks FixedHorizon's absorbing states: it needs fixed_horizon=True")
    from irl_course.irl.wrappers import FixedHorizon

    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")

    def factory():
        env = TCPMeatHookEnv(viapoints=viapoints)
        env = ScaledActions(env) if variant == "continuous" else DiscreteTCPActions(env, n_actions)
        env = FixedHorizon(env, MAX_STEPS) if fixed_horizon else env
        return AbsorbingFlag(env) if absorbing_flag else env
    return factory


# -- the experiment ---------------------------------------------------------------------------------------
def run_gail(viapoints=2, seed: int = 0, *, total_steps: int | None = None, variant: str = "continuous",
             n_actions: int = 27, n_eval: int = N_EVAL, progress: bool | None = False, absorbing: bool = True,
             absorbing_flag: bool = False, ur5: bool = False, **gail_kwargs) -> dict:
    """GAIL on the expert demonstrations, measured on ``n_eval`` unseen starts (the capstone's result dict:
    ``success_rate``, ``frechet``, ``dtw``, ``final_distance``, ``path_length``, ``jerk``, ``steps``,
    ``episodes``, ``train_seconds``, ``train_env_steps``, plus ``method``, ``variant``, ``viapoints``,
    ``seed`` and a ``diagnostics`` dict from the training history).

    ``variant``: ``"continuous"`` or ``"discrete"`` (``n_actions`` 27, the default, or 7: measured, the
    7-move replay of the demonstrations never reaches the hook in 75 steps, the 27-move one does in 7 of 10). ``total_steps``: env steps
    (default :data:`DEFAULT_STEPS`). ``absorbing=False`` trains without the fixed horizon and padding (the
    env's own termination at success; see the module docstring for why that is biased); ``absorbing_flag=True``
    marks the absorbing states in the observations (:class:`AbsorbingFlag`; its trials are the row
    "<variant>, absorbing flag"; a ``total_steps`` other than the default adds ", <k>k steps"). ``ur5=True`` also runs the trained policy, as it came from the TCP
    simulation, on the PyBullet UR5 from the same starts (:func:`~irl_course.capstone.protocol.ur5_rollout`:
    ``ur5_success_rate``, ``ur5_contact_rate``, ...; the grid's stage ``"ur5"``). Other keyword
    arguments go to :func:`~irl_course.irl.gail.gail` over :data:`GAIL_DEFAULTS`."""
    from irl_course.irl.gail import gail

    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    if variant == "discrete" and n_actions not in N_ACTIONS:
        raise ValueError(f"n_actions must be one of {N_ACTIONS}, got {n_actions!r}")
    total_steps = DEFAULT_STEPS[variant] if total_steps is None else int(total_steps)
    expert = expert_for(variant, viapoints, n_actions, absorbing=absorbing, absorbing_flag=absorbing_flag)
    factory = make_env_factory(variant, viapoints, n_actions, fixed_horizon=absorbing, absorbing_flag=absorbing_flag)
    live = (lambda obs: with_flag(obs, 0.0)) if absorbing_flag else (lambda obs: obs)   # evaluation: never absorbing
    kwargs = {**GAIL_DEFAULTS, **(CONTINUOUS_DEFAULTS if variant == "continuous" else {}), **gail_kwargs}
    kwargs.setdefault("device", "cpu")
    t0 = time.perf_counter()
    res = gail(factory, expert, total_steps=total_steps, seed=seed, progress=progress, **kwargs)
    seconds = time.perf_counter() - t0
    if variant == "continuous":
        def policy(obs):
            return STEP_SIZE * np.asarray(res.policy(live(obs), deterministic=True), dtype=np.float32)
    else:
        table = discrete_action_table(n_actions)

        def policy(obs):
            return table[int(res.policy(live(obs), deterministic=True))]

    starts = evaluation_starts(seed, n_eval, viapoints)
    out, paths = measure_policy(policy, starts, viapoints, return_paths=True)
    if ur5:
        t_ur5 = time.perf_counter()
        out.update(ur5_rollout(policy, starts, viapoints), ur5_seconds=time.perf_counter() - t_ur5)
    h = res.history
    k = max(1, len(h["steps"]) // 10)                              # the last tenth of the iterations
    label = variant + (", absorbing flag" if absorbing_flag else "")
    if total_steps != DEFAULT_STEPS[variant]:           # another budget is another row of the table
        label += f", {total_steps // 1000}k steps" if total_steps % 1000 == 0 else f", {total_steps} steps"
    out.update(method="gail", variant=label, viapoints=viapoints, seed=int(seed),
               train_seconds=float(res.train_seconds), wall_seconds=seconds, train_env_steps=int(res.env_steps),
               diagnostics={
                   "d_acc_expert_last": float(np.mean(h["d_acc_expert"][-k:])),
                   "d_acc_policy_last": float(np.mean(h["d_acc_policy"][-k:])),
                   "true_return_first": _nanmean(h["true_return"][:k]),
                   "true_return_last": _nanmean(h["true_return"][-k:]),
                   "gail_reward_last": float(np.mean(h["gail_reward"][-k:])),
                   "expert_true_return": float(np.mean([np.sum(r) for r in _episode_rewards(expert)])),
                   "curve_steps": np.asarray(h["steps"]).tolist(),
                   "curve_true_return": np.asarray(h["true_return"], dtype=float).tolist(),
                   "curve_d_acc_policy": np.asarray(h["d_acc_policy"], dtype=float).tolist(),
                   "eval_steps": np.asarray(h.get("eval_steps", []), dtype=float).tolist(),
                   "eval_returns": np.asarray(h.get("eval_mean", []), dtype=float).tolist(),
                   "final_points": [p[-1].tolist() for p in paths]})
    if variant == "discrete":
        out["n_actions"] = int(n_actions)
    return out


def _nanmean(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float("nan")


def _episode_rewards(expert):
    ends = np.cumsum(expert.lengths)
    return np.split(np.asarray(expert.rewards), ends[:-1])


__all__ = ["VARIANTS", "N_ACTIONS", "GAIL_DEFAULTS", "DEFAULT_STEPS", "ScaledActions", "AbsorbingFlag", "with_flag",
           "DiscreteTCPActions",
           "discrete_action_table", "pad_absorbing", "discretize_demonstrations", "expert_for",
           "make_env_factory", "run_gail"]
