"""The robotics parts (chapters 08-11): the RLC scoring tool, SE(3) and hand-eye calibration, and the
Gymnasium environments of the meat-hook task.

Nothing is here yet; the chapters' issues fill it in."""
