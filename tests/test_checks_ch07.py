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


# -- Exercise 7.4: assemble DAgger with a mixed policy -------------------------------------------------
EX74 = r"^Exercise 7\.4 \(assemble DAgger with a mixed policy\): "


def _plain_bc(env_id, expert, demos, rounds, seed):
    """Behaviour cloning on the demonstrations only: the expert is never asked."""
    from irl_course.irl.bc import behaviour_cloning

    return behaviour_cloning(demos, env_id, epochs=40, seed=seed, progress=False).policy


def _bc_on_expert_rollouts(env_id, expert, demos, rounds, seed):
    """The library's shortcut: the expert plays all the episodes, and BC clones them (within the question budget)."""
    from irl_course.irl.bc import behaviour_cloning
    from irl_course.irl.demonstrations import Trajectories, collect

    played = collect(env_id, expert, episodes=rounds, seed=20_000 + seed)
    data = Trajectories(np.concatenate([demos.observations, played.observations]),
                        np.concatenate([demos.actions, np.asarray(played.actions, np.float32).reshape(-1, 1)]),
                        np.concatenate([demos.lengths, played.lengths]))
    return behaviour_cloning(data, env_id, epochs=40, seed=seed, progress=False).policy


def _asks_too_much(env_id, expert, demos, rounds, seed):
    expert(np.zeros((rounds * 200 + 1, 3), np.float32))
    return _plain_bc(env_id, expert, demos, rounds, seed)


def _no_clone(env_id, expert, demos, rounds, seed):
    expert(demos.observations[:5].copy())
    return lambda obs: np.zeros(1, np.float32)


@pytest.mark.parametrize("bug, message", [
    (stub, "not implemented yet"),
    (_plain_bc, "never asked the expert"),
    (_asks_too_much, "the budget is rounds"),
    (lambda env_id, expert, demos, rounds, seed: (expert(np.zeros((1, 3), np.float32)), "policy")[-1],
     "return the final policy"),
    (_no_clone, "behaviour_cloning never ran"),
    (_bc_on_expert_rollouts, "100% of the actions are the ones that were executed"),
], ids=["stub", "plain BC", "too many questions", "returns a string", "no behaviour_cloning",
        "BC on expert rollouts"])
def test_train_dagger_rejects_the_stub_and_broken_loops(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=EX74 + ".*" + message):
        ch07.train_dagger(bug, seeds=(0, 1))


def test_executed_fraction_tells_rollouts_from_relabelled_states():
    """Recorded Pendulum rollouts are 100 % executed actions; the same states with other labels are not."""
    from irl_course.irl.demonstrations import Trajectories

    demos = ch07.pendulum_demos(2)
    assert ch07.executed_fraction(demos) == 1.0
    relabelled = Trajectories(demos.observations, np.clip(demos.actions + 0.5, -2, 2), demos.lengths)
    assert ch07.executed_fraction(relabelled) < 0.5


@pytest.mark.learning
@pytest.mark.parametrize("old, new", [
    # each round trains on the demonstrations and the latest episode only: the data are not aggregated
    ("        data = Trajectories(np.concatenate([data.observations,",
     "        data = demos if k == rounds else data\n"
     "        data = Trajectories(np.concatenate([data.observations,"),
    # every round's episode is played with the first clone, BC on the demonstrations, not the newest one
    ("        clone = behaviour_cloning(data, env_id, epochs=epochs, seed=seed, progress=False)\n",
     "        clone = behaviour_cloning(demos, env_id, epochs=epochs, seed=seed, progress=False)\n"),
], ids=["the data are not aggregated", "the first clone plays every round"])
# Measured on seeds 0-2 (OMP_NUM_THREADS=1): not aggregated -1590, -1558, -1363; the first clone plays -1380, -1404,
# -1062; the solution -170, -193, -194, -194 on seeds 0-3.
def test_train_dagger_rejects_a_planted_bug(old, new):
    """One planted bug in the solution loop, one training run (seeds (0, 1): the first failure decides)."""
    from assembled_agents import solution_function
    from portable import seeds

    buggy = solution_function("07_imitation_and_gail.ipynb", "train_dagger", replace=(old, new))
    with pytest.raises(ExerciseCheckFailed, match=EX74 + "the final policy did not learn"):
        ch07.train_dagger(buggy, seeds=seeds(0, 1))


@pytest.mark.learning
def test_train_dagger_passes_the_notebook_solution(capsys):
    """The solution loop of exercises/solutions/07 passes the check (2 of 3 seeds reach the bar) on shifted seeds."""
    from assembled_agents import solution_function
    from portable import rerun_only, seeds

    rerun_only("exercise 7.4 (assemble DAgger with a mixed policy), the solution")
    ch07.train_dagger(solution_function("07_imitation_and_gail.ipynb", "train_dagger"), seeds=seeds(0, 1, 2))
    assert "\u2714 Exercise 7.4" in capsys.readouterr().out
