"""The gridworlds of the linear-IRL papers: no goal that ends the episode, just a reward map and wind.

Ng and Russell (2000) and Abbeel and Ng (2004) both use a grid where an action moves one cell in its
direction with probability 1 - wind and in a uniformly random direction (one of the four, the intended
one included) with probability ``wind``; walls keep you in place. There are no terminal states: the
reward r(s) is collected in every state visited, discounted. Actions in the FrozenLake order: left,
down, right, up (as in :func:`irl_course.tabular.gridworld`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from irl_course.tabular.mdp import GRID_MOVES, FiniteMDP


def windy_gridworld(rows: int, cols: int, *, wind: float = 0.3, gamma: float = 0.9, reward=None,
                    initial=None, sparse: bool | None = None) -> FiniteMDP:
    """A rows x cols grid with wind; ``reward`` is r(s) as an array (S,) or (rows, cols), default 0.

    ``initial`` defaults to the uniform distribution over cells. ``sparse`` defaults to S > 2,000.
    """
    if rows < 1 or cols < 1:
        raise ValueError(f"a gridworld needs rows, cols >= 1, got {rows}x{cols}")
    if not 0.0 <= wind <= 1.0:
        raise ValueError(f"wind must be a probability in [0, 1], got {wind}")
    S, A = rows * cols, 4
    r_state = np.zeros(S) if reward is None else np.asarray(reward, dtype=float).ravel()
    if r_state.shape != (S,):
        raise ValueError(f"reward must have {S} entries (one per cell), got shape {np.shape(reward)}")
    r, c = np.divmod(np.arange(S), cols)
    nr = np.clip(r[:, None] + GRID_MOVES[:, 0], 0, rows - 1)
    nc = np.clip(c[:, None] + GRID_MOVES[:, 1], 0, cols - 1)
    target = nr * cols + nc                                    # (S, A): where each move lands
    row_index = np.arange(S * A)
    # intended move with 1 - wind, plus wind/4 for each of the four moves
    data = np.concatenate([np.full(S * A, 1.0 - wind)] + [np.full(S * A, wind / A)] * A)
    cols_index = np.concatenate([target.ravel()] + [np.repeat(target[:, b], A) for b in range(A)])
    P_flat = sp.csr_array((data, (np.tile(row_index, A + 1), cols_index)), shape=(S * A, S))  # duplicates add up
    sparse = S > 2000 if sparse is None else sparse
    P = P_flat if sparse else P_flat.toarray().reshape(S, A, S)
    R = np.repeat(r_state[:, None], A, axis=1)
    return FiniteMDP(P, R, gamma, initial=initial, grid_shape=(rows, cols))


def macro_cell_features(rows: int, cols: int, cell: int) -> np.ndarray:
    """Phi (S, k): one indicator per ``cell`` x ``cell`` macro-cell (Abbeel and Ng 2004, section 5.1)."""
    if rows % cell or cols % cell:
        raise ValueError(f"a {rows}x{cols} grid does not split into {cell}x{cell} macro-cells")
    r, c = np.divmod(np.arange(rows * cols), cols)
    index = (r // cell) * (cols // cell) + c // cell
    return np.eye((rows // cell) * (cols // cell))[index]
