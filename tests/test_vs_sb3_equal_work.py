"""benchmarks/vs_sb3.py compares equal work: both libraries get the same learning_starts, gradient steps per env
step, networks and batch sizes; and every trainer reports the CPU seconds its training and evaluations took."""

import inspect

import pytest

from benchmarks import vs_sb3


def sb3_net(algorithm):
    return vs_sb3.SB3[algorithm].get("policy_kwargs", {}).get("net_arch", [64, 64])   # SB3's MlpPolicy default


@pytest.mark.parametrize("algorithm", sorted(vs_sb3.ALGORITHMS))
def test_both_libraries_get_the_same_work(algorithm):
    course, sb3 = vs_sb3.COURSE[algorithm], vs_sb3.SB3[algorithm]
    hidden = course.get("hidden", course.get("critic_hidden"))
    assert list(hidden) == sb3_net(algorithm)
    if algorithm == "ddpg":
        assert list(course["actor_hidden"]) == sb3_net(algorithm)
    if algorithm in ("ppo", "trpo"):
        assert (course["n_envs"], course["n_steps"], course["gamma"], course["gae_lambda"]) == \
            (sb3["n_envs"], sb3["n_steps"], sb3["gamma"], sb3["gae_lambda"])
    if algorithm == "ppo":
        assert (course["batch_size"], course["n_epochs"]) == (sb3["batch_size"], sb3["n_epochs"])
    if algorithm == "trpo":
        assert (course["vf_batch_size"], course["vf_epochs"], course["cg_iters"], course["damping"],
                course["backtrack_iters"], course["max_kl"]) == \
            (sb3["batch_size"], sb3["n_critic_updates"], sb3["cg_max_steps"], sb3["cg_damping"],
             sb3["line_search_max_iter"], sb3["target_kl"])
        assert sb3["line_search_shrinking_factor"] == inspect.signature(
            __import__("irl_course.deep.trpo", fromlist=["trpo_step"]).trpo_step).parameters["backtrack_coef"].default
    if algorithm in ("dqn", "ddpg", "sac", "td3"):
        assert course["batch_size"] == sb3["batch_size"] and course["gamma"] == sb3["gamma"]
    if algorithm == "dqn":
        for key in ("learning_starts", "train_freq", "gradient_steps", "target_update_interval"):
            assert course[key] == sb3[key], key
    if algorithm in ("ddpg", "td3"):
        assert course["learning_starts"] == sb3["learning_starts"]
        assert (course["train_every"], sb3["train_freq"], sb3["gradient_steps"]) == (1, 1, 1)
    if algorithm == "sac":   # SB3 updates after learning_starts steps, the course once a batch is stored too
        assert sb3["learning_starts"] + 1 == max(course["learning_starts"] + 1, course["batch_size"])


def test_the_course_gradient_step_count_follows_update_due():
    # DDPG: steps 1,001 .. 15,000 each take one gradient step
    assert vs_sb3.gradient_steps("ddpg", 15_000) == 14_000
    assert vs_sb3.gradient_steps("sac", 8_000) == 8_000 - 255
    assert vs_sb3.gradient_steps("ppo", 25_000) is None


def test_every_trainer_reports_training_and_evaluation_cpu():
    from irl_course.deep import ddpg, dqn, ppo

    runs = [dqn("CartPole-v1", total_steps=300, learning_starts=100, train_freq=50, gradient_steps=2, batch_size=16,
                hidden=(16,), eval_every=150, eval_episodes=2, progress=False),
            ppo("CartPole-v1", total_steps=256, n_envs=2, n_steps=64, batch_size=64, n_epochs=1, hidden=(16,),
                eval_every=128, eval_episodes=2, progress=False),
            ddpg("Pendulum-v1", total_steps=120, learning_starts=50, batch_size=16, actor_hidden=(16,),
                 critic_hidden=(16,), eval_every=60, eval_episodes=2, progress=False)]
    for result in runs:
        assert 0 < result.cpu_seconds < 60 and 0 < result.eval_cpu_seconds < 60
