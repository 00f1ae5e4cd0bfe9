"""The chapter 10 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch10
from irl_course.robot.envs.ur5_kinematics import ALPHA, A, D

MOVES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


def rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def good_dh(theta, d, a, alpha):
    return rz(theta) @ trans(0, 0, d) @ trans(a, 0, 0) @ rx(alpha)


def x_before_z_dh(theta, d, a, alpha):  # planted: the DH order reversed
    return rx(alpha) @ trans(a, 0, 0) @ trans(0, 0, d) @ rz(theta)


def make_fk(dh=good_dh, *, reversed_product=False):
    def forward_kinematics(q):
        T = np.eye(4)
        for i in range(6):
            Ti = dh(q[i], D[i], A[i], ALPHA[i])
            T = Ti @ T if reversed_product else T @ Ti
        return T
    return forward_kinematics


def good_reward(tcp, goal):
    return -np.linalg.norm(np.asarray(goal) - np.asarray(tcp), axis=-1)


def make_step(*, reward_before_move=False, axes_swapped=False, fixed_step=False):
    def tcp_step(tcp, goal, action, step_size=0.02, tolerance=0.02):
        moves = MOVES[[2, 3, 0, 1, 4, 5]] if axes_swapped else MOVES
        new = tcp + (0.02 if fixed_step else step_size) * moves[action]
        distance = float(np.linalg.norm(goal - (tcp if reward_before_move else new)))
        return new, -distance, bool(distance <= tolerance)
    return tcp_step


def stub(*args, **kwargs):
    raise NotImplementedError


def test_correct_answers_pass(capsys):
    ch10.dh_transform(good_dh)
    ch10.forward_kinematics(make_fk())
    ch10.reach_reward(good_reward)
    ch10.tcp_step(make_step())
    assert capsys.readouterr().out.count("\u2714") == 4


@pytest.mark.parametrize("check", [ch10.dh_transform, ch10.forward_kinematics, ch10.reach_reward, ch10.tcp_step])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


def test_dh_order_bug_is_caught():
    with pytest.raises(ExerciseCheckFailed, match="dh_transform"):
        ch10.dh_transform(x_before_z_dh)
    with pytest.raises(ExerciseCheckFailed, match="dh_transform"):
        ch10.dh_transform(lambda theta, d, a, alpha: good_dh(theta, d, a, alpha).tolist())  # a list, not an array


def test_fk_bugs_are_caught():
    with pytest.raises(ExerciseCheckFailed, match="TCP position"):
        ch10.forward_kinematics(make_fk(x_before_z_dh))
    with pytest.raises(ExerciseCheckFailed, match="forward_kinematics"):
        ch10.forward_kinematics(make_fk(reversed_product=True))
    with pytest.raises(ExerciseCheckFailed, match="shape"):
        ch10.forward_kinematics(lambda q: make_fk()(q)[:3, 3])  # only the position


def test_reward_bugs_are_caught():
    with pytest.raises(ExerciseCheckFailed, match="expected -0.5"):
        ch10.reach_reward(lambda tcp, goal: -good_reward(tcp, goal))  # wrong sign
    with pytest.raises(ExerciseCheckFailed, match="expected -0.5"):
        ch10.reach_reward(lambda tcp, goal: -np.sum((np.asarray(goal) - tcp) ** 2, axis=-1))  # squared
    with pytest.raises(ExerciseCheckFailed, match=r"\(7, 3\)"):
        ch10.reach_reward(lambda tcp, goal: -float(np.linalg.norm(goal - tcp)))  # not vectorised


def test_step_bugs_are_caught():
    with pytest.raises(ExerciseCheckFailed, match="reward"):
        ch10.tcp_step(make_step(reward_before_move=True))
    with pytest.raises(ExerciseCheckFailed, match="new_tcp for action 0"):
        ch10.tcp_step(make_step(axes_swapped=True))
    with pytest.raises(ExerciseCheckFailed, match="step_size"):
        ch10.tcp_step(make_step(fixed_step=True))
