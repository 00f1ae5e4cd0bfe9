"""The course tour runs end to end and reports real numbers."""

import os
import re
import subprocess
import sys

from notebook_runner import ROOT


def test_demo_runs_and_saves_figures(tmp_path):
    """The tour runs, prints every chapter's result and saves its figures.

    Exact claims are checked where the numbers are the same on every CPU (dynamic programming, tabular
    methods with numpy's seeded generators, the LP, RLC scores, calibration), and "solved" is checked for
    what the tour reads or evaluates from shipped artefacts (the DQN Q-network and the SAC actor on fixed
    reset seeds, the GAIL and Pendulum-IRL runs, the PPO curves). The numbers of the short live torch
    trainings (DQN, PPO, SAC, BC) follow each CPU's own floating-point path for one seed, so here they only
    have to be printed and in range; what such runs must reach is asserted over several seeds by the
    ``learning`` tests (``test_quick_dqn_learns_cartpole``, ``test_ppo_learns_cartpole_on_a_quick_budget``,
    ``test_quick_sac_beats_a_random_policy_on_pendulum``, ``test_sac_on_the_projection_reward_swings_the_pendulum_up``,
    ``test_bc_cartpole_from_10_trajectories_reaches_90_percent_of_expert``,
    ``test_gail_improves_true_return_on_fixed_horizon_cartpole``)."""
    env = {**os.environ, "IRL_COURSE_OUTPUTS": str(tmp_path)}
    done = subprocess.run([sys.executable, "-m", "irl_course", "demo", "--seed", "1"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    assert "Chapter 01" in done.stdout and "Chapter 02" in done.stdout and "Tour finished" in done.stdout
    assert "Chapter 08" in done.stdout and "1. I-MP 1  S = 1.609" in done.stdout
    # the model's prediction and the measured success rate must agree within 4 standard errors
    for predicted, measured, se in re.findall(r"predicts P\(goal\) = ([\d.]+); \d+ episodes measured ([\d.]+) \+/- ([\d.]+)",
                                              done.stdout):
        assert abs(float(predicted) - float(measured)) < 4 * float(se)
    assert (tmp_path / "ch01_frozenlake_value_iteration.png").stat().st_size > 10_000
    greedy = float(re.search(r"greedy return over 10 episodes: ([\d.]+)", done.stdout).group(1))
    assert 0 <= greedy <= 500  # chapter 03's live run: printed; how far above random play (~22) is a learning test's business
    # chapter 03: the shipped Q-network (fixed weights, fixed reset seeds) balances the pole from fresh starts
    shipped_dqn = float(re.search(r"shipped Q-network .* greedy return ([\d.]+) \+- [\d.]+ over 10 fresh episodes",
                                  done.stdout).group(1))
    assert shipped_dqn >= 475
    final_ppo = float(re.search(r"PPO on CartPole-v1: final deterministic 10-episode evaluation ([\d.]+)", done.stdout).group(1))
    assert 0 <= final_ppo <= 500  # chapter 04's live run
    # chapter 04: the shipped PPO curves (pg_cartpole.npz) reach 500 in every seed
    first_500 = re.search(r"shipped runs .*deterministic return 500 first at steps ([^;]+);", done.stdout).group(1)
    assert "never" not in first_500
    first, final = (float(x) for x in re.search(
        r"deterministic return over 5 episodes: (-?\d+) after 500 steps, (-?\d+) \+-", done.stdout).groups())
    assert -2000 < first <= 0 and -2000 < final <= 0  # chapter 05: SAC's return after 500 steps and at the end
    alpha_start, alpha_end = (float(x) for x in re.search(
        r"temperature alpha: ([\d.]+) at step \d+, ([\d.]+) at step", done.stdout).groups())
    assert alpha_end < alpha_start  # the learned temperature falls in every run (test_quick_sac_beats_...)
    # chapter 05: the shipped SAC actor (fixed weights, fixed reset seeds) swings the pendulum up from fresh starts
    shipped_sac = float(re.search(r"shipped SAC actor .* deterministic return (-?\d+) \+- \d+ over 10 fresh episodes",
                                  done.stdout).group(1))
    assert shipped_sac >= -200
    # chapter 06: the recovered reward explains the expert and reproduces its path
    assert "expert optimal in all states: True" in done.stdout
    assert "greedy path under recovered reward = expert path: True" in done.stdout
    assert "LP step w/|w| = [-0.577 -0.577 -0.577]" in done.stdout      # the thesis's Pendulum result, explained
    # chapter 06: the shipped Algorithm 5 run (irl_pendulum.npz): SAC on its recovered reward swings the pendulum up
    pendulum = float(re.search(r"shipped full run .*SAC trained on it: true return (-?\d+) \+-", done.stdout).group(1))
    assert pendulum >= -200
    assert "check_env: 5/5 irl_course envs pass" in done.stdout  # chapter 10
    expert, bc10 = (float(x) for x in re.search(
        r"BC on CartPole-v1: expert return ([\d.]+).*BC\(10 traj\) return ([\d.]+)", done.stdout).groups())
    assert expert >= 475 and 0 <= bc10 <= 500  # chapter 07: the shipped expert, and BC's clone of 10 of its runs
    # chapter 07: the shipped 200k-step GAIL runs from 10 trajectories reach the expert's 500 (read from gail_curves.npz)
    shipped = re.search(r"shipped full runs .*GAIL greedy return over 20 fresh episodes ([\d., ]+); BC", done.stdout)
    assert all(float(g) >= 475 for g in shipped.group(1).split(", "))
    assert done.stdout.count("live, short run") == 3  # the short live runs (DQN, PPO, SAC) are labelled as such
    # chapter 09: 12 noisy poses calibrate X to within a few millimetres of the truth
    mm, deg = (float(x) for x in re.search(r"true error of X: ([\d.]+) mm, ([\d.]+) deg", done.stdout).groups())
    assert mm < 5.0 and deg < 0.5
    # chapter 11: the planner and the ProMP on 5 unseen meat-hook starts, and the shipped grid's LP IRL rows
    planned, promp = (int(x) for x in re.search(
        r"optimal agent under .* success (\d+)%.*\n.*ProMP on the same starts: success (\d+)%", done.stdout).groups())
    assert 0 <= planned <= 100 and 0 <= promp <= 100
    # the shipped grid's DDPG row is named by its solver, not as a planner run
    assert re.search(r"LP IRL with DDPG in the loop \(thesis networks\), N = 2 \(\d+ seeds?\)", done.stdout)
    # chapter 11 shows a learner's result: PPO on the hand-made reward, from the shipped grid
    ppo2 = re.search(r"shipped grid, PPO learning the hand-made reward, N = 2 \(\d+ seeds\): success (\d+) %", done.stdout)
    assert ppo2 and int(ppo2.group(1)) >= 95
    assert "planner in the loop, DDPG" not in done.stdout
    assert (tmp_path / "ch11_meat_hook_paths.png").stat().st_size > 10_000
    assert (tmp_path / "ch02_cliffwalking_sarsa_vs_q_learning.png").stat().st_size > 10_000
    sarsa, q_learning = (float(x) for x in re.findall(r"last 100 episodes\s+(-?[\d.]+)", done.stdout))
    assert sarsa > q_learning  # Sarsa's safe path earns more online
    q_line = next(line for line in done.stdout.splitlines() if line.strip().startswith("Q-learning:"))
    assert "5/5 runs, path lengths [13]" in q_line
