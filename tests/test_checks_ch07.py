"""The chapter 07 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch07


def good_d_loss(d_e, d_p):
    return float(-np.mean(np.log(d_e)) - np.mean(np.log(1 - d_p)))


def good_reward(d):
    return -np.log(1 - d)


def good_bc(logits, actions):
    z = logits - logits.max(axis=1, keepdims=True)
    log_p = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
    return float(-np.mean(log_p[np.arange(len(actions)), actions]))


def stub(*args, **kwargs):
    raise NotImplementedError


def test_correct_answers_pass(capsys):
    ch07.discriminator_loss(good_d_loss)
    ch07.gail_reward(good_reward)
    ch07.bc_loss(good_bc)
    assert capsys.readouterr().out.count("passed") == 3


@pytest.mark.parametrize("check", [ch07.discriminator_loss, ch07.gail_reward, ch07.bc_loss])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


def test_labels_swapped_is_caught():
    with pytest.raises(ExerciseCheckFailed, match="expected"):
        ch07.discriminator_loss(lambda d_e, d_p: float(-np.mean(np.log(1 - d_e)) - np.mean(np.log(d_p))))


def test_reward_sign_flipped_is_caught():
    with pytest.raises(ExerciseCheckFailed, match="sign flipped"):
        ch07.gail_reward(lambda d: np.log(1 - d))
    with pytest.raises(ExerciseCheckFailed, match="sign flipped"):
        ch07.gail_reward(lambda d: np.log(d))  # log D: the other reward, always negative
    with pytest.raises(ExerciseCheckFailed, match="numpy array"):
        ch07.gail_reward(lambda d: (-np.log(1 - d)).tolist())


def test_bc_loss_bugs_are_caught():
    def naive(logits, actions):  # unstable softmax: overflows on the 1000-logit row
        p = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
        return float(-np.mean(np.log(p[np.arange(len(actions)), actions])))

    def summed(logits, actions):  # sum instead of mean
        return good_bc(logits, actions) * len(actions)

    def wrong_axis(logits, actions):  # softmax over the batch axis
        z = logits - logits.max(axis=0, keepdims=True)
        log_p = z - np.log(np.exp(z).sum(axis=0, keepdims=True))
        return float(-np.mean(log_p[np.arange(len(actions)), actions]))

    for bug in (summed, wrong_axis):
        with pytest.raises(ExerciseCheckFailed):
            ch07.bc_loss(bug)
    with np.errstate(all="ignore"), pytest.raises(ExerciseCheckFailed):
        ch07.bc_loss(naive)


# -- Exercise 7.4: assemble DAgger -------------------------------------------------------------
def _plain_bc(env_id, expert, demos, rounds, seed):
    """Behaviour cloning on the demonstrations only: the expert is never asked."""
    from irl_course.irl.bc import behaviour_cloning

    return behaviour_cloning(demos, env_id, epochs=40, seed=seed, progress=False).policy


def _asks_too_much(env_id, expert, demos, rounds, seed):
    expert(np.zeros((rounds * 200 + 1, 3), np.float32))
    return _plain_bc(env_id, expert, demos, rounds, seed)


@pytest.mark.parametrize("bug, message", [
    (stub, "not implemented yet"),
    (_plain_bc, "never asked the expert"),
    (_asks_too_much, "the budget is rounds"),
    (lambda env_id, expert, demos, rounds, seed: (expert(np.zeros((1, 3), np.float32)), "policy")[-1],
     "return the final policy"),
])
def test_train_dagger_rejects_the_stub_and_broken_loops(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=r"^Exercise 7\.4 \(assemble DAgger\): .*" + message):
        ch07.train_dagger(bug, seeds=(0, 1))


@pytest.mark.learning
@pytest.mark.parametrize("old, new", [
    # the learner's own actions kept as labels; the expert is still asked (and ignored), so only learning can tell
    ("        labels = np.asarray(expert(visited.observations[keep]), np.float32).reshape(-1, 1)\n",
     "        expert(visited.observations[keep])\n"
     "        labels = np.asarray(visited.actions, np.float32).reshape(-1, 1)\n"),
    # each round trains on the demonstrations and the latest episode only: the data are not aggregated
    ("        data = Trajectories(np.concatenate([data.observations,",
     "        data = demos if k == rounds - 1 else data\n"
     "        data = Trajectories(np.concatenate([data.observations,"),
], ids=["learner's own actions as labels", "the last round forgets the aggregated data"])
def test_train_dagger_rejects_a_planted_bug(old, new):
    """One planted bug in the solution loop, one training run (seeds (0, 1): the first failure decides)."""
    from assembled_agents import solution_function
    from portable import seeds

    buggy = solution_function("07_imitation_and_gail.ipynb", "train_dagger", replace=(old, new))
    with pytest.raises(ExerciseCheckFailed, match=r"^Exercise 7\.4 \(assemble DAgger\): the final policy did not learn"):
        ch07.train_dagger(buggy, seeds=seeds(0, 1))


@pytest.mark.learning
def test_train_dagger_passes_the_notebook_solution(capsys):
    """The solution loop of exercises/solutions/07 passes the check (2 of 3 seeds reach the bar) on shifted seeds."""
    from assembled_agents import solution_function
    from portable import rerun_only, seeds

    rerun_only("exercise 7.4 (assemble DAgger), the solution")
    ch07.train_dagger(solution_function("07_imitation_and_gail.ipynb", "train_dagger"), seeds=seeds(0, 1, 2))
    assert "\u2714 Exercise 7.4" in capsys.readouterr().out
