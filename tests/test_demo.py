"""The course tour runs end to end and reports real numbers."""

import os
import re
import subprocess
import sys

from notebook_runner import ROOT


def test_demo_runs_and_saves_figures(tmp_path):
    env = {**os.environ, "IRL_COURSE_OUTPUTS": str(tmp_path)}
    done = subprocess.run([sys.executable, "-m", "irl_course", "demo", "--seed", "1"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Chapter 01" in done.stdout and "Chapter 02" in done.stdout and "Tour finished" in done.stdout
    assert "Chapter 08" in done.stdout and "1. I-MP 1  S = 1.609" in done.stdout
    # the model's prediction and the measured success rate must agree within 4 standard errors
    for predicted, measured, se in re.findall(r"predicts P\(goal\) = ([\d.]+); \d+ episodes measured ([\d.]+) \+/- ([\d.]+)",
                                              done.stdout):
        assert abs(float(predicted) - float(measured)) < 4 * float(se)
    assert (tmp_path / "ch01_frozenlake_value_iteration.png").stat().st_size > 10_000
    greedy = float(re.search(r"greedy return over 10 episodes: ([\d.]+)", done.stdout).group(1))
    assert greedy >= 100  # chapter 03: a 12k-step DQN run is far above random play (~22); seed-sensitive, so no more
    final_ppo = float(re.search(r"PPO on CartPole-v1: final deterministic 10-episode evaluation ([\d.]+)", done.stdout).group(1))
    assert final_ppo >= 300  # chapter 04: 25k PPO steps (seeds 0-3 end at 395-500; random play ~22)
    first, final = (float(x) for x in re.search(
        r"deterministic return over 5 episodes: (-?\d+) after 500 steps, (-?\d+) \+-", done.stdout).groups())
    assert final > -1000 and final > first + 200  # chapter 05: SAC beats a random policy (about -1200) by a margin
    # chapter 06: the recovered reward explains the expert and reproduces its path
    assert "expert optimal in all states: True" in done.stdout
    assert "greedy path under recovered reward = expert path: True" in done.stdout
    assert "LP step w/|w| = [-0.577 -0.577 -0.577]" in done.stdout      # the thesis's Pendulum result, explained
    pendulum = float(re.search(r"on the recovered reward \([\d.]+ s\): true return (-?\d+)", done.stdout).group(1))
    assert pendulum > -400  # SAC on the projection step's reward swings the pendulum up (random: about -1200)
    assert "check_env: 5/5 irl_course envs pass" in done.stdout  # chapter 10
    expert, bc10 = (float(x) for x in re.search(
        r"BC on CartPole-v1: expert return ([\d.]+).*BC\(10 traj\) return ([\d.]+)", done.stdout).groups())
    assert bc10 >= 0.9 * expert  # chapter 07: cloning 10 expert trajectories recovers the expert
    gail_return, control = (float(x) for x in re.search(
        r"GAIL on CartPole-v1 \(fixed 500-step horizon.*greedy return ([\d.]+); untrained-discriminator control ([\d.]+)",
        done.stdout).groups())
    assert gail_return > 3 * control  # chapter 07: the trained discriminator's reward teaches; the untrained one does not
    # chapter 09: 12 noisy poses calibrate X to within a few millimetres of the truth
    mm, deg = (float(x) for x in re.search(r"true error of X: ([\d.]+) mm, ([\d.]+) deg", done.stdout).groups())
    assert mm < 5.0 and deg < 0.5
    assert (tmp_path / "ch02_cliffwalking_sarsa_vs_q_learning.png").stat().st_size > 10_000
    sarsa, q_learning = (float(x) for x in re.findall(r"last 100 episodes\s+(-?[\d.]+)", done.stdout))
    assert sarsa > q_learning  # Sarsa's safe path earns more online
    q_line = next(line for line in done.stdout.splitlines() if line.strip().startswith("Q-learning:"))
    assert "10/10 runs, path lengths [13]" in q_line
