"""DDPG, TD3 and SAC start their gradient steps by one rule (issue 15): after the ``learning_starts``
random steps, and only once the replay buffer holds one minibatch (``batch_size`` transitions).

Every update is logged with ``log_every=1``, so ``history["log_steps"]`` lists the env steps that were
followed by an update. Step t has stored t transitions (the buffer is larger than the run).
"""

import numpy as np
import pytest

from irl_course.deep.ddpg import ddpg, update_due
from irl_course.deep.sac import sac
from irl_course.deep.td3 import td3

TINY = {
    "ddpg": (ddpg, dict(actor_hidden=(8,), critic_hidden=(8,))),
    "td3": (td3, dict(hidden=(8,))),
    "sac-v1": (sac, dict(hidden=(8,), variant="v1")),
    "sac-v2": (sac, dict(hidden=(8,), variant="v2")),
}


def updated_steps(name: str, *, total_steps: int, learning_starts: int, batch_size: int) -> np.ndarray:
    algorithm, kw = TINY[name]
    result = algorithm("Pendulum-v1", total_steps=total_steps, seed=0, learning_starts=learning_starts,
                       batch_size=batch_size, buffer_size=1_000, eval_every=0, log_every=1, progress=False, **kw)
    return result.history["log_steps"]


@pytest.mark.parametrize("name", sorted(TINY))
def test_no_update_before_the_buffer_holds_one_batch(name):
    """learning_starts (5) < batch_size (32): the first update follows step 32, not step 6."""
    steps = updated_steps(name, total_steps=40, learning_starts=5, batch_size=32)
    assert steps.tolist() == list(range(32, 41)), f"{name} updated at steps {steps.tolist()}"


@pytest.mark.parametrize("name", sorted(TINY))
def test_no_update_during_the_random_warm_up(name):
    """learning_starts (20) > batch_size (8): the first update follows step 21."""
    steps = updated_steps(name, total_steps=30, learning_starts=20, batch_size=8)
    assert steps.tolist() == list(range(21, 31)), f"{name} updated at steps {steps.tolist()}"


def test_the_rule():
    assert [t for t in range(1, 50) if update_due(t, t, learning_starts=5, batch_size=32)][0] == 32
    assert [t for t in range(1, 50) if update_due(t, t, learning_starts=40, batch_size=32)][0] == 41
    assert not update_due(100, 31, learning_starts=0, batch_size=32)      # a buffer short of one batch


@pytest.mark.parametrize("name", sorted(TINY))
def test_a_buffer_smaller_than_a_batch_is_refused(name):
    algorithm, kw = TINY[name]
    with pytest.raises(ValueError, match="batch_size <= buffer_size"):
        algorithm("Pendulum-v1", total_steps=10, batch_size=64, buffer_size=32, eval_every=0, progress=False, **kw)


@pytest.mark.parametrize("name", sorted(TINY))
def test_train_every_k_updates_on_every_kth_step_only(name):
    """train_every=3 after a warm-up of 20 (batch 8): updates follow steps 21, 24, 27, 30 (t % 3 == 0)."""
    algorithm, kw = TINY[name]
    result = algorithm("Pendulum-v1", total_steps=31, seed=0, learning_starts=20, batch_size=8, buffer_size=1_000,
                       eval_every=0, log_every=1, train_every=3, progress=False, **kw)
    assert result.history["log_steps"].tolist() == [21, 24, 27, 30], name
    assert result.config["updates_per_step"] == pytest.approx(1 / 3)


def test_train_every_must_be_a_positive_int():
    with pytest.raises(ValueError, match="train_every"):
        ddpg("Pendulum-v1", total_steps=10, train_every=0, eval_every=0, progress=False)
    assert [t for t in range(1, 13) if update_due(t, t, learning_starts=0, batch_size=1, train_every=4)] == [4, 8, 12]
