"""Inverse reinforcement learning and imitation (chapters 06-07): LP IRL, apprenticeship learning,
maximum-entropy IRL, behaviour cloning and GAIL.

Nothing is here yet; the chapters' issues fill it in."""
