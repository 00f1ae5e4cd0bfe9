"""Deep reinforcement learning (chapters 03-05): DQN and its improvements, VPG, TRPO, PPO, DDPG, SAC.

Nothing is here yet; the chapters' issues fill it in."""
