"""The meat-hook task (thesis §4.6 use case 1, §6, §8.2): carry a piece of meat from the table edge to a hook.

The DMRI use case 1: a UR5 picks a piece of meat at a known place on the edge of the aluminium table and hangs
it on a static hook of the "Christmas tree". The thesis learned only the trajectory, from 10 VIVE-recorded
human demonstrations (Fig. 6.7), with the observations and actions of its Table 8.2 and a reward linear in
distances (Eq. 8.3). The environment is split as chapter 10's Sim / Robot / Task / Env
(:mod:`~irl_course.robot.envs.core`, after panda-gym's ``envs/core.py``), one module each:

* this module, :class:`MeatHookTask` - viapoints, goal, start distribution, observation, reward and
  success test, with no robot and no simulator;
* :mod:`~irl_course.robot.envs.meat_hook_env` - :class:`MeatHookEnv` joins a task and a robot;
  ``TCPMeatHookEnv`` (``irl_course/MeatHook-v0``) drives the TCP simulation (§7.3) and
  ``MeatHookVectorEnv`` steps many of them in one numpy call (its vector entry point);
* :mod:`~irl_course.robot.envs.meat_hook_ur5` - the PyBullet UR5 carrying the meat
  (``irl_course/UR5MeatHook-v0``).

Units: metres, robot base frame (z up, table top z = 0). The point the agent moves, ``P_t``, is the meat's
hanging point (where the VIVE tracker sat on the meat in the demonstrations, §6.1): in the TCP simulation
it is the TCP itself; on the UR5 it is the tool centre point of the meat "tool", 3 cm below the flange.

**Observation** (float32, length N + 5; thesis Table 8.2 plus one entry)::

    [ P_t (3) | d_v,1 .. d_v,N | d_g | t / T ]

* ``d_v,i = min over tau <= t of ||P_tau - v_i||`` - the running minimum distance to viapoint i (P_0
  included), non-increasing along an episode;
* ``d_g = ||P_t - G||`` - the distance to the goal G, the tip of the goal hook;
* ``t / T`` - the fraction of the episode used (T = 75). Why it is there: d_v is a running minimum, a
  function of the whole path so far, so (P_t, d_g) alone is not a Markov state; with d_v in the
  observation the dynamics are Markov again - (P, d_v) and the action give the next (P, d_v) - but the
  reward keeps paying ``w_v . d_v`` at every remaining step and the episode is cut at T, so what a state
  is worth, and which action is best, depends on how many steps are left. The function ``_time_matters`` of :mod:`~irl_course.robot.envs.meat_hook_env` shows it
  (``python -m irl_course.robot.envs.meat_hook_env``): from the same (P, d_v, d_g), going straight to the
  hook has one return-to-go with 65 steps left and another with 15 left, and under a reward that weighs a
  detour viapoint more, the straight route and the detour swap ranks. So a policy of (P, d_v, d_g) alone
  cannot be optimal at every t; with t / T it can (Pardo et al. 2018, "Time limits in reinforcement learning", argue the same for
  time limits in general).

The Box bounds are exact where that is cheap and safe elsewhere: P_t inside the workspace's bounding box;
``0 <= d_v,i <= ||v_i - shoulder|| + reach`` and ``0 <= d_g <= ||G - shoulder|| + reach`` (triangle
inequality: P_t stays within ``reach`` of the shoulder); ``0 <= t / T <= 1``.

**Action**: a relative move of the hanging point in ``Box(-0.02, 0.02, (3,))`` m (Table 8.2); values
outside are clipped, NaN or infinite values raise ``ValueError``. The target is kept inside the workspace
(``info["clipped"]``).

**Reward** (Eq. 8.3): ``r_{t+1} = w . phi(s_{t+1})`` with ``phi = [d_g, d_v,1, .., d_v,N]``
(:func:`meat_hook_features`) of the observation after the move (the state entered), so an episode's
return sums phi(s_1) .. phi(s_T) - not s_0 .. s_{T-1} as ``continuous_irl.expert_feature_expectations``
does, nor s_0 .. s_T as ``features.feature_expectations``. :func:`meat_hook_feature_expectations` sums
the states this env pays for, so that the discounted return under ``w`` equals ``w . mu`` on the same
episodes (tested; with ``contact_penalty = 0``). The default weights are the thesis's
hand-made RL baseline, ``w = -1`` everywhere: ``r = -(d_g + sum_i d_v,i)``. The sign: distances are
positive and good trajectories make them small, so useful weights are negative - as the thesis's learned
weights are (Appendix B: all of them in [-0.99, -0.01]). Any other ``weights`` (length N + 1) give the
reward an IRL step proposes.

**Success** (terminated): the hanging point reaches the hook tip from above: it came down onto the
tip through the approach cylinder, the vertical cylinder of radius 2 cm about the tip's vertical axis
(``APPROACH_RADIUS``) from 1 cm under the tip (``BELOW_TOLERANCE``) upwards. At step t, with P_{t-1} the
previous position, P_t the new one and G the tip, all of

1. ``||P_t - G|| <= 0.02`` m;
2. ``P_{t-1,z} > G_z`` - the step started above the tip's height;
3. ``P_{t-1,z} - P_{t,z} >= 0.002`` m - the step went down;
4. ``P_{t,z} >= G_z - 0.01`` m - it did not end under the hook;
5. armed: in one sentence, at some step tau <= t the point was inside the approach cylinder at least
   3 cm above the tip (``P_{tau,z} >= G_z + APPROACH_ARM_HEIGHT``) and it has not left the cylinder since
   (horizontally within 2 cm of G and no lower than ``G_z - 0.01`` at every step tau..t).

Rule 5 is what makes it "from above": without it a one-step test is gamed by rising from under the tip
to 1 mm above it and stepping down 2.5 mm, or by moving level at tip height + 3 mm from the side and
dipping on the last step - and on the UR5 the meat's collision with the goal hook is switched off, so the
physics does not stop either. The demonstrations come down the last ``approach_m`` = 5 cm vertically onto
the hook (:mod:`~irl_course.capstone.demonstrations`); measured on the shipped ones, they enter the
cylinder 3.8-5.3 cm above the tip, so the arming height is 3 cm (8 mm under the lowest entry). The flag
is kept in the env (``armed``, set from P_0 at ``reset()``); it is a function of the path so far, like
d_v, and is not in the observation (:meth:`MeatHookTask.approach_armed`, :meth:`MeatHookTask.is_success`).
**Truncated** after T = 75 steps (the thesis clipped its trajectories to 75 timesteps, §8.2; the
shipped demonstrations need 58-64 steps of 0.02 m).

**Start**: near the table edge, drawn with the env's RNG from the spread of the human starts: a normal
distribution with the mean and covariance of the demonstrations' first points (:class:`StartSpread`),
truncated at 2.5 standard deviations (measured on the shipped demonstrations: mean (0.027, 0.795, 0.086) m,
standard deviations (14, 16, 2) mm along x, y, z). ``reset(options={"start": p})`` sets it.

**Viapoints** (§8.2), ``viapoints=``:

* ``2``: v_1 the table edge (5 cm above the thesis's start, where the meat leaves the table), v_2 the top of
  the hook (5 cm above its tip, where the meat is lowered from);
* ``4``: those two, v_3 a point floating between table and tree (the midpoint of v_1 and v_2, 12 cm
  higher), v_4 a distraction point raised above the table, away from every demonstration;
* ``100``: 10 points drawn uniformly (without replacement, seed :data:`VIAPOINT_SEED`) from each of the 10
  expert demonstrations;

The two things the task takes from the demonstrations - the human start spread and the N = 100
viapoints - are stored in ``irl_course/data/meat_hook_task.json`` (written with the demonstrations by
``python -m benchmarks.make_meat_hook_demos``; a test checks that they still follow from them), so the
environment reads a small data file and never runs the expert-data pipeline.
* or an explicit (N, 3) array.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable, Sequence

import gymnasium as gym
import numpy as np

from irl_course.robot import vive
from irl_course.robot.envs.core import Workspace
from irl_course.robot.envs.ur5_kinematics import SHOULDER

# -- the task's constants --------------------------------------------------------------------------------
STEP_SIZE = 0.02            # Table 8.2: a in [-0.02, 0.02]^3 m
MAX_STEPS = 75              # §8.2: trajectories clipped to 75 timesteps
GOAL = vive.EXPERT_GOAL.copy()      # the hook tip (thesis §7.2.2 goal, Fig. 7.4), m
NOMINAL_START = vive.EXPERT_START.copy()
SUCCESS_RADIUS = 0.02       # the hanging point within 2 cm of the hook tip ...
DESCENT_MIN = 0.002         # ... the last step lowered it by at least 2 mm ...
BELOW_TOLERANCE = 0.01      # ... and it is at most 1 cm below the tip ...
APPROACH_RADIUS = 0.02      # ... having come down the vertical cylinder of this radius about the tip ...
APPROACH_ARM_HEIGHT = 0.03  # ... from at least this far above it (the demos descend the last 5 cm)
APPROACH_HEIGHT = 0.05      # "top of the hook": where the meat is lowered onto the tip from
TABLE_EDGE_LIFT = 0.05      # the table-edge viapoint: the meat lifted 5 cm off the table
MIDWAY_LIFT = 0.12          # the floating viapoint: 12 cm above the midpoint of the two above
DISTRACTION = np.array([0.35, 0.35, 0.50])  # above the table, on the far side from the path
VIAPOINT_SEED = 2019        # the N = 100 draw
VIAPOINTS_PER_DEMO = 10
START_TRUNCATION = 2.5      # starts within 2.5 standard deviations of the human mean
# The UR5 (tool pointing down) reaches every human start; 0.84 m from the shoulder includes them all.
WORKSPACE = Workspace(reach=0.84)
TASK_DATA_PATH = Path(__file__).resolve().parents[2] / "data" / "meat_hook_task.json"


# -- what the task takes from the demonstrations (a data file, not the pipeline) -------------------------
@lru_cache(maxsize=4)
def _task_data(path: str = str(TASK_DATA_PATH)) -> dict:
    """The human starts (k, 3) and the N = 100 viapoints (100, 3) of the shipped demonstrations, read from
    ``meat_hook_task.json`` and checked (metres, base frame)."""
    try:
        raw = json.loads(Path(path).read_text(encoding="utf-8"))
        data = {k: np.array(raw[k], dtype=float) for k in ("human_starts", "viapoints_100")}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a meat-hook task file ({type(exc).__name__}: {exc}); regenerate it with "
                         "python -m benchmarks.make_meat_hook_demos") from None
    for key, rows in (("human_starts", None), ("viapoints_100", 100)):
        a = data[key]
        if a.ndim != 2 or a.shape[1] != 3 or (rows and len(a) != rows) or len(a) < 2 or not np.all(np.isfinite(a)):
            raise ValueError(f"{path}: {key} must be a finite ({rows or 'k'}, 3) array in metres, got shape {a.shape}")
        if np.abs(a).max() > 2.0:
            raise ValueError(f"{path}: {key} has a coordinate of {np.abs(a).max():.3g}: metres in the base frame expected")
        a.setflags(write=False)
    return data


def human_starts() -> np.ndarray:
    """The demonstrations' first points (k, 3), read-only: the start spread is fitted to them."""
    return _task_data()["human_starts"]


def task_data_from(demonstrations) -> dict:
    """What ``meat_hook_task.json`` holds, computed from demonstrations (T_i, 3): ``human_starts`` and
    ``viapoints_100`` as lists (what the writer stores, and what the consistency test compares)."""
    demos = [np.asarray(d, dtype=float) for d in demonstrations]
    return {"human_starts": np.stack([d[0] for d in demos]).tolist(),
            "viapoints_100": _draw_viapoints(demos).tolist()}


def _draw_viapoints(demos) -> np.ndarray:
    """N = 100: 10 points drawn uniformly without replacement (seed ``VIAPOINT_SEED``) from each of 10 demos."""
    if len(demos) != 10:
        raise ValueError(f"viapoints=100 takes {VIAPOINTS_PER_DEMO} points from each of 10 demonstrations "
                         f"(thesis §8.2); got {len(demos)} demonstrations")
    rng = np.random.default_rng(VIAPOINT_SEED)
    picks = []
    for i, d in enumerate(demos):
        if d.ndim != 2 or d.shape[1] != 3 or len(d) < VIAPOINTS_PER_DEMO:
            raise ValueError(f"demonstration {i} must be a (T, 3) path with T >= {VIAPOINTS_PER_DEMO}, "
                             f"got shape {d.shape}")
        picks.append(d[np.sort(rng.choice(len(d), VIAPOINTS_PER_DEMO, replace=False))])
    return np.concatenate(picks)


# -- viapoints, features, weights (§8.2, Table 8.2, Eq. 8.3) ---------------------------------------------
def viapoint_set(viapoints=2, *, demonstrations: Sequence | None = None, goal=GOAL,
                 start=NOMINAL_START) -> np.ndarray:
    """The viapoints v_1..v_N (N, 3) of §8.2 for ``viapoints`` = 2, 4 or 100, or an explicit (N, 3) array
    (returned as a float copy). N = 100 draws from ``demonstrations`` (default: the shipped draw of ``meat_hook_task.json``)."""
    if isinstance(viapoints, (int, np.integer)) and not isinstance(viapoints, bool):
        goal, start = np.asarray(goal, dtype=float), np.asarray(start, dtype=float)
        table_edge = start + [0.0, 0.0, TABLE_EDGE_LIFT]
        hook_top = goal + [0.0, 0.0, APPROACH_HEIGHT]
        if viapoints == 2:
            return np.stack([table_edge, hook_top])
        if viapoints == 4:
            floating = (table_edge + hook_top) / 2 + [0.0, 0.0, MIDWAY_LIFT]
            return np.stack([table_edge, hook_top, floating, DISTRACTION])
        if viapoints == 100:
            if demonstrations is None:
                return _task_data()["viapoints_100"].copy()
            return _draw_viapoints([np.asarray(d, dtype=float) for d in demonstrations])
        raise ValueError(f"viapoints must be 2, 4 or 100 (the sets of thesis §8.2) or an (N, 3) array of points "
                         f"in metres, got {viapoints}")
    v = np.array(viapoints, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 1 or not np.all(np.isfinite(v)):
        raise ValueError(f"viapoints must be 2, 4 or 100 or an (N, 3) array of finite points in metres, N >= 1; "
                         f"got an array of shape {v.shape}")
    return v



def meat_hook_features(obs, n_viapoints: int) -> np.ndarray:
    """phi(s) = [d_g, d_v,1, .., d_v,N] of Eq. 8.3 from observations (..., N + 5): shape (..., N + 1), the
    observation's dtype. The reward of the env is ``w . phi`` of the observation after each step."""
    obs = np.asarray(obs)
    n = int(n_viapoints)
    if obs.shape[-1:] != (n + 5,):
        raise ValueError(f"meat-hook observations with {n} viapoints have {n + 5} entries "
                         f"[P (3), d_v ({n}), d_g, t/T], got shape {obs.shape}")
    return np.concatenate([obs[..., 3 + n:4 + n], obs[..., 3:3 + n]], axis=-1)


def meat_hook_feature_map(n_viapoints: int) -> Callable[[np.ndarray], np.ndarray]:
    """:func:`meat_hook_features` as the one-argument feature map the IRL code takes (``phi.n_features``)."""
    def phi(observations):
        return meat_hook_features(observations, n_viapoints)

    phi.n_features = int(n_viapoints) + 1
    return phi


def meat_hook_feature_expectations(trajectories, n_viapoints: int, gamma: float) -> np.ndarray:
    """mu = 1/m sum_i sum_{t=1}^{T_i} gamma^(t-1) phi(s_t^(i)), shape (N + 1,), float64: the feature
    expectations whose ``w @ mu`` is the meat-hook env's discounted return under the reward ``w @ phi``.

    The env pays ``r_{t+1} = w . phi(s_{t+1})`` for the state entered (module docstring), so the return
    G_0 = sum_{t=0}^{T-1} gamma^t r_t sums phi(s_1) .. phi(s_T) - s_0 not at all and the last state s_T
    always, whether the episode ended by success or by truncation. ``features.feature_expectations`` (s_0
    .. s_T) and ``continuous_irl.expert_feature_expectations`` (s_0 .. s_{T-1}) use other conventions and
    give a w . mu that is not this env's return. ``trajectories``: a
    :class:`~irl_course.irl.demonstrations.Trajectories` of this env's observations (e.g.
    :func:`demonstrations_to_trajectories`); with ``contact_penalty > 0`` the return is lower by the penalties."""
    from irl_course.irl.demonstrations import Trajectories

    if not isinstance(trajectories, Trajectories):
        raise TypeError(f"trajectories must be a Trajectories, got {type(trajectories).__name__}")
    gamma = float(gamma)
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    t = trajectories.time_steps()
    entered = t > 0                                                 # s_1 .. s_T of every episode
    phi = meat_hook_features(trajectories.observations[entered], n_viapoints).astype(float)
    return (gamma ** (t[entered] - 1)) @ phi / trajectories.n_episodes


def baseline_weights(n_viapoints: int) -> np.ndarray:
    """The thesis's hand-made RL reward, -(d_g + sum d_v): w = -1 for the goal and every viapoint."""
    return -np.ones(int(n_viapoints) + 1)


# -- the start distribution ------------------------------------------------------------------------------
@dataclass(frozen=True)
class StartSpread:
    """A normal distribution of start points fitted to the human starts (mean, covariance, in m)."""

    mean: np.ndarray
    cov: np.ndarray

    @classmethod
    def of(cls, points) -> "StartSpread":
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
            raise ValueError(f"need at least 2 start points (k, 3) to measure a spread, got shape {p.shape}")
        return cls(p.mean(axis=0), np.cov(p.T) + 1e-10 * np.eye(3))

    def __post_init__(self):
        object.__setattr__(self, "chol", np.linalg.cholesky(self.cov))   # cov = L L^T

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.diag(self.cov))

    def sample(self, rng: np.random.Generator, workspace: Workspace) -> np.ndarray:
        """One start: mean + L z with z ~ N(0, I) redrawn until |z| <= 2.5 and the point is in the workspace."""
        L = self.chol
        for _ in range(100):
            z = rng.standard_normal(3)
            if z @ z <= START_TRUNCATION**2:
                p = self.mean + L @ z
                if workspace.contains(p):
                    return p
        return workspace.project(self.mean)


@lru_cache(maxsize=1)
def _human_start_spread() -> StartSpread:
    return StartSpread.of(human_starts())



# -- the task --------------------------------------------------------------------------------------------
class MeatHookTask:
    """Viapoints, goal, start distribution, reward weights and success test of the meat-hook task.

    ``viapoints``: 2, 4, 100 or an (N, 3) array (see the module docstring); ``weights``: None for the
    baseline -1's or N + 1 numbers (goal first); ``demonstrations``: the paths the N = 100 viapoints and
    the start spread come from (default: the expert's); ``random_start``: False starts at the spread's mean.
    """

    def __init__(self, viapoints=2, *, weights=None, goal=GOAL, demonstrations: Sequence | None = None,
                 random_start: bool = True, workspace: Workspace = WORKSPACE, max_steps: int = MAX_STEPS):
        self.workspace = workspace
        self.goal = self.check_point(goal, "goal")
        self._goal_xyz = tuple(float(c) for c in self.goal)
        self.viapoints = viapoint_set(viapoints, demonstrations=demonstrations, goal=self.goal)
        self.n = len(self.viapoints)
        self.weights = self.check_weights(weights)
        self.spread = (_human_start_spread() if demonstrations is None
                       else StartSpread.of(np.stack([np.asarray(d, dtype=float)[0] for d in demonstrations])))
        self.random_start = bool(random_start)
        if int(max_steps) < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        self.max_steps = int(max_steps)
        # phi = [d_g, d_v] (Eq. 8.3) sits in the observation as [d_v, d_g]: w in that order
        self.obs_weights = np.concatenate([self.weights[1:], self.weights[:1]])

    def check_weights(self, weights) -> np.ndarray:
        if weights is None:
            return baseline_weights(self.n)
        w = np.array(weights, dtype=float).reshape(-1) if np.ndim(weights) else np.array([weights], dtype=float)
        if w.shape != (self.n + 1,) or not np.all(np.isfinite(w)):
            raise ValueError(f"weights must be {self.n + 1} finite numbers, [w_goal, w_v1 .. w_v{self.n}] "
                             f"(Eq. 8.3), got shape {np.shape(weights)}")
        return w

    def check_point(self, p, what: str) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"the {what} must be 3 finite numbers (metres), got {p!r}")
        if not self.workspace.contains(p):
            raise ValueError(f"the {what} {np.round(p, 4).tolist()} is unreachable: outside the workspace (within "
                             f"{self.workspace.reach} m of the shoulder {SHOULDER.tolist()}, z >= "
                             f"{self.workspace.z_min} m, at least {self.workspace.r_min} m from the base axis)")
        return p.copy()

    def sample_start(self, rng: np.random.Generator, options: dict | None = None) -> np.ndarray:
        start = (options or {}).get("start")
        if start is None:
            start = self.spread.sample(rng, self.workspace) if self.random_start else self.spread.mean
        return self.check_point(start, "start")

    # -- spaces ------------------------------------------------------------------------------------------
    def observation_space(self) -> gym.spaces.Box:
        ws = self.workspace
        r = ws.reach
        low = np.concatenate([[SHOULDER[0] - r, SHOULDER[1] - r, ws.z_min], np.zeros(self.n + 2)])
        top = min(ws.z_max, SHOULDER[2] + r)
        far = np.linalg.norm(np.vstack([self.viapoints, self.goal]) - SHOULDER, axis=1) + r
        high = np.concatenate([[SHOULDER[0] + r, SHOULDER[1] + r, top], far, [1.0]])
        return gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    @staticmethod
    def action_space() -> gym.spaces.Box:
        return gym.spaces.Box(-STEP_SIZE, STEP_SIZE, shape=(3,), dtype=np.float32)

    # -- state pieces, vectorised over leading axes ------------------------------------------------------
    def viapoint_distances(self, p) -> np.ndarray:
        """||p - v_i|| for every viapoint, shape (..., N), for positions p (..., 3)."""
        p = np.asarray(p, dtype=float)
        d2 = np.zeros(p.shape[:-1] + (self.n,))
        for k in range(3):  # coordinate by coordinate: no (..., N, 3) temporary, 2x faster for batches
            dk = np.subtract.outer(p[..., k], self.viapoints[:, k])
            dk *= dk
            d2 += dk
        return np.sqrt(d2, out=d2)

    def goal_distance(self, p) -> np.ndarray:
        """d_g = ||p - G|| for positions p (..., 3), shape (...,)."""
        return np.linalg.norm(np.asarray(p, dtype=float) - self.goal, axis=-1)

    # Each method below has a one-point branch in plain floats for the single env's step (the same
    # arithmetic in the same order, so the same bits as the vectorised branch; 3-10x faster on one point).
    def observe(self, p, dmin, t, d_goal=None) -> np.ndarray:
        """The observation (..., N + 5) float32 of positions p (..., 3), running minima (..., N), steps t
        (``d_goal``: :meth:`goal_distance` of p, if the caller has it already)."""
        n = self.n
        if isinstance(p, np.ndarray) and p.ndim == 1 and d_goal is not None and isinstance(t, int):
            obs = np.empty(n + 5, dtype=np.float32)
            obs[:3] = p
            obs[3:3 + n] = dmin
            obs[3 + n] = d_goal
            obs[4 + n] = t / self.max_steps
            return obs
        p = np.asarray(p, dtype=float)
        obs = np.empty(p.shape[:-1] + (n + 5,), dtype=np.float32)
        obs[..., :3] = p
        obs[..., 3:3 + n] = dmin
        obs[..., 3 + n] = self.goal_distance(p) if d_goal is None else d_goal
        obs[..., 4 + n] = np.asarray(t) / self.max_steps
        return obs

    def reward(self, obs) -> np.ndarray:
        """w . phi(obs) (Eq. 8.3), float64, vectorised: the observation holds [d_v, d_g] side by side, so
        the dot product runs over that slice with the weights reordered to match."""
        return np.asarray(obs)[..., 3:4 + self.n].dot(self.obs_weights)

    def approach_armed(self, p, armed):
        """The success test's rule 5 (module docstring), one step on: the flag after the point reaches p
        (..., 3), given the flag before (``armed``; False before P_0). True if p is inside the approach
        cylinder (within ``APPROACH_RADIUS`` of the tip's vertical axis, no lower than ``BELOW_TOLERANCE``
        under the tip) and either ``armed`` or p is at least ``APPROACH_ARM_HEIGHT`` above the tip."""
        gx, gy, gz = self._goal_xyz
        if isinstance(p, np.ndarray) and p.ndim == 1:
            x, y, z = p.tolist()
            dx, dy = x - gx, y - gy
            return (dx * dx + dy * dy <= APPROACH_RADIUS**2 and z >= gz - BELOW_TOLERANCE
                    and (bool(armed) or z >= gz + APPROACH_ARM_HEIGHT))
        p = np.asarray(p, dtype=float)
        dx, dy, z = p[..., 0] - gx, p[..., 1] - gy, p[..., 2]
        inside = (dx * dx + dy * dy <= APPROACH_RADIUS**2) & (z >= gz - BELOW_TOLERANCE)
        return inside & (armed | (z >= gz + APPROACH_ARM_HEIGHT))

    def is_success(self, prev, p, armed, d_goal=None):
        """The from-above success test of the module docstring for one step prev -> p (..., 3), where
        ``armed`` is :meth:`approach_armed` after the step (vectorised; ``d_goal``: :meth:`goal_distance`
        of p, if the caller has it already)."""
        gz = self._goal_xyz[2]
        if isinstance(p, np.ndarray) and p.ndim == 1 and d_goal is not None:
            prev_z, z = float(prev[2]), float(p[2])
            return (bool(armed) and d_goal <= SUCCESS_RADIUS and prev_z > gz and prev_z - z >= DESCENT_MIN
                    and z >= gz - BELOW_TOLERANCE)
        prev, p = np.asarray(prev, dtype=float), np.asarray(p, dtype=float)
        d_goal = self.goal_distance(p) if d_goal is None else d_goal
        prev_z, z = prev[..., 2], p[..., 2]
        return (armed & (d_goal <= SUCCESS_RADIUS) & (prev_z > gz)
                & (prev_z - z >= DESCENT_MIN) & (z >= gz - BELOW_TOLERANCE))

    def success_along(self, path) -> np.ndarray:
        """The success test at every step of a path (T + 1, 3) of positions P_0..P_T, shape (T,): what an
        env that visits them reports as ``terminated`` (the first True ends its episode)."""
        p = np.asarray(path, dtype=float)
        armed = np.zeros(len(p), dtype=bool)
        flag = False
        for t in range(len(p)):
            flag = armed[t] = self.approach_armed(p[t], flag)
        return self.is_success(p[:-1], p[1:], armed[1:])


# -- the environment -------------------------------------------------------------------------------------
def _decode(action) -> tuple[float, float, float]:
    """An action as three floats clipped to [-0.02, 0.02] m; ``ValueError`` for a wrong shape, NaN or inf
    (the rules of :func:`~irl_course.robot.envs.core.decode_action`, in plain floats for speed)."""
    if isinstance(action, np.ndarray):
        if action.shape != (3,) or action.dtype.kind not in "iuf":
            raise ValueError(f"an action must be 3 numbers (metres), shape (3,), got {action.dtype} "
                             f"shape {action.shape}")
        ax, ay, az = action.tolist()
    else:
        try:
            ax, ay, az = (float(c) for c in action)
        except (TypeError, ValueError):
            raise ValueError(f"an action must be 3 numbers (metres), shape (3,), got {action!r}") from None
    s = STEP_SIZE
    if -s <= ax <= s and -s <= ay <= s and -s <= az <= s:   # the common case (NaN compares False)
        return ax, ay, az
    if not (math.isfinite(ax) and math.isfinite(ay) and math.isfinite(az)):
        raise ValueError(f"the action contains NaN or infinite values: {[ax, ay, az]}")
    return (min(max(ax, -s), s), min(max(ay, -s), s), min(max(az, -s), s))


def _project_point(workspace: Workspace, x: float, y: float, z: float) -> np.ndarray:
    """``workspace.project`` for one point, in plain floats: the same operations in the same order, so
    the same bits (checked against it on random points near every face), about 10x faster than the
    vectorised version on one point. The single env's steps whose target leaves the workspace use it."""
    sx, sy, sz = SHOULDER.tolist()
    reach, r_min = workspace.reach, workspace.r_min

    def onto_sphere(x, y, z):           # scale onto the sphere about the shoulder if outside it
        vx, vy, vz = x - sx, y - sy, z - sz
        dist = math.sqrt(vx * vx + vy * vy + vz * vz)      # np.linalg.norm: sqrt of the sum, in this order
        if dist > reach:
            k = reach / max(dist, 1e-12)
            return sx + vx * k, sy + vy * k, sz + vz * k
        return x, y, z

    x, y, z = onto_sphere(x, y, z)
    z = min(max(z, workspace.z_min), workspace.z_max)         # above the table, below the ceiling
    rho = float(np.hypot(x, y))                               # libm's hypot, as the vectorised version
    if rho < r_min:                                           # pushed out of the column around the base
        if rho < 1e-12:
            x, y = r_min, 0.0
        else:
            scale = r_min / max(rho, 1e-12)
            x, y = x * scale, y * scale
    return np.array(onto_sphere(x, y, z))                     # lifting or pushing out can leave the sphere


# -- demonstration paths: the checks both the env and the pipeline use ------------------------------------
def check_steps(path, i: int = 0, step_m: float = STEP_SIZE) -> np.ndarray:
    """The one step rule of both demonstration validators (``capstone.demonstrations.validate_demonstrations``
    and :func:`check_paths`): every step of ``path`` (T, 3) is at most ``step_m`` long,
    Euclidean (1e-6 relative slack), and the median step is not far longer (wrong units). Returns the
    step lengths; raises ``ValueError`` naming the step.

    Why Euclidean, for both consumers: the demonstrations are resampled by arc length to ``step_m``
    (``capstone.demonstrations.resample``), which guarantees exactly this, so the rule checks what the pipeline promises
    (a 1 % overlong last step was caught by it); and a step of Euclidean length <= 0.02 m is inside the
    action box [-0.02, 0.02]^3 (each component is at most the length), so every step the rule accepts
    is one env action, which is what the replay needs. A path with steps of 0.02 m per axis but longer
    than 0.02 m (diagonal) is not a resampled demonstration and is refused by both."""
    steps = np.linalg.norm(np.diff(np.asarray(path, dtype=float), axis=0), axis=1)
    median = float(np.median(steps))
    if median > 2 * step_m:
        raise ValueError(f"demonstration {i}: the median step is {median:.4g} m, far more than the {step_m} m of "
                         f"one action: wrong units (the env expects metres), or not resampled to {step_m} m steps "
                         "(trajectory_metrics.resample_by_arclength)?")
    if steps.max() > step_m * (1 + 1e-6):
        k = int(np.argmax(steps))
        raise ValueError(f"demonstration {i}: steps should be {step_m} m along the path (resampled by arc length), "
                         f"got step {k} of {steps[k]:.4g} m, longer than {step_m} m; wrong units, or not resampled "
                         "(trajectory_metrics.resample_by_arclength)?")
    return steps


# A path is in metres in the robot base frame: nothing there is 10 m from the base, a point more than 0.1 m
# outside the workspace is not a UR5 demonstration, and a step is at most 0.02 m long (Euclidean:
# check_steps, the rule both validators share - it implies one action per step).
_MAX_COORDINATE = 10.0
_FRAME_SLACK = 0.10


def check_paths(paths, *, workspace: Workspace = WORKSPACE) -> list[np.ndarray]:
    """Validate demonstration paths (T_i, 3) for the meat-hook env; returns float copies. Raises
    ``ValueError`` naming the problem: not (T, 3), NaN, millimetres, wrong frame, a step longer than 0.02 m
    (:func:`~irl_course.robot.check_steps`, the step rule ``validate_demonstrations`` uses
    too; this check does not ask for the pipeline's start and end, so any path in the workspace replays)."""
    if isinstance(paths, np.ndarray) and paths.ndim == 2:
        paths = [paths]
    out = []
    for i, path in enumerate(paths):
        p = np.array(path, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
            raise ValueError(f"demonstration {i}: a path must be (T, 3) with T >= 2 points, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"demonstration {i}: contains NaN or infinite values")
        big = float(np.max(np.abs(p)))
        if big > _MAX_COORDINATE:
            raise ValueError(f"demonstration {i}: a coordinate of {big:.4g} is more than {_MAX_COORDINATE:g} m from "
                             "the robot base: are the points in millimetres? The env expects metres")
        check_steps(p, i, STEP_SIZE)         # the one step rule, shared with validate_demonstrations
        outside = np.linalg.norm(p - workspace.project(p), axis=1)
        if outside.max() > _FRAME_SLACK:
            k = int(np.argmax(outside))
            raise ValueError(f"demonstration {i}: point {k} {np.round(p[k], 3).tolist()} lies {outside[k]:.2f} m "
                             "outside the UR5's workspace: is the path in the robot base frame (thesis Eq. 6.1: "
                             "T_base_point = T_world_base^-1 T_world_point), not the VIVE world frame?")
        out.append(p)
    if not out:
        raise ValueError("no demonstrations given")
    return out

