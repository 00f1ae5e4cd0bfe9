"""The meat-hook task (thesis §4.6 use case 1, §6, §8.2): carry a piece of meat from the table edge to a hook.

The DMRI use case 1: a UR5 picks a piece of meat at a known place on the edge of the aluminium table and hangs
it on a static hook of the "Christmas tree". The thesis learned only the trajectory, from 10 VIVE-recorded
human demonstrations (Fig. 6.7), with the observations and actions of its Table 8.2 and a reward linear in
distances (Eq. 8.3). This module is that environment, in chapter 10's Sim / Robot / Task / Env split
(:mod:`~irl_course.robot.envs.core`, after panda-gym's ``envs/core.py``):

* :class:`MeatHookTask` - viapoints, goal, start distribution, observation, reward and success test;
* a robot - :class:`~irl_course.robot.envs.tcp_sim.TCPRobot` (the TCP simulation, §7.3) or
  :class:`MeatHookUR5` (PyBullet, the meat a body held at the flange, the tree placed at the goal);
* :class:`MeatHookEnv` joins them: :class:`TCPMeatHookEnv` is ``irl_course/MeatHook-v0``,
  :class:`UR5MeatHookEnv` is ``irl_course/UR5MeatHook-v0``; :class:`BatchedTCPMeatHook` steps many TCP
  simulations in one numpy call.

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
  is worth, and which action is best, depends on how many steps are left. Measured with
  :func:`_time_matters` (``python -m irl_course.robot.envs.meat_hook``; N = 4, start at the human mean,
  the same (P, d_v, d_g) at t = 10 and at t = 60): with the baseline reward, going straight to the hook
  has a return-to-go of -73.1 with 65 steps left and -40.3 with 15 left, one observation with two values a
  critic without t / T must average; with w = (-1, -1, -1, -1, -4) (v_4 weighted more, as an IRL step
  may propose) the two routes swap ranks - straight beats a detour over v_4 by 36.8 with 65 steps left
  (it ends the episode at the hook) and loses by 1.9 with 15 left (the hook is out of reach, a lower d_4
  for the remaining steps is worth more). So a policy of (P, d_v, d_g) alone cannot be optimal at every t;
  with t / T it can (Pardo et al. 2018, "Time limits in reinforcement learning", argue the same for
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
the hook (:mod:`~irl_course.robot.meat_hook_demos`); measured on the shipped ones, they enter the
cylinder 3.8-5.3 cm above the tip, so the arming height is 3 cm (8 mm under the lowest entry). The flag
is kept in the env (``armed``, set from P_0 at ``reset()``); it is a function of the path so far, like
d_v, and is not in the observation (:meth:`MeatHookTask.approach_armed`, :meth:`MeatHookTask.is_success`).
**Truncated** after T = 75 steps (the thesis clipped its trajectories to 75 timesteps, §8.2; the
shipped demonstrations need 58-64 steps of 0.02 m).

**Start**: near the table edge, drawn with the env's RNG from the spread of the human starts: a normal
distribution with the mean and covariance of the demonstrations' first points (:class:`StartSpread`),
truncated at 2.5 standard deviations (measured on the shipped demonstrations: mean (0.027, 0.795, 0.086) m,
standard deviations (14, 16, 2) mm along x, y, z). ``reset(options={"start": p})`` sets it.

**On the UR5** (:class:`MeatHookUR5`): the meat (:class:`Meat`, a 14 x 10 x 6 cm box of 0.5 kg) is a link
fixed to the flange, carried tool-down; the tree (:func:`meat_hook_tree`) stands on the table with its post
at (-0.863, 0.014) m so that the robot-facing hook of its top tier has its tip exactly at the goal, which
is where the demonstrations end (tested). Contacts of the arm or the meat with the tree, the table or the
arm itself are counted (``info["contacts"]``, steps with a contact this episode), undone without a
respawn, and cost ``contact_penalty`` (default 0, so the reward stays ``w . phi``).

**Viapoints** (§8.2), ``viapoints=``:

* ``2``: v_1 the table edge (5 cm above the thesis's start, where the meat leaves the table), v_2 the top of
  the hook (5 cm above its tip, where the meat is lowered from);
* ``4``: those two, v_3 a point floating between table and tree (the midpoint of v_1 and v_2, 12 cm
  higher), v_4 a distraction point raised above the table, away from every demonstration;
* ``100``: 10 points drawn uniformly (without replacement, seed :data:`VIAPOINT_SEED`) from each of the 10
  expert demonstrations;
* or an explicit (N, 3) array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Sequence

import gymnasium as gym
import numpy as np
import pybullet as pb

from irl_course.robot import vive
from irl_course.robot.envs.core import Workspace
from irl_course.robot.envs.tcp_sim import TCPRobot
from irl_course.robot.envs.ur5_kinematics import ALPHA, HOME, JOINT_LIMITS, SHOULDER, A, D
from irl_course.robot.envs.ur5_pybullet import ChristmasTree, PyBulletUR5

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


# -- the expert demonstrations (the pipeline of meat_hook_demos) -----------------------------------------
@lru_cache(maxsize=1)
def _expert_paths() -> tuple[np.ndarray, ...]:
    from irl_course.robot.meat_hook_demos import load_demonstrations

    out = []
    for p in load_demonstrations():
        p = np.array(p, dtype=float)
        p.setflags(write=False)
        out.append(p)
    return tuple(out)


def expert_paths() -> list[np.ndarray]:
    """The 10 expert demonstrations of :mod:`irl_course.robot.meat_hook_demos` (simulated human, VIVE,
    Tsai-Lenz calibration, Eq. 6.1): (T_i, 3) paths in the base frame, 0.02 m apart, read-only arrays."""
    return list(_expert_paths())


# -- viapoints, features, weights (§8.2, Table 8.2, Eq. 8.3) ---------------------------------------------
def viapoint_set(viapoints=2, *, demonstrations: Sequence | None = None, goal=GOAL,
                 start=NOMINAL_START) -> np.ndarray:
    """The viapoints v_1..v_N (N, 3) of §8.2 for ``viapoints`` = 2, 4 or 100, or an explicit (N, 3) array
    (returned as a float copy). N = 100 draws from ``demonstrations`` (default: :func:`expert_paths`)."""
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
            demos = expert_paths() if demonstrations is None else [np.asarray(d, dtype=float) for d in demonstrations]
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
    return StartSpread.of(np.stack([p[0] for p in _expert_paths()]))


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


class MeatHookEnv(gym.Env):
    """The meat-hook task played by a robot (TCP simulation or UR5); see the module docstring.

    ``robot`` offers ``reset(start, goal) -> P``, ``move(target) -> (P, info)`` (``info["contact"]`` on
    a contact), ``render(P, goal)`` and ``close()``. ``contact_penalty`` (default 0, so that the reward is
    exactly ``w . phi``) is subtracted on a step with a contact. ``info`` after a step: ``distance`` (d_g),
    ``is_success``, ``clipped``, ``contacts`` (steps with a contact so far this episode), plus the robot's.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, robot, task: MeatHookTask, *, contact_penalty: float = 0.0, render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.robot, self.task = robot, task
        self.contact_penalty = float(contact_penalty)
        self.render_mode = render_mode
        self.observation_space = task.observation_space()
        self.action_space = task.action_space()
        self.n_viapoints = task.n
        self.tcp = task.spread.mean.copy()
        self.dmin = task.viapoint_distances(self.tcp)
        self.steps = 0
        self.contacts = 0
        self._goal = task.goal
        self._gx, self._gy, self._gz = (float(c) for c in task.goal)
        self._VT = np.ascontiguousarray(task.viapoints.T)       # (3, N): contiguous rows for the step
        self._w_obs = task.obs_weights

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    def features(self, obs) -> np.ndarray:
        """phi(obs) = [d_g, d_v] (Eq. 8.3) for this env's N."""
        return meat_hook_features(obs, self.n_viapoints)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        start = self.task.sample_start(self.np_random, options)
        self.tcp = np.array(self.robot.reset(start, self._goal), dtype=float)
        self.dmin = self.task.viapoint_distances(self.tcp)
        self.steps, self.contacts = 0, 0
        self.armed = bool(self.task.approach_armed(self.tcp, False))     # success rule 5, from P_0
        obs = self.task.observe(self.tcp, self.dmin, 0)
        return obs, {"distance": float(obs[3 + self.n_viapoints]), "is_success": False, "contacts": 0}

    def step(self, action):
        ax, ay, az = _decode(action)
        prev = self.tcp
        x0, y0, z0 = prev.tolist()
        wanted = (x0 + ax, y0 + ay, z0 + az)
        task = self.task
        inside = task.workspace.contains_point(wanted)
        target = np.array(wanted) if inside else _project_point(task.workspace, *wanted)
        self.tcp, info = self.robot.move(target)
        self.steps += 1
        p = self.tcp
        d = self._VT - p[:, None]                 # running minima (Table 8.2): (3, N), one row per coordinate
        d *= d
        dv = d[0] + d[1]
        dv += d[2]
        np.minimum(self.dmin, np.sqrt(dv, out=dv), out=self.dmin)
        px, py, pz = p.tolist()
        dg = math.sqrt((px - self._gx) ** 2 + (py - self._gy) ** 2 + (pz - self._gz) ** 2)
        obs = task.observe(p, self.dmin, self.steps, dg)
        reward = float(task.reward(obs))                            # Eq. 8.3: w . [d_g, d_v] of s_{t+1}
        if info.get("contact", False):
            self.contacts += 1
            reward -= self.contact_penalty
        self.armed = armed = bool(task.approach_armed(p, self.armed))
        success = bool(task.is_success(prev, p, armed, dg))
        truncated = (not success) and self.steps >= task.max_steps
        info.update(distance=dg, is_success=success, clipped=not inside, contacts=self.contacts)
        return obs, reward, success, truncated, info

    def render(self):
        if self.render_mode == "rgb_array":
            return self.robot.render(self.tcp, self._goal)
        return None

    def close(self):
        self.robot.close()


class TCPMeatHookEnv(MeatHookEnv):
    """``irl_course/MeatHook-v0``: the meat-hook task in the TCP simulation (thesis §7.3, §8.2).

    Keyword arguments: ``viapoints`` (2, 4, 100 or an (N, 3) array), ``weights`` (None: the baseline),
    ``random_start`` (True: from the human spread), ``demonstrations`` (the paths N = 100 and the start
    spread come from), ``max_steps`` (75), ``render_mode``."""

    def __init__(self, *, viapoints=2, weights=None, random_start: bool = True, demonstrations=None,
                 max_steps: int = MAX_STEPS, render_mode: str | None = None):
        task = MeatHookTask(viapoints, weights=weights, demonstrations=demonstrations, random_start=random_start,
                            max_steps=max_steps)
        super().__init__(TCPRobot(task.workspace), task, render_mode=render_mode)


class BatchedTCPMeatHook:
    """N TCP meat-hook simulations stepped together; environment i behaves exactly like
    ``TCPMeatHookEnv`` reset with seed ``seed + i``.

    ``reset(seed, mask)`` returns obs (E, N + 5); ``step(actions (E, 3))`` returns obs, reward (E,),
    terminated (E,), truncated (E,) and an info dict of (E,) arrays. Finished environments are not reset
    automatically: call ``reset(mask=terminated | truncated)``.
    """

    def __init__(self, num_envs: int, *, viapoints=2, weights=None, random_start: bool = True,
                 demonstrations=None, max_steps: int = MAX_STEPS):
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self.num_envs = int(num_envs)
        self.task = MeatHookTask(viapoints, weights=weights, demonstrations=demonstrations,
                                 random_start=random_start, max_steps=max_steps)
        self.n_viapoints = self.task.n
        self.single_observation_space = self.task.observation_space()
        self.single_action_space = self.task.action_space()
        self.tcp = np.tile(self.task.spread.mean, (num_envs, 1))
        # the running minima are kept in float32, the observation's precision: for E x N distances a step,
        # float32 arithmetic is ~5x faster here than float64 (memory traffic), within 2e-7 m of it
        self._v32 = self.task.viapoints.T.astype(np.float32)      # (3, N)
        self.dmin = self._distances(self.tcp)
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.armed = np.zeros(num_envs, dtype=bool)                 # success rule 5, per environment
        self.rngs = [gym.utils.seeding.np_random(i)[0] for i in range(num_envs)]

    def _distances(self, p) -> np.ndarray:
        """||p_e - v_i|| (E, N) in float32, coordinate by coordinate (no (E, N, 3) temporary)."""
        p32 = np.asarray(p, dtype=np.float32)
        d2 = np.subtract.outer(p32[:, 0], self._v32[0])
        d2 *= d2
        for k in (1, 2):
            dk = np.subtract.outer(p32[:, k], self._v32[k])
            dk *= dk
            d2 += dk
        return np.sqrt(d2, out=d2)

    def reset(self, seed: int | None = None, mask=None) -> np.ndarray:
        """Reset all environments (or those where ``mask`` is True); ``seed`` re-seeds environment i with
        ``seed + i``, the generator of ``TCPMeatHookEnv.reset(seed=seed + i)``."""
        if seed is not None:
            self.rngs = [gym.utils.seeding.np_random(seed + i)[0] for i in range(self.num_envs)]
        idx = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        for i in idx:
            self.tcp[i] = self.task.sample_start(self.rngs[i])
            self.steps[i] = 0
        if len(idx):
            self.dmin[idx] = self._distances(self.tcp[idx])
            self.armed[idx] = self.task.approach_armed(self.tcp[idx], False)
        return self.task.observe(self.tcp, self.dmin, self.steps)

    def step(self, actions):
        a = np.asarray(actions)
        if a.shape != (self.num_envs, 3):
            raise ValueError(f"actions must have shape ({self.num_envs}, 3) (metres), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("the actions contain NaN or infinite values")
        prev = self.tcp
        wanted = prev + np.clip(a.astype(float), -STEP_SIZE, STEP_SIZE)
        self.tcp = self.task.workspace.project(wanted)
        self.steps += 1
        np.minimum(self.dmin, self._distances(self.tcp), out=self.dmin)
        d_goal = self.task.goal_distance(self.tcp)                  # once, for the observation and the success test
        obs = self.task.observe(self.tcp, self.dmin, self.steps, d_goal)
        reward = self.task.reward(obs)
        self.armed = self.task.approach_armed(self.tcp, self.armed)
        terminated = self.task.is_success(prev, self.tcp, self.armed, d_goal)
        truncated = ~terminated & (self.steps >= self.task.max_steps)
        info = {"distance": obs[:, 3 + self.n_viapoints].astype(float), "is_success": terminated,
                "clipped": np.any(self.tcp != wanted, axis=1)}
        return obs, reward, terminated, truncated, info


# -- the UR5 in PyBullet: the tree at the goal, the meat at the flange ----------------------------------
def meat_hook_tree(goal=GOAL):
    """The Christmas tree of the meat-hook scene: a post on the table with two tiers of hooks, placed so
    that the top tier's hook that points at the robot has its tip exactly at ``goal`` (the thesis's goal,
    §7.2.2, is the hook: "the top hook of the Christmas tree", §8.2)."""
    z = float(np.asarray(goal, dtype=float)[2])
    return ChristmasTree.with_tip_at(goal, tier=-1, k=0, post_height=z + 0.115,
                                     tiers=((z - 0.2, 0.11), (z, 0.08)))


@dataclass(frozen=True)
class Meat:
    """The piece of meat, a box held under the flange (the gripper between them is drawn, not collided).

    The flange points down; the meat's top face is ``hang_offset`` (3 cm) below the flange, and the centre
    of that top face - not the box's centre, which is another ``size[2] / 2`` lower - is the hanging
    point, the hole the hook goes through, the UR5's tool centre point in this task
    (:meth:`MeatHookUR5.hanging_point`: flange + ``hang_offset`` along the tool axis)."""

    size: tuple = (0.14, 0.10, 0.06)   # m, along the tool's x, y, z
    mass: float = 0.5                  # kg
    hang_offset: float = 0.03          # m below the flange

    def urdf(self) -> str:
        sx, sy, sz = self.size
        h = self.hang_offset
        box = f'<geometry><box size="{sx} {sy} {sz}"/></geometry>'
        at = f'<origin xyz="0 0 {h + sz / 2:.6g}" rpy="0 0 0"/>'
        grip = (f'<visual><origin xyz="0 0 {h / 2:.6g}" rpy="0 0 0"/><geometry><cylinder length="{h}" '
                f'radius="0.02"/></geometry><material name="grip"><color rgba="0.3 0.3 0.3 1"/></material></visual>')
        i = self.mass * (sx**2 + sy**2 + sz**2) / 12
        return (f'<link name="meat"><inertial>{at}<mass value="{self.mass}"/><inertia ixx="{i:.6g}" iyy="{i:.6g}" '
                f'izz="{i:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>'
                f'<visual>{at}{box}<material name="meat"><color rgba="0.85 0.45 0.45 1"/></material></visual>'
                f'{grip}<collision>{at}{box}</collision></link>'
                '<joint name="grip" type="fixed"><parent link="tool0"/><child link="meat"/>'
                '<origin xyz="0 0 0" rpy="0 0 0"/></joint>')


_COS_ALPHA, _SIN_ALPHA, _A, _D = np.cos(ALPHA).tolist(), np.sin(ALPHA).tolist(), A.tolist(), D.tolist()
_DAMPED = 1e-3**2 * np.eye(6)


def tool_frames(q) -> tuple[list, list, list, list]:
    """The frames the IK needs, in plain floats: joint axes z_{i-1} and origins o_{i-1} (i = 1..6, lists of
    6 3-lists), the flange position p and the tool axis r. The product of the DH transforms of
    :mod:`~irl_course.robot.envs.ur5_kinematics` column by column (R Rz(theta_i) Rx(alpha_i), p + R Rz (a_i,
    0, d_i)); the tests check it against ``link_frames`` (3x faster than it for one configuration)."""
    c0, c1, c2, p = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]
    z, o = [], []
    for i in range(6):
        z.append(c2)
        o.append(p)
        ct, st = math.cos(q[i]), math.sin(q[i])
        ca, sa, a, d = _COS_ALPHA[i], _SIN_ALPHA[i], _A[i], _D[i]
        x = [ct * c0[k] + st * c1[k] for k in range(3)]             # R Rz(theta): x and y columns
        y = [ct * c1[k] - st * c0[k] for k in range(3)]
        p = [p[k] + a * x[k] + d * c2[k] for k in range(3)]
        c0, c1, c2 = x, [ca * y[k] + sa * c2[k] for k in range(3)], [ca * c2[k] - sa * y[k] for k in range(3)]
    return z, o, p, c2


def tool_down_ik(target, q0, *, tol: float = 1e-5, angle_tol: float = 1e-4, max_iters: int = 50,
                 limits=JOINT_LIMITS) -> tuple[np.ndarray, list, list, float]:
    """Joint angles that put the flange at ``target`` with the tool axis pointing straight down.

    Five constraints on six joints (the turn about the vertical is left free): damped least squares
    (damping 1e-3) on the stacked error e = [target - p; r x (-z)] (p the flange, r the tool axis) with the
    Jacobian J = [J_v; (I - r r^T) J_w], the angular rows with their component about r removed - that
    component is the free turn: dq = J^T (J J^T + lambda^2 I)^-1 e. Steps clipped to 0.5 rad, joints to
    their limits; no random restarts (a jump to another IK branch would sweep the arm through the scene).
    Returns ``(q, p, r, flange position error in m)`` of the last iterate (p, r as lists)."""
    lo, hi = limits[:, 0].tolist(), limits[:, 1].tolist()
    q = [min(max(v, lo[i]), hi[i]) for i, v in enumerate(np.asarray(q0, dtype=float).tolist())]
    tx, ty, tz = (float(c) for c in target)
    for iteration in range(max_iters + 1):
        z, o, p, r = tool_frames(q)
        e = [tx - p[0], ty - p[1], tz - p[2], -r[1], r[0], 0.0]          # r x (0, 0, -1) = (-r_y, r_x, 0)
        err = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        if (err < tol and e[3] * e[3] + e[4] * e[4] < angle_tol**2) or iteration == max_iters:
            break
        cols = []
        for zi, oi in zip(z, o):                                          # column i of J
            v = (p[0] - oi[0], p[1] - oi[1], p[2] - oi[2])                # joint -> flange
            rz = r[0] * zi[0] + r[1] * zi[1] + r[2] * zi[2]
            cols.append((zi[1] * v[2] - zi[2] * v[1], zi[2] * v[0] - zi[0] * v[2], zi[0] * v[1] - zi[1] * v[0],
                         zi[0] - rz * r[0], zi[1] - rz * r[1], zi[2] - rz * r[2]))   # z x v; (I - r r^T) z
        Jt = np.array(cols)                                               # J^T, (6 joints, 6 rows)
        dq = (Jt @ np.linalg.solve(Jt.T @ Jt + _DAMPED, e)).tolist()
        scale = max(abs(v) for v in dq) / 0.5
        if scale > 1.0:
            dq = [v / scale for v in dq]
        q = [min(max(q[i] + dq[i], lo[i]), hi[i]) for i in range(6)]
    return np.array(q), p, r, err


@lru_cache(maxsize=4)
def _start_configuration(start: tuple, hang_offset: float) -> np.ndarray:
    """A tool-down, elbow-up configuration at ``start`` (the hanging point), reached from HOME in small
    steps so that the solution stays on HOME's IK branch."""
    q = HOME.copy()
    flange = np.array(start) + [0.0, 0.0, hang_offset]
    p0 = np.array(tool_frames(q)[2])
    for s in np.linspace(0.0, 1.0, 41)[1:]:
        q, _, _, err = tool_down_ik(p0 + s * (flange - p0), q, max_iters=100)
    if err > 1e-4:
        raise RuntimeError(f"no tool-down configuration at {np.round(start, 4).tolist()} (IK error {err:.3g} m)")
    q.setflags(write=False)
    return q


class MeatHookUR5(PyBulletUR5):
    """The UR5 of chapter 10 carrying :class:`Meat` in the meat-hook scene: the robot part of
    :class:`UR5MeatHookEnv`.

    * the tree is :func:`meat_hook_tree` (one hook's tip at the goal); the meat is a link fixed to the
      flange (URDF link 7), so PyBullet moves it with the arm and reports its contacts as the arm's;
    * the TCP is the meat's hanging point; every target is solved by :func:`tool_down_ik` (the meat hangs
      below the flange all the way), from the previous joint solution. Along the demonstrations the IK
      error stays below 0.1 mm (tested); towards the workspace's upper rim (high and far out) the arm
      cannot keep the meat hanging down there and stops short, by the ``info["ik_error"]`` it reports;
    * the goal hook is meant to go through the meat, which rigid bodies cannot do, so the meat's contacts
      with that hook are switched off; its contacts with the post, the other hooks and the table, and
      every contact of the arm (itself included), count. On a contact the step is undone: the joints go
      back to the last contact-free state (no respawn, the thesis's §7.2.2 lesson) and ``info["contact"]``
      is True with the pairs in ``info["contact_pairs"]``.
    """

    MEAT_LINK = 7

    def __init__(self, workspace: Workspace, *, goal=GOAL, meat: Meat = Meat(), tree: ChristmasTree | None = None,
                 gui: bool = False, substeps: int = 0, ik_tol: float = 1e-5):
        self.meat = meat
        tree = meat_hook_tree(goal) if tree is None else tree
        super().__init__(workspace, gui=gui, substeps=substeps, ik_tol=ik_tol, tree=tree, tool=meat.urdf())
        self.goal_hook = int(np.argmin(np.linalg.norm(tree.hook_tips() - np.asarray(goal, dtype=float), axis=1)))
        pb.setCollisionFilterPair(self.robot, self.scene["rack"], self.MEAT_LINK, self.goal_hook, 0,
                                  physicsClientId=self.cid)
        self.q_start = np.array(_start_configuration(tuple(float(c) for c in NOMINAL_START), meat.hang_offset))
        self.q, self.q_safe = self.q_start.copy(), self.q_start.copy()
        self._set_joints(self.q)

    def hanging_point(self, q) -> np.ndarray:
        """The meat's hanging point at joints ``q``: flange + hang_offset * tool axis."""
        _, _, p, r = tool_frames(q)
        return np.array(p) + self.meat.hang_offset * np.array(r)

    def solve(self, target, q0) -> tuple[np.ndarray, np.ndarray, float]:
        """(q, hanging point, its error in m) for a hanging-point ``target``."""
        tx, ty, tz = (float(c) for c in target)
        h = self.meat.hang_offset
        q, p, r, _ = tool_down_ik((tx, ty, tz + h), q0, tol=self.ik_tol)
        hp = (p[0] + h * r[0], p[1] + h * r[1], p[2] + h * r[2])
        err = math.sqrt((hp[0] - tx) ** 2 + (hp[1] - ty) ** 2 + (hp[2] - tz) ** 2)
        return q, np.array(hp), err

    def contact_pairs(self) -> list[tuple[str, str]]:
        """The contacts now, as (part of the robot, what it touches): "meat" or "arm link i" against "table",
        "tree", "floor" or "robot" (itself)."""
        names = {"rack": "tree"}
        return [("meat" if link == self.MEAT_LINK else f"arm link {link}", names.get(other, other))
                for _, link, other, _ in self.contacts()]

    def reset(self, start, goal):
        q, p, err = self.solve(start, self.q_start)
        if err > 1e-3:
            raise ValueError(f"the start {np.round(start, 4).tolist()} is unreachable by the UR5 with the meat "
                             f"hanging down (IK error {err:.3g} m)")
        self._set_joints(q)
        hits = self.contact_pairs()
        if hits:
            raise ValueError(f"the start {np.round(start, 4).tolist()} puts the UR5 or the meat in contact: {hits[:3]}")
        self.q, self.q_safe = q, q.copy()
        pb.resetBasePositionAndOrientation(self.goal_marker, list(goal), [0, 0, 0, 1], physicsClientId=self.cid)
        return p

    def move(self, target):
        q, p, err = self.solve(target, self.q)
        self._set_joints(q)
        if self.substeps:
            pb.setJointMotorControlArray(self.robot, range(6), pb.POSITION_CONTROL, targetPositions=list(q),
                                         physicsClientId=self.cid)
            for _ in range(self.substeps):
                pb.stepSimulation(physicsClientId=self.cid)
            q = self.joint_positions()
            p = self.hanging_point(q)
        hits = self.contact_pairs()
        if hits:  # recover: back to the last contact-free joint state (no respawn)
            q = self.q_safe.copy()
            self._set_joints(q)
            p = self.hanging_point(q)
        else:
            self.q_safe = q.copy()
        self.q = q
        return p, {"contact": bool(hits), "contact_pairs": hits, "ik_error": err}

    def render(self, tcp, goal, width: int = 320, height: int = 240) -> np.ndarray:
        view = pb.computeViewMatrix([0.75, 1.45, 0.95], [-0.35, 0.3, 0.2], [0, 0, 1], physicsClientId=self.cid)
        proj = pb.computeProjectionMatrixFOV(55, width / height, 0.05, 6.0, physicsClientId=self.cid)
        img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=self.cid)
        return np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)[..., :3].copy()


class UR5MeatHookEnv(MeatHookEnv):
    """``irl_course/UR5MeatHook-v0``: the meat-hook task on the PyBullet UR5 carrying the meat.

    The arguments of :class:`TCPMeatHookEnv`, plus ``contact_penalty`` (0: the reward stays w . phi),
    ``substeps`` (dynamics steps per env step, 0), ``meat`` (:class:`Meat`), ``tree`` (default: placed
    at the goal by :func:`meat_hook_tree`) and ``gui``. Starts in contact are drawn again (up to 20 times)."""

    def __init__(self, *, viapoints=2, weights=None, random_start: bool = True, demonstrations=None,
                 max_steps: int = MAX_STEPS, contact_penalty: float = 0.0, substeps: int = 0, meat: Meat = Meat(),
                 tree: ChristmasTree | None = None, gui: bool = False, render_mode: str | None = None):
        task = MeatHookTask(viapoints, weights=weights, demonstrations=demonstrations, random_start=random_start,
                            max_steps=max_steps)
        robot = MeatHookUR5(task.workspace, goal=task.goal, meat=meat, tree=tree, gui=gui, substeps=substeps)
        super().__init__(robot, task, contact_penalty=contact_penalty, render_mode=render_mode)

    @property
    def tree(self) -> ChristmasTree:
        return self.robot.tree

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        for attempt in range(20):
            try:
                return super().reset(seed=seed if attempt == 0 else None, options=options)
            except ValueError:
                if options and "start" in options:
                    raise
        raise RuntimeError("no contact-free start found in 20 draws")


# -- demonstrations in the env's spaces, and replaying them ------------------------------------------------
# A path is in metres in the robot base frame: nothing there is 10 m from the base, a point more than 0.1 m
# outside the workspace is not a UR5 demonstration, and a step is at most 0.02 m long (Euclidean:
# meat_hook_demos.check_steps, the rule both validators share - it implies one action per step).
_MAX_COORDINATE = 10.0
_FRAME_SLACK = 0.10


def check_paths(paths, *, workspace: Workspace = WORKSPACE) -> list[np.ndarray]:
    """Validate demonstration paths (T_i, 3) for the meat-hook env; returns float copies. Raises
    ``ValueError`` naming the problem: not (T, 3), NaN, millimetres, wrong frame, a step longer than 0.02 m
    (:func:`~irl_course.robot.meat_hook_demos.check_steps`, the step rule ``validate_demonstrations`` uses
    too; this check does not ask for the pipeline's start and end, so any path in the workspace replays)."""
    from irl_course.robot.meat_hook_demos import check_steps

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


def demonstrations_to_trajectories(paths, viapoints=2, *, weights=None, demonstrations=None,
                                   max_steps: int = MAX_STEPS):
    """Expert paths (T_i, 3) as :class:`~irl_course.irl.demonstrations.Trajectories` in the TCP meat-hook
    env's own spaces: each path replayed through ``TCPMeatHookEnv`` from its first point, with actions the
    clipped successive differences ``clip(P_{t+1} - P_t, -0.02, 0.02)``. Observations, rewards (with
    ``weights``) and ``terminated`` (success) are the env's; an episode stops at success or at
    ``max_steps`` (75, as the thesis clipped its trajectories). A first point just outside the workspace
    (up to 0.1 m) is moved onto it. See :func:`check_paths` for the input checks."""
    from irl_course.irl.demonstrations import Trajectories

    env = TCPMeatHookEnv(viapoints=viapoints, weights=weights, demonstrations=demonstrations, max_steps=max_steps)
    ws = env.task.workspace
    observations, actions, rewards, terminated = [], [], [], []
    for p in check_paths(paths, workspace=ws):
        obs, _ = env.reset(options={"start": ws.project(p[0])})
        o, a, r, done = [obs], [], [], False
        for target in p[1:]:
            act = np.clip(target - env.tcp, -STEP_SIZE, STEP_SIZE).astype(np.float32)
            obs, rew, done, trunc, _ = env.step(act)
            o.append(obs), a.append(act), r.append(rew)
            if done or trunc:
                break
        observations.append(np.stack(o)), actions.append(np.stack(a)), rewards.append(r), terminated.append(done)
    return Trajectories.from_episodes(observations, actions, rewards, terminated)


class ExpertReplay:
    """A scripted policy that follows one demonstration through the env: at step t it moves towards the
    path's point t + 1, ``a = clip(path[t + 1] - P_t, -0.02, 0.02)`` (t read from the observation's t / T),
    so a step lost to a contact is caught up on later. After the path's end it holds still."""

    def __init__(self, path, max_steps: int = MAX_STEPS):
        self.path = check_paths([path])[0]
        self.max_steps = int(max_steps)

    def __call__(self, obs) -> np.ndarray:
        t = int(round(float(obs[-1]) * self.max_steps))
        target = self.path[min(t + 1, len(self.path) - 1)]
        return np.clip(target - np.asarray(obs[:3], dtype=float), -STEP_SIZE, STEP_SIZE).astype(np.float32)


def replay(env, paths) -> dict:
    """Replay every path with :class:`ExpertReplay` from its own start in a meat-hook env (``gym.make``'s
    wrappers allowed). Returns arrays over the paths: ``success`` (bool), ``steps``, ``final_distance`` (m,
    to the hook tip), ``contacts`` (steps with one)."""
    base = env.unwrapped
    ws = base.task.workspace
    out = {"success": [], "steps": [], "final_distance": [], "contacts": []}
    for p in check_paths(paths, workspace=ws):
        policy = ExpertReplay(p, base.task.max_steps)
        obs, info = env.reset(options={"start": ws.project(p[0])})
        done = trunc = False
        while not (done or trunc):
            obs, _, done, trunc, info = env.step(policy(obs))
        out["success"].append(bool(info["is_success"]))
        out["steps"].append(base.steps)
        out["final_distance"].append(info["distance"])
        out["contacts"].append(info["contacts"])
    return {k: np.array(v) for k, v in out.items()}


# -- why t / T is in the observation (measured) ------------------------------------------------------------
def _follow(env: MeatHookEnv, waypoints) -> float:
    """Return-to-go of moving straight through ``waypoints`` (at most 0.02 m per axis a step) until the
    episode ends."""
    total, k = 0.0, 0
    while True:
        if k < len(waypoints) - 1 and np.linalg.norm(waypoints[k] - env.tcp) < 1e-9:
            k += 1
        _, r, terminated, truncated, _ = env.step(np.clip(waypoints[k] - env.tcp, -STEP_SIZE, STEP_SIZE))
        total += r
        if terminated or truncated:
            return total


def _time_matters(weights=(-1.0, -1.0, -1.0, -1.0, -4.0), times=(10, 60)) -> dict:
    """The measurement behind t / T in the observation (module docstring). N = 4, start at the human mean.
    From the same (P, d_v, d_g) at step t, "straight" goes over the hook top to the tip, "detour" visits the
    distraction point v_4 first. Returns, per t, the return-to-go of both, with the baseline reward and
    with ``weights``."""
    out = {}
    for label, w in (("baseline", None), ("weights", weights)):
        env = TCPMeatHookEnv(viapoints=4, weights=w, random_start=False)
        v, goal = env.task.viapoints, env.task.goal
        for t in times:
            for name, route in (("straight", [v[1], goal]), ("detour", [v[3], v[1], goal])):
                env.reset()
                env.steps = t                      # the same observation but for t / T
                out[(label, t, name)] = round(_follow(env, route), 2)
    return out


if __name__ == "__main__":
    for key, value in _time_matters().items():
        print(*key, value)
