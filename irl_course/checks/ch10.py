"""Checks for exercises/10_simulation_environments.ipynb.

Hand-solved cases used below (standard DH: T = Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)):

* ``dh_transform(0, d, a, 0)`` is a pure translation by (a, 0, d);
* ``dh_transform(pi/2, 0.1, 0.2, pi/2)`` puts the origin at Rot_z(90 deg) (0.2, 0, 0.1) = (0, 0.2, 0.1), and its
  rotation Rot_z(90 deg) Rot_x(90 deg) has columns x = (0, 1, 0), y = (0, 0, 1), z = (1, 0, 0). Rotating about x
  before z (the classic order slip) moves the origin to (0.2, -0.1, 0) instead;
* the UR5 at q = 0 has its TCP at (a2 + a3, -(d4 + d6), d1 - d5) = (-0.81725, -0.19145, -0.005491) m;
* the reach reward is -||goal - tcp||: 0 at the goal, -0.5 half a metre away, -1.084134 from the thesis's start
  to its goal (§7.2.2: "1.08 m").
"""

from __future__ import annotations

import numpy as np

from irl_course.checks import call, exercise, expect_array, expect_scalar, fail, passed
from irl_course.robot.envs import ur5_kinematics as kin

_MOVES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


@exercise("Exercise 10.1 (DH link transform)")
def dh_transform(fn) -> None:
    """Exercise 10.1: ``fn(theta, d, a, alpha)`` returns the 4 x 4 DH link transform."""
    ex = "Exercise 10.1 (DH link transform)"
    hand = {
        (0.0, 0.3, -0.4, 0.0): np.array([[1, 0, 0, -0.4], [0, 1, 0, 0], [0, 0, 1, 0.3], [0, 0, 0, 1.0]]),
        (np.pi / 2, 0.1, 0.2, np.pi / 2): np.array([[0, 0, 1, 0], [1, 0, 0, 0.2], [0, 1, 0, 0.1], [0, 0, 0, 1.0]]),
    }
    for args, answer in hand.items():
        got = call(ex, fn, *args)
        expect_array(ex, f"dh_transform{tuple(round(x, 4) for x in args)}", got, answer, atol=1e-9)
    rng = np.random.default_rng(10)
    cases = rng.uniform(-np.pi, np.pi, size=(4, 4))
    for theta, d, a, alpha in cases:
        got = call(ex, fn, float(theta), float(d), float(a), float(alpha))
        expect_array(ex, f"dh_transform({theta:.3f}, {d:.3f}, {a:.3f}, {alpha:.3f})", got,
                     kin.dh_transform(theta, d, a, alpha), atol=1e-9)
    passed(ex, len(hand) + len(cases))


@exercise("Exercise 10.2 (UR5 forward kinematics)")
def forward_kinematics(fn) -> None:
    """Exercise 10.2: ``fn(q)`` returns the UR5's flange pose T_0_6 (4 x 4) for joint angles q (6,) in rad."""
    ex = "Exercise 10.2 (UR5 forward kinematics)"
    got = call(ex, fn, np.zeros(6))
    expected = kin.forward_kinematics(np.zeros(6))
    expect_array(ex, "the TCP position forward_kinematics(zeros(6))[:3, 3]",
                 got[:3, 3] if isinstance(got, np.ndarray) and got.shape == (4, 4) else got,
                 np.array([-0.81725, -0.19145, -0.005491]), atol=1e-6)
    expect_array(ex, "forward_kinematics(zeros(6))", got, expected, atol=1e-9)
    qs = np.random.default_rng(11).uniform(-np.pi, np.pi, size=(5, 6))
    for q in qs:
        got = call(ex, fn, q.copy())
        expect_array(ex, f"forward_kinematics({np.round(q, 3).tolist()})", got, kin.forward_kinematics(q), atol=1e-9)
    passed(ex, 2 + len(qs))


@exercise("Exercise 10.3 (reach reward)")
def reach_reward(fn) -> None:
    """Exercise 10.3: ``fn(tcp, goal)`` returns -||goal - tcp|| (metres): a float for points (3,), and an
    array (n,) for stacks (n, 3)."""
    ex = "Exercise 10.3 (reach reward)"
    goal = np.array([-0.6829526, 0.01094951, 0.33524344])
    cases = [(goal.copy(), goal, 0.0), (goal + [0.3, 0.4, 0.0], goal, -0.5), (goal - [0.0, 0.0, 0.02], goal, -0.02),
             (np.array([0.03134514, 0.78650704, 0.08298199]), goal, -1.0841340)]
    for tcp, g, answer in cases:
        got = call(ex, fn, tcp, g)
        if isinstance(got, np.ndarray) and got.shape == ():
            got = float(got)
        expect_scalar(ex, f"reach_reward({np.round(tcp, 4).tolist()}, goal)", got, answer, atol=1e-6)
        if answer < 0 and float(got) > 0:
            fail(ex, "the reward is positive: it should be minus the distance (closer = larger reward)")
    tcps = np.random.default_rng(12).uniform(-0.8, 0.8, size=(7, 3))
    got = call(ex, fn, tcps, goal)
    expect_array(ex, "reach_reward(tcps of shape (7, 3), goal)", got, -np.linalg.norm(goal - tcps, axis=1), atol=1e-9)
    passed(ex, len(cases) + 1)


@exercise("Exercise 10.4 (TCP simulation step)")
def tcp_step(fn) -> None:
    """Exercise 10.4: ``fn(tcp, goal, action, step_size=0.02, tolerance=0.02)`` returns
    ``(new_tcp, reward, terminated)`` for one TCP-simulation step with a discrete action (0..5 = +x, -x, +y,
    -y, +z, -z); the reward and the success test use the TCP after the move."""
    ex = "Exercise 10.4 (TCP simulation step)"
    goal = np.array([-0.6829526, 0.01094951, 0.33524344])
    rng = np.random.default_rng(13)
    n = 0
    for action in range(6):
        tcp = goal + rng.uniform(-0.3, 0.3, 3)
        out = call(ex, fn, tcp.copy(), goal, action)
        if not isinstance(out, tuple) or len(out) != 3:
            fail(ex, f"tcp_step should return a tuple (new_tcp, reward, terminated), got {type(out).__name__}")
        new_tcp, reward, terminated = out
        answer = tcp + 0.02 * _MOVES[action]
        expect_array(ex, f"new_tcp for action {action}", new_tcp, answer, atol=1e-12)
        expect_scalar(ex, f"reward for action {action}", reward, -np.linalg.norm(goal - answer), atol=1e-9)
        if not isinstance(terminated, (bool, np.bool_)) or terminated:
            fail(ex, f"terminated should be the bool False this far from the goal, got {terminated!r}")
        n += 1
    # one step from 0.03 m away along -x ends within 0.02 m: success; the distance *before* the move says no
    tcp = goal + np.array([0.03, 0.0, 0.0])
    new_tcp, reward, terminated = call(ex, fn, tcp.copy(), goal, 1)
    expect_scalar(ex, "reward after moving from 0.03 m to 0.01 m from the goal", reward, -0.01, atol=1e-9)
    if not isinstance(terminated, (bool, np.bool_)) or not terminated:
        fail(ex, f"terminated should be True once the TCP is 0.01 m from the goal (tolerance 0.02 m), "
                 f"got {terminated!r}")
    # the step size and tolerance are arguments, not constants
    new_tcp, reward, terminated = call(ex, fn, tcp.copy(), goal, 1, step_size=0.05, tolerance=0.005)
    expect_array(ex, "new_tcp with step_size=0.05", new_tcp, tcp + [-0.05, 0, 0], atol=1e-12)
    if terminated:
        fail(ex, "with tolerance=0.005 a TCP 0.02 m from the goal has not succeeded")
    passed(ex, n + 2)
