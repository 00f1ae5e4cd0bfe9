"""Finite Markov decision processes as arrays (thesis section 2.1).

A finite MDP is the tuple (S, A, P, R, gamma). With states and actions numbered 0..S-1 and 0..A-1 it
is just three arrays and a number:

==============  ============  ===============================================================
``P``           (S, A, S)     P[s, a, s'] = Pr(S_{t+1} = s' | S_t = s, A_t = a)
``R``           (S, A)        R[s, a] = E[R_{t+1} | S_t = s, A_t = a], the expected reward
``gamma``       scalar        discount factor in [0, 1]
``terminal``    (S,) bool     terminal states: absorbing, no reward, value 0
``initial``     (S,)          distribution of the start state S_0
==============  ============  ===============================================================

Big, sparse models (a 100x100 gridworld has 10^4 states, so a dense P would take 3.2 GB) can be
stored as a ``scipy.sparse`` matrix of shape (S*A, S), row ``s*A + a`` holding P[s, a, :]. The
dynamic-programming code only ever uses that flat form, :attr:`FiniteMDP.P_flat`, which is a view
of the dense array when P is dense.
"""

from __future__ import annotations

import numbers
from typing import Sequence

import numpy as np
import scipy.sparse as sp

from irl_course.utils.validation import check_distribution

_PROB_TOL = 1e-8


class FiniteMDP:
    """An explicit finite MDP. Construction validates everything and says what is wrong.

    Parameters
    ----------
    P:
        Transition probabilities, dense (S, A, S), or sparse (S*A, S) (any ``scipy.sparse`` format).
    R:
        Expected rewards (S, A).
    gamma:
        Discount factor in [0, 1].
    terminal:
        Boolean mask (S,) of terminal states; default none. Terminal states are made absorbing with
        zero reward here, whatever P and R said, so that V(terminal) = 0 for every gamma.
    initial:
        Start-state distribution (S,); default uniform over non-terminal states.
    grid_shape:
        Optional (rows, cols) when states are cells of a grid, numbered row by row; used for plots.
    """

    def __init__(self, P, R, gamma: float, *, terminal=None, initial=None, grid_shape=None):
        if isinstance(gamma, bool) or not isinstance(gamma, numbers.Real) or not (0 <= gamma <= 1):  # no float(): 10**400
            raise ValueError(f"gamma must be a number in [0, 1], got {gamma!r:.60}")
        self.gamma = float(gamma)

        R = _float_array("R", R)
        if R.ndim != 2:
            raise ValueError(f"R must have shape (S, A), got an array of shape {R.shape}")
        S, A = R.shape
        if S < 1 or A < 1:
            raise ValueError(f"R has shape {R.shape}: an MDP needs at least one state and one action")
        if not np.all(np.isfinite(R)):
            raise ValueError("R contains NaN or infinite rewards")

        if sp.issparse(P):
            if P.shape != (S * A, S):
                raise ValueError(f"sparse P must have shape (S*A, S) = ({S * A}, {S}) to match R {R.shape}, got {P.shape}")
            P_flat = sp.csr_array(P, dtype=float)
        else:
            P = _float_array("P", P)
            if P.shape != (S, A, S):
                raise ValueError(f"P must have shape (S, A, S) = ({S}, {A}, {S}) to match R {R.shape}, got {P.shape}")
            P_flat = P.reshape(S * A, S).copy()  # our own copy: later edits by the caller cannot bypass validation
        data = P_flat.data if sp.issparse(P_flat) else P_flat
        if not np.all(np.isfinite(data)):
            raise ValueError("P contains NaN or infinite probabilities")
        if np.any(data < -_PROB_TOL):
            s, a = divmod(int(np.argmin(_row_min(P_flat))), A)
            raise ValueError(f"P has negative probabilities, e.g. in row P[{s}, {a}, :]")
        row_sums = np.asarray(P_flat.sum(axis=1)).ravel()
        bad = np.flatnonzero(np.abs(row_sums - 1.0) > 1e-6)
        if bad.size:
            s, a = divmod(int(bad[0]), A)
            raise ValueError(
                f"transition rows must sum to 1: {bad.size} of {S * A} do not, e.g. "
                f"sum(P[{s}, {a}, :]) = {row_sums[bad[0]]:.6g}"
            )

        if terminal is None:
            terminal = np.zeros(S, dtype=bool)
        terminal = np.asarray(terminal)
        if terminal.shape != (S,):
            raise ValueError(f"terminal must be a boolean mask of shape ({S},), got shape {terminal.shape}")
        if terminal.dtype != bool:
            if not np.isin(terminal, (0, 1)).all():
                raise ValueError("terminal must be a boolean mask (True for terminal states)")
            terminal = terminal.astype(bool)

        # Terminal states: absorbing and reward-free (the convention that makes V(terminal) = 0).
        if terminal.any():
            R = R.copy()
            R[terminal] = 0.0
            P_flat = _make_absorbing(P_flat, terminal, A)

        if initial is None:
            live = ~terminal
            initial = live / live.sum() if live.any() else np.full(S, 1.0 / S)
        initial = check_distribution("initial", initial, S)

        if grid_shape is not None:   # int() would take inf (OverflowError), 2.7 (-> 2) and "12" (-> (1, 2))
            if (not isinstance(grid_shape, (tuple, list)) or len(grid_shape) != 2
                    or not all(isinstance(n, numbers.Integral) and not isinstance(n, (bool, np.bool_)) for n in grid_shape)):
                raise ValueError(f"grid_shape must be two integers (rows, cols), got {grid_shape!r:.60}")
            grid_shape = tuple(int(n) for n in grid_shape)
            if grid_shape[0] < 1 or grid_shape[0] * grid_shape[1] != S:
                raise ValueError(f"grid_shape {grid_shape} does not hold {S} states")

        self.R = R
        self.P_flat = P_flat
        self.terminal = terminal
        self.initial = initial
        self.grid_shape = grid_shape

    # -- shapes and views -------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return self.R.shape[0]

    @property
    def n_actions(self) -> int:
        return self.R.shape[1]

    @property
    def is_sparse(self) -> bool:
        return sp.issparse(self.P_flat)

    @property
    def P(self) -> np.ndarray:
        """Dense transition array (S, A, S). Sparse MDPs keep only :attr:`P_flat`."""
        if self.is_sparse:
            raise AttributeError(
                "this MDP stores P sparsely: use mdp.P_flat, shape (S*A, S), or mdp.to_dense() if it fits in memory"
            )
        return self.P_flat.reshape(self.n_states, self.n_actions, self.n_states)

    def to_dense(self) -> "FiniteMDP":
        """A copy with a dense P (only sensible for small MDPs)."""
        P = self.P_flat.toarray() if self.is_sparse else self.P_flat
        return FiniteMDP(P.reshape(self.n_states, self.n_actions, self.n_states), self.R, self.gamma,
                         terminal=self.terminal, initial=self.initial, grid_shape=self.grid_shape)

    def with_gamma(self, gamma: float) -> "FiniteMDP":
        """The same MDP with another discount factor."""
        P = self.P_flat if self.is_sparse else self.P
        return FiniteMDP(P, self.R, gamma, terminal=self.terminal, initial=self.initial, grid_shape=self.grid_shape)

    def __repr__(self) -> str:
        kind = "sparse" if self.is_sparse else "dense"
        return (f"FiniteMDP(S={self.n_states}, A={self.n_actions}, gamma={self.gamma}, "
                f"terminal={int(self.terminal.sum())}, P={kind})")

    # -- construction from Gymnasium --------------------------------------------------------
    @classmethod
    def from_gymnasium(cls, env, *, gamma: float = 0.99) -> "FiniteMDP":
        """Build the MDP of a toy-text environment from its ``P`` table.

        ``env`` is an id (``"FrozenLake-v1"``, ``"CliffWalking-v1"``, ``"Taxi-v4"``), a factory or an
        instance. The table ``env.unwrapped.P[s][a]`` lists ``(prob, next_state, reward, terminated)``
        tuples; a state is terminal when some transition into it terminates the episode.
        """
        import gymnasium as gym

        from irl_course.utils.envs import make_env

        env = make_env(env)
        name = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
        obs_space, act_space = env.observation_space, env.action_space
        if not isinstance(obs_space, gym.spaces.Discrete) or not isinstance(act_space, gym.spaces.Discrete):
            raise TypeError(
                f"{name} has observation space {obs_space} and action space {act_space}; "
                "from_gymnasium needs Discrete spaces for both"
            )
        table = getattr(env.unwrapped, "P", None)
        if not isinstance(table, dict):
            raise TypeError(f"{name} has no transition table env.unwrapped.P, so its model is unknown")
        S, A = int(obs_space.n), int(act_space.n)
        P = np.zeros((S, A, S))
        R = np.zeros((S, A))
        terminal = np.zeros(S, dtype=bool)
        for s in range(S):
            for a in range(A):
                for prob, s_next, reward, done in table[s][a]:
                    P[s, a, s_next] += prob
                    R[s, a] += prob * reward
                    terminal[s_next] |= bool(done)
        initial = getattr(env.unwrapped, "initial_state_distrib", None)
        if initial is None and hasattr(env.unwrapped, "start_state_index"):
            initial = np.zeros(S)
            initial[env.unwrapped.start_state_index] = 1.0
        grid_shape = None  # FrozenLake keeps its map in `desc`, CliffWalking its size in `shape`
        for candidate in (getattr(getattr(env.unwrapped, "desc", None), "shape", None), getattr(env.unwrapped, "shape", None)):
            if isinstance(candidate, tuple) and len(candidate) == 2 and candidate[0] * candidate[1] == S:
                grid_shape = candidate
                break
        return cls(P, R, gamma, terminal=terminal, initial=initial, grid_shape=grid_shape)


def _float_array(name: str, x) -> np.ndarray:
    """``x`` as a float array, or ValueError naming it (text, None, ragged lists, integers beyond float range)."""
    try:
        if np.iscomplexobj(x) and np.any(np.imag(x) != 0):    # float() would drop the imaginary part, with a warning
            raise TypeError("complex numbers")
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{name} must be an array of numbers ({type(exc).__name__}: {str(exc)[:80]})") from None


def _row_min(P_flat) -> np.ndarray:
    if sp.issparse(P_flat):
        return np.asarray(P_flat.min(axis=1).toarray()).ravel()
    return P_flat.min(axis=1)


def _make_absorbing(P_flat, terminal: np.ndarray, A: int):
    S = terminal.size
    rows = np.flatnonzero(np.repeat(terminal, A))  # every (s, a) row of a terminal s
    targets = rows // A
    if sp.issparse(P_flat):
        keep = sp.diags_array((~np.repeat(terminal, A)).astype(float))
        loops = sp.csr_array((np.ones(rows.size), (rows, targets)), shape=(S * A, S))
        return sp.csr_array(keep @ P_flat + loops)
    P_flat = P_flat.copy()
    P_flat[rows] = 0.0
    P_flat[rows, targets] = 1.0
    return P_flat


# -- returns (thesis Eq. 2.1-2.5) ----------------------------------------------------------------
def discounted_return(rewards: Sequence[float], gamma: float) -> float:
    """G_0 = R_1 + gamma R_2 + gamma^2 R_3 + ... (Eq. 2.3-2.4; gamma = 1 gives Eq. 2.1-2.2)."""
    rewards = np.asarray(rewards, dtype=float)
    if rewards.ndim != 1:
        raise ValueError(f"rewards must be a 1-D sequence, got shape {rewards.shape}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    return float(np.sum(rewards * gamma ** np.arange(rewards.size)))


def returns_to_go(rewards: Sequence[float], gamma: float) -> np.ndarray:
    """All G_t at once, from the recursion G_t = R_{t+1} + gamma G_{t+1} (Eq. 2.5), run backwards."""
    rewards = np.asarray(rewards, dtype=float)
    if rewards.ndim != 1:
        raise ValueError(f"rewards must be a 1-D sequence, got shape {rewards.shape}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    G = np.zeros_like(rewards)
    running = 0.0
    for t in range(rewards.size - 1, -1, -1):  # one pass; each G_t needs G_{t+1}
        running = rewards[t] + gamma * running
        G[t] = running
    return G


# -- a gridworld built from arrays ---------------------------------------------------------------
# Actions in the FrozenLake order: left, down, right, up.
GRID_MOVES = np.array([[0, -1], [1, 0], [0, 1], [-1, 0]])


def gridworld(rows: int, cols: int, *, goal: tuple[int, int] | None = None, start: tuple[int, int] = (0, 0),
              slip: float = 0.0, step_reward: float = -1.0, goal_reward: float = 0.0, gamma: float = 1.0,
              sparse: bool | None = None) -> FiniteMDP:
    """A rows x cols gridworld: four moves (left, down, right, up), walls keep you in place.

    Each step costs ``step_reward``; entering the ``goal`` (default: the bottom-right cell) pays
    ``goal_reward`` and ends the episode. With probability ``slip`` the move goes to one of the two
    perpendicular directions instead (half each). ``sparse`` defaults to True above 2,000 states.
    """
    if rows < 1 or cols < 1:
        raise ValueError(f"a gridworld needs rows, cols >= 1, got {rows}x{cols}")
    if not 0.0 <= slip <= 1.0:
        raise ValueError(f"slip must be a probability in [0, 1], got {slip}")
    goal = (rows - 1, cols - 1) if goal is None else tuple(goal)
    for name, cell in (("goal", goal), ("start", tuple(start))):
        if len(cell) != 2 or not (0 <= cell[0] < rows and 0 <= cell[1] < cols):
            raise ValueError(f"{name} {cell} is not a cell of the {rows}x{cols} grid (rows 0..{rows - 1}, cols 0..{cols - 1})")
    S, A = rows * cols, 4
    sparse = S > 2000 if sparse is None else sparse
    r, c = np.divmod(np.arange(S), cols)

    def move(direction: np.ndarray) -> np.ndarray:  # next state for every (s, a), shape (S, A)
        nr = np.clip(r[:, None] + GRID_MOVES[direction, 0], 0, rows - 1)
        nc = np.clip(c[:, None] + GRID_MOVES[direction, 1], 0, cols - 1)
        return nr * cols + nc

    intended = np.arange(A)[None, :].repeat(S, axis=0)
    outcomes = [(move(intended), 1.0 - slip), (move((intended + 1) % 4), slip / 2), (move((intended + 3) % 4), slip / 2)]
    row_index = np.arange(S * A)
    data = np.concatenate([np.full(S * A, p) for _, p in outcomes])
    cols_index = np.concatenate([nxt.ravel() for nxt, _ in outcomes])
    P_flat = sp.csr_array((data, (np.tile(row_index, 3), cols_index)), shape=(S * A, S))  # duplicates add up

    goal_state = goal[0] * cols + goal[1]
    R = np.full((S, A), float(step_reward)) + (goal_reward * P_flat[:, [goal_state]].toarray()).reshape(S, A)
    terminal = np.zeros(S, dtype=bool)
    terminal[goal_state] = True
    initial = np.zeros(S)
    initial[start[0] * cols + start[1]] = 1.0
    P = P_flat if sparse else P_flat.toarray().reshape(S, A, S)
    return FiniteMDP(P, R, gamma, terminal=terminal, initial=initial, grid_shape=(rows, cols))
