"""Expert demonstrations as arrays (thesis section 3.4.1): what every IRL method of chapter 06 reads.

A set of demonstrations is a handful of episodes of different lengths. :class:`Trajectories` keeps
them concatenated, the way Gymnasium hands them out, one episode after another:

=================  ===================  ====================================================
``observations``   (sum(T_i) + E, ...)  s_0 .. s_T of every episode (one more than actions)
``actions``        (sum(T_i), ...)      a_0 .. a_{T-1} of every episode
``lengths``        (E,) int             T_i, the number of actions of episode i
``rewards``        (sum(T_i),) or None  r_1 .. r_T, when the demonstrator's reward is known
``terminated``     (E,) bool            whether episode i ended in a terminal state
=================  ===================  ====================================================

Construction checks all of this and says what is wrong. :meth:`Trajectories.save` and
:meth:`Trajectories.load` use a plain ``.npz`` file (loaded with ``allow_pickle=False``), and
:func:`collect` rolls a policy out into a new set.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from irl_course.utils.atomic import atomic_write
from irl_course.utils.envs import make_env, rollout


@dataclass(frozen=True, eq=False)
class Trajectories:
    """Validated demonstrations; see the module docstring for the layout. Build one with
    :meth:`from_episodes` (a list of per-episode arrays) or :func:`collect` (by rolling out a policy)."""

    observations: np.ndarray
    actions: np.ndarray
    lengths: np.ndarray
    rewards: np.ndarray | None = None
    terminated: np.ndarray | None = None

    def __post_init__(self):
        obs, act = np.asarray(self.observations), np.asarray(self.actions)
        lengths = np.asarray(self.lengths)
        if lengths.ndim != 1 or lengths.size == 0:
            raise ValueError(f"lengths must be a non-empty 1-D array (one entry per episode), got shape "
                             f"{lengths.shape}: an expert set needs at least one episode")
        if lengths.dtype.kind not in "iu" or np.any(lengths < 0):
            raise ValueError(f"lengths must be non-negative integers (actions per episode), got {lengths.tolist()[:8]}")
        E, T = lengths.size, int(lengths.sum())
        if obs.ndim == 0 or obs.shape[0] != T + E:
            raise ValueError(
                f"observations must hold one more entry than actions per episode: {E} episodes with {T} actions "
                f"need {T + E} observations, got {obs.shape[0] if obs.ndim else 'a scalar'}")
        if act.ndim == 0 or act.shape[0] != T:
            got = act.shape[0] if act.ndim else "a scalar"
            raise ValueError(f"actions must hold sum(lengths) = {T} entries, got {got}")
        for name, arr in (("observations", obs), ("actions", act)):
            if arr.dtype.kind not in "biuf":
                raise TypeError(f"{name} must be numeric, got dtype {arr.dtype}")
            if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} contain NaN or infinite values (first at row {_first_bad_row(arr)})")
        rewards = None
        if self.rewards is not None:
            kind = np.asarray(self.rewards).dtype.kind
            if kind not in "biuf":     # complex, dates, durations, text would be converted silently
                raise TypeError(f"rewards must be real numbers, got dtype {np.asarray(self.rewards).dtype}")
            rewards = np.asarray(self.rewards, dtype=float)
            if rewards.shape != (T,):
                raise ValueError(f"rewards must have shape ({T},), one per action, got {rewards.shape}")
            if not np.all(np.isfinite(rewards)):
                raise ValueError("rewards contain NaN or infinite values")
        terminated = np.zeros(E, dtype=bool) if self.terminated is None else np.asarray(self.terminated)
        if terminated.shape != (E,) or terminated.dtype != bool:
            raise ValueError(f"terminated must be a boolean array of shape ({E},), "
                             f"got {terminated.dtype} {terminated.shape}")
        for name, value in (("observations", obs), ("actions", act), ("lengths", lengths.astype(np.int64)),
                            ("rewards", rewards), ("terminated", terminated)):
            if value is not None:
                value = value.copy()
                value.setflags(write=False)  # frozen means frozen: nobody can edit past the checks
            object.__setattr__(self, name, value)

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_episodes(cls, observations: Sequence, actions: Sequence, rewards: Sequence | None = None,
                      terminated: Sequence[bool] | None = None) -> "Trajectories":
        """From per-episode sequences: ``observations[i]`` has one entry more than ``actions[i]``."""
        if len(observations) == 0:
            raise ValueError("no episodes given: an expert set needs at least one episode")
        if len(observations) != len(actions):
            raise ValueError(f"got {len(observations)} observation sequences but {len(actions)} action sequences")
        obs = [np.asarray(o) for o in observations]
        act = [np.asarray(a) for a in actions]
        for i, (o, a) in enumerate(zip(obs, act)):
            if o.ndim == 0 or a.ndim == 0 or len(o) != len(a) + 1:
                raise ValueError(f"episode {i}: len(observations) must be len(actions) + 1, got "
                                 f"{len(o) if o.ndim else 'a scalar'} and {len(a) if a.ndim else 'a scalar'}")
            if o.shape[1:] != obs[0].shape[1:] or a.shape[1:] != act[0].shape[1:]:
                raise ValueError(f"episode {i}: observation/action shape {o.shape[1:]}/{a.shape[1:]} differs from "
                                 f"episode 0's {obs[0].shape[1:]}/{act[0].shape[1:]}")
        lengths = np.array([len(a) for a in act], dtype=np.int64)
        rew = None
        if rewards is not None:
            if len(rewards) != len(act):
                raise ValueError(f"got {len(rewards)} reward sequences for {len(act)} episodes")
            for i, (r, a) in enumerate(zip(rewards, act)):
                if len(r) != len(a):
                    raise ValueError(f"episode {i}: {len(r)} rewards for {len(a)} actions")
            rew = np.concatenate([np.asarray(r, dtype=float) for r in rewards])
        term = None if terminated is None else np.asarray(terminated, dtype=bool)
        return cls(np.concatenate(obs), np.concatenate(act), lengths, rew, term)

    # -- views -------------------------------------------------------------------------------
    @property
    def n_episodes(self) -> int:
        return int(self.lengths.size)

    @property
    def n_steps(self) -> int:
        return int(self.lengths.sum())

    def __len__(self) -> int:
        return self.n_episodes

    def obs_starts(self) -> np.ndarray:
        """Index of s_0 of every episode in :attr:`observations`."""
        return np.concatenate([[0], np.cumsum(self.lengths + 1)[:-1]])

    def time_steps(self) -> np.ndarray:
        """t of every row of :attr:`observations` (0 at each episode's start), shape (n_steps + E,)."""
        return np.arange(self.observations.shape[0]) - np.repeat(self.obs_starts(), self.lengths + 1)

    def episode(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(observations, actions) of episode ``i``."""
        if not 0 <= i < self.n_episodes:
            raise IndexError(f"episode {i} out of range: there are {self.n_episodes}")
        o0, a0 = int(self.obs_starts()[i]), int(self.lengths[:i].sum())
        T = int(self.lengths[i])
        return self.observations[o0:o0 + T + 1], self.actions[a0:a0 + T]

    def __iter__(self) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        return (self.episode(i) for i in range(self.n_episodes))

    def __repr__(self) -> str:
        return (f"Trajectories(episodes={self.n_episodes}, steps={self.n_steps}, "
                f"obs shape={self.observations.shape[1:]}, rewards={'yes' if self.rewards is not None else 'no'})")

    # -- files -------------------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write a ``.npz`` file (plain arrays, no pickles), atomically (an interrupted save keeps the old file)."""
        path = Path(path)
        path = path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
        arrays = {"observations": self.observations, "actions": self.actions, "lengths": self.lengths,
                  "terminated": self.terminated}
        if self.rewards is not None:
            arrays["rewards"] = self.rewards
        with atomic_write(path) as f:
            np.savez(f, **arrays)
        return path

    @classmethod
    def load(cls, path) -> "Trajectories":
        """Read a file written by :meth:`save`; validated like any other construction. A file that is not a
        readable ``.npz`` (truncated, corrupted, another format) raises ``ValueError`` naming it."""
        try:
            with np.load(path, allow_pickle=False) as data:
                if not hasattr(data, "files"):
                    raise ValueError(f"{path} is not a Trajectories file: a single .npy array, not an .npz archive")
                missing = {"observations", "actions", "lengths"} - set(data.files)
                if missing:
                    raise ValueError(f"{path} is not a Trajectories file: it lacks {sorted(missing)}")
                arrays = {k: data[k] for k in ("observations", "actions", "lengths", "rewards", "terminated")
                          if k in data.files}
        except (FileNotFoundError, IsADirectoryError, PermissionError, ValueError):
            raise
        except Exception as exc:     # a corrupted archive: BadZipFile, zlib.error, EOFError, NotImplementedError, ...
            raise ValueError(f"{path} is not a readable .npz file ({type(exc).__name__}: {exc})") from None
        return cls(arrays["observations"], arrays["actions"], arrays["lengths"], arrays.get("rewards"),
                   arrays.get("terminated"))


def collect(env, policy, *, episodes: int, seed: int = 0, max_steps: int | None = None) -> Trajectories:
    """Roll ``policy`` out for ``episodes`` episodes (reset seeds ``seed, seed + 1, ...``).

    ``policy`` is anything :func:`irl_course.rollout` accepts: a callable ``obs -> action``, an int
    array indexed by state, or ``None`` for random actions.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, numbers.Integral) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    env = make_env(env)
    runs = [rollout(env, policy, seed=seed + i, max_steps=max_steps) for i in range(episodes)]
    return Trajectories.from_episodes([r.observations for r in runs], [r.actions for r in runs],
                                      [r.rewards for r in runs], [r.terminated for r in runs])


def _first_bad_row(arr: np.ndarray) -> int:
    bad = ~np.isfinite(arr.reshape(arr.shape[0], -1)).all(axis=1)
    return int(np.flatnonzero(bad)[0])
