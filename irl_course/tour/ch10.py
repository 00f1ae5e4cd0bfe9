"""Chapter 10 in the tour: the simulation environments (``demo_step``), and the TCP-sim-to-PyBullet transfer
of thesis section 7.4 (``transfer_step``)."""

from __future__ import annotations

import numpy as np
import torch

from irl_course.deep.actor_critic_nets import DeterministicActor, box_bounds
from irl_course.deep.ddpg import ddpg
from irl_course.robot.envs.transfer import STUDY_DDPG, evaluate_success, make_reach
from irl_course.robot.envs.ur5_kinematics import HOME, inverse_kinematics
from irl_course.robot.envs.ur5_pybullet import UR5ReachEnv


def demo_step(seed: int) -> None:
    """Chapter 10 in 20 s: check_env on all envs, steps/s of the TCP sim and PyBullet UR5, IK error; a frame."""
    import time

    import gymnasium as gym
    import matplotlib.pyplot as plt
    from gymnasium.utils.env_checker import check_env

    from irl_course.robot.envs.registration import ENV_IDS, register_envs
    from irl_course.robot.envs.tcp_sim import BatchedTCPReach
    from irl_course.robot.envs.ur5_kinematics import sample_reachable
    from irl_course.utils import plotting

    register_envs()
    ok = 0
    for env_id in ENV_IDS:
        env = gym.make(env_id, disable_env_checker=True).unwrapped
        check_env(env, skip_render_check=True)
        env.close()
        ok += 1
    print(f"check_env: {ok}/{len(ENV_IDS)} irl_course envs pass")

    def rate(env, n):
        env.reset(seed=seed)
        env.action_space.seed(seed)
        actions = [env.action_space.sample() for _ in range(n)]
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return n / (time.perf_counter() - t0)

    from irl_course.robot.envs.tcp_sim import TCPReachEnv
    tcp_rate = rate(TCPReachEnv(), 5000)
    batch = BatchedTCPReach(1024)
    batch.reset(seed=seed)
    acts = np.random.default_rng(seed).integers(0, 6, size=(100, 1024))
    t0 = time.perf_counter()
    for a in acts:
        batch.step(a)
    batched_rate = acts.size / (time.perf_counter() - t0)
    ur5 = UR5ReachEnv(render_mode="rgb_array")
    ur5_rate = rate(ur5, 500)
    q, targets = sample_reachable(200, np.random.default_rng(seed))
    keep = ur5.task.workspace.contains(targets)
    errs = np.array([inverse_kinematics(t, HOME)[1] for t in targets[keep]])
    print(f"TCP sim: {tcp_rate:,.0f} steps/s single, {batched_rate:,.0f} steps/s batched (1024 envs); "
          f"PyBullet UR5: {ur5_rate:,.0f} steps/s ({1e3 / ur5_rate:.2f} ms/step) (shared CPU)")
    print(f"IK error over {keep.sum()} random reachable targets: max {errs.max() * 1e3:.4f} mm")
    ur5.reset(seed=seed)
    frame = ur5.render()
    ur5.close()
    plotting.use_style()
    fig, ax = plt.subplots(figsize=(4.8, 3.6))
    ax.imshow(frame)
    ax.set_title("UR5Reach-v0: the UR5 at the thesis's start (grey ball: goal)")
    ax.set_xlabel("pixel (-)")
    ax.set_ylabel("pixel (-)")
    ax.grid(False)
    plotting.save_figure(fig, "ch10_ur5_frame")
    plt.close(fig)


def transfer_step(seed: int) -> None:
    """Chapter 10, thesis §7.4 in ~10 s: 3,000 DDPG steps in the TCP sim, then that policy in PyBullet
    against a fresh one."""
    import matplotlib.pyplot as plt

    from irl_course.utils import plotting

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    tcp, ur5 = make_reach("tcp"), make_reach("pybullet")
    try:
        result = ddpg(tcp, total_steps=3_000, seed=seed, eval_every=0, progress=False, **STUDY_DDPG)
        trained = evaluate_success(result.actor, ur5)
        torch.manual_seed(seed + 1)
        low, high = box_bounds(tcp.action_space)
        fresh = evaluate_success(DeterministicActor(tcp.observation_space.shape[0], low, high, (64, 64)), ur5)
    finally:
        tcp.close(), ur5.close()
        torch.set_num_threads(threads)
    print(f"transfer: DDPG trained 3000 steps in the TCP sim ({result.train_seconds:.1f} s) ends {trained[2]:.3f} m "
          f"from random goals in PyBullet (success {trained[0]:.1f}) vs {fresh[2]:.3f} m untrained "
          f"(success {fresh[0]:.1f})")
    plotting.use_style()
    fig, ax = plt.subplots(figsize=(4.8, 3.4))
    ax.bar(["untrained", "TCP-trained"], [fresh[2], trained[2]], color=["C0", "C1"])
    ax.set_ylabel("mean final distance to goal (m)")
    ax.set_xlabel("policy, evaluated in PyBullet (-)")
    ax.set_title("Thesis §7.4: a TCP-sim policy in PyBullet")
    plotting.save_figure(fig, "ch10_transfer_demo")
    plt.close(fig)
