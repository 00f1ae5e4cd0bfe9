"""The chapter 11 checks accept correct answers and reject the stub and classic planted bugs."""

from __future__ import annotations

import numpy as np
import pytest

from irl_course.checks import ExerciseCheckFailed, ch11


# -- correct answers (written the way a learner would: loops) -----------------------------------------
def good_running_min(path, viapoints):
    out = np.empty((len(path), len(viapoints)))
    for n, v in enumerate(viapoints):
        best = np.inf
        for t, p in enumerate(path):
            best = min(best, np.linalg.norm(p - v))
            out[t, n] = best
    return out


def distances(path, viapoints):
    return np.linalg.norm(path[:, None, :] - viapoints[None, :, :], axis=-1)


def dtw_table(a, b, *, dist=lambda p, q: np.linalg.norm(p - q), combine=lambda c, best: c + best,
              diagonal=True, boundary=np.inf):
    n, m = len(a), len(b)
    R = np.full((n + 1, m + 1), boundary)
    R[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            previous = [R[i - 1, j], R[i, j - 1]] + ([R[i - 1, j - 1]] if diagonal else [])
            R[i, j] = combine(dist(a[i - 1], b[j - 1]), min(previous))
    return R


def good_dtw(a, b):
    return dtw_table(a, b)[-1, -1]


def no_diagonal(a, b):
    """An unpadded table, first row and column filled by running sums, and no diagonal step."""
    n, m = len(a), len(b)
    c = np.linalg.norm(a[:, None] - b[None], axis=-1)
    D = np.zeros((n, m))
    D[:, 0], D[0, :] = np.cumsum(c[:, 0]), np.cumsum(c[0, :])
    for i in range(1, n):
        for j in range(1, m):
            D[i, j] = c[i, j] + min(D[i - 1, j], D[i, j - 1])
    return D[-1, -1]


def good_resample(traj, n_points):
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(traj, axis=0), axis=1))])
    targets = np.linspace(0.0, s[-1], n_points)
    return np.stack([np.interp(targets, s, traj[:, d]) for d in range(traj.shape[1])], axis=1)


def stub(*args, **kwargs):
    raise NotImplementedError


def test_correct_answers_pass(capsys):
    ch11.running_min_distances(good_running_min)
    ch11.running_min_distances(lambda path, v: np.minimum.accumulate(distances(path, v), axis=0))
    ch11.dtw_distance(good_dtw)
    ch11.resample_by_progress(good_resample)
    assert capsys.readouterr().out.count("\u2714") == 4


def test_library_answers_pass(capsys):
    from irl_course.robot import trajectory_metrics as tm
    from irl_course.robot.envs.meat_hook_task import MeatHookTask

    def task_running_min(path, viapoints):       # the env's own distance code, viapoints as an explicit set
        return np.minimum.accumulate(MeatHookTask(viapoints).viapoint_distances(path), axis=0)

    ch11.running_min_distances(task_running_min)
    ch11.dtw_distance(tm.dtw_distance)
    ch11.resample_by_progress(tm.resample_by_progress)
    assert capsys.readouterr().out.count("\u2714") == 3


def test_running_min_check_compares_with_the_env_observations():
    """The env-replay cases hold the observations' own running minima: the path and the viapoints the
    check hands over give them back, and they are non-increasing and differ from the plain distance."""
    path, viapoints, goal, seen = ch11._replay_observations(4, 0)
    assert seen.shape == (len(path), 4)
    np.testing.assert_allclose(seen, np.minimum.accumulate(distances(path, viapoints), axis=0), atol=1e-6)
    assert np.all(np.diff(seen, axis=0) <= 1e-7)
    assert not np.allclose(seen, distances(path, viapoints), atol=1e-3)
    np.testing.assert_allclose(goal, viapoints[1] - [0.0, 0.0, 0.05])         # v_2 is 5 cm above the hook tip


@pytest.mark.parametrize("check", [ch11.running_min_distances, ch11.dtw_distance, ch11.resample_by_progress])
def test_stub_says_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match="not implemented yet"):
        check(stub)


# -- planted bugs -----------------------------------------------------------------------------
def to_the_goal(path, viapoints):
    from irl_course.robot.envs.meat_hook_task import GOAL
    d_g = np.linalg.norm(path - GOAL, axis=1)
    return np.repeat(np.minimum.accumulate(d_g)[:, None], len(viapoints), axis=1)


@pytest.mark.parametrize("bug, message", [
    (distances, "distance at step t only"),                                              # no running minimum
    (lambda p, v: np.tile(distances(p, v).min(axis=0), (len(p), 1)), "future steps included"),   # min over all t
    (lambda p, v: np.minimum.accumulate(distances(p, v)[::-1], axis=0)[::-1], "s >= t"),          # min over the future
    (lambda p, v: np.minimum.accumulate(distances(p, v) ** 2, axis=0), "squared distances"),
    (lambda p, v: np.minimum.accumulate(((p[:, None] - v[None]) ** 2).sum(-1), axis=0), "squared distances"),
    (lambda p, v: np.minimum.accumulate(distances(p, v), axis=0).T, "transposed"),                # (N, T)
    (to_the_goal, "distance to the goal G"),                                             # d_g in every column
    (lambda p, v: np.repeat(np.linalg.norm(p - p[-1], axis=1)[:, None], len(v), axis=1),
     "distance to the goal G"),                                                          # the path's end as the goal
    (lambda p, v: np.minimum.accumulate(np.linalg.norm(p - p[-1], axis=1)), "distance to the goal"),   # shape (T,)
    (lambda p, v: distances(p, v).min(axis=0), "one row only"),                          # the final minimum only
    (lambda p, v: np.minimum.accumulate(np.abs(p[:, None] - v[None]), axis=0), "difference vectors"),  # (T, N, 3)
    (lambda p, v: np.minimum.accumulate(distances(p, v), axis=0).astype(int), "floating-point"),
    (lambda p, v: np.minimum.accumulate(distances(p, v), axis=0).tolist(), "numpy array"),
    (lambda p, v: np.repeat(np.minimum.accumulate(distances(p, v[:1]), axis=0), len(v), axis=1),
     "columns are the same"),                                                            # first viapoint only
    (lambda p, v: np.maximum.accumulate(distances(p, v), axis=0), "never goes up"),
])
def test_running_min_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch11.running_min_distances(bug)


@pytest.mark.parametrize("bug, message", [
    (lambda a, b: dtw_table(a, b, dist=lambda p, q: np.sum((p - q) ** 2))[-1, -1], "squared distances"),
    (lambda a, b: dtw_table(a, b, dist=lambda p, q: np.sum(np.abs(p - q)))[-1, -1], "Manhattan"),
    (no_diagonal, "cannot step diagonally"),
    (lambda a, b: dtw_table(a, b, diagonal=False)[-1, -1], "infinite.*diagonal"),       # padded, no diagonal
    (lambda a, b: dtw_table(a, b, combine=max)[-1, -1], "Fréchet"),
    (lambda a, b: dtw_table(a, b, boundary=0.0)[-1, -1], "must be inf"),
    (lambda a, b: good_dtw(a, b) / (len(a) + len(b)), "T \\+ U"),
    (lambda a, b: dtw_table(a, b), "single number"),                                    # returns the table
    (lambda a, b: dtw_table(a, b)[1:, 1:][-1:, -1:], "single number"),                  # a (1, 1) array
    (lambda a, b: np.inf, "infinite: start the table with R\\[0, 0\\] = 0"),            # forgot R[0, 0] = 0
    (lambda a, b: np.linalg.norm(a[-1] - b[-1]) + np.linalg.norm(a[0] - b[0]), "expected"),   # ends only
    (lambda a, b: dtw_table(a, b)[-1, 1:].min(), "expected"),                           # open end in b
])
def test_dtw_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch11.dtw_distance(bug)


def by_time_index(traj, n_points):
    k = np.linspace(0, len(traj) - 1, n_points)
    return np.stack([np.interp(k, np.arange(len(traj)), traj[:, d]) for d in range(traj.shape[1])], axis=1)


def by_distance_from_start(traj, n_points):
    s = np.linalg.norm(traj - traj[0], axis=1)                 # straight-line distance, not along the path
    s = np.maximum.accumulate(s)
    targets = np.linspace(0.0, s[-1], n_points)
    return np.stack([np.interp(targets, s, traj[:, d]) for d in range(traj.shape[1])], axis=1)


def fraction_of_segment(traj, n_points):
    seg = np.diff(traj, axis=0)
    length = np.linalg.norm(seg, axis=1)
    s = np.concatenate([[0.0], np.cumsum(length)])
    out = []
    for target in np.linspace(0.0, s[-1], n_points):
        k = int(np.clip(np.searchsorted(s, target) - 1, 0, len(seg) - 1))
        with np.errstate(invalid="ignore"):
            out.append(traj[k] + (target - s[k]) / length[k] * seg[k])    # 0 / 0 on a pause
    return np.array(out)



@pytest.mark.parametrize("bug, message", [
    (by_time_index, "evenly in sample number"),                                          # the thesis' slip
    (by_distance_from_start, "the right angle"),                                         # chord, not arc length
    (fraction_of_segment, "NaN"),                                                        # divides by 0 on a pause
    (lambda traj, n: good_resample(traj, n)[:-1], "shape"),                              # drops the end point
    (lambda traj, n: good_resample(traj, n)[:, 0], "shape"),                             # x only
    (lambda traj, n: good_resample(traj, n).tolist(), "numpy array"),
    (lambda traj, n: good_resample(traj[::-1], n), "expected"),                          # backwards
])
def test_resample_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=message):
        ch11.resample_by_progress(bug)


# -- exercise 11.4: one step of the IRL loop --------------------------------------------------------------
def good_irl_step(mu_E, mus, *, clip=True, sign=1.0, normalise=True, guard=True):
    mu_bar = np.array(mus[0], dtype=float)
    for mu in mus[1:]:
        step = mu - mu_bar
        if guard and step @ step == 0:
            continue
        alpha = step @ (mu_E - mu_bar) / (step @ step)
        mu_bar = mu_bar + (np.clip(alpha, 0.0, 1.0) if clip else alpha) * step
    w = sign * (mu_E - mu_bar)
    return mu_bar, (w / np.linalg.norm(w) if normalise else w)


def library_irl_step(mu_E, mus):
    from irl_course.irl.apprenticeship import projection_step

    mu_bar = mus[0]
    for mu in mus[1:]:
        mu_bar = projection_step(mu_E, mu_bar, mu)
    return mu_bar, (mu_E - mu_bar) / np.linalg.norm(mu_E - mu_bar)


def test_irl_step_hand_cases_match_their_labels():
    """The answers written into the case labels (and the notebook) are the library's."""
    answers = [((1, 0), (0, 1)), ((1, 0), np.array([2, 1]) / np.sqrt(5)), ((1, 1), np.array([-1, 1]) / np.sqrt(2)),
               ((1.2, 1.6), np.array([2, 1]) / np.sqrt(5)), ((1, 2, 3), -np.array([1, 2, 3]) / np.sqrt(14)),
               ((1, 0), np.array([-1, 1]) / np.sqrt(2))]
    cases = ch11._irl_step_cases()
    for (label, mu_E, mus), (mu_bar, w) in zip(cases, answers):
        got_bar, got_w = library_irl_step(mu_E, mus)
        np.testing.assert_allclose(got_bar, mu_bar, atol=1e-12, err_msg=label)
        np.testing.assert_allclose(got_w, w, atol=1e-12, err_msg=label)
    meat = cases[len(answers):]
    assert len(meat) == 4 and {mu_E.size for _, mu_E, _ in meat} == {3, 5}
    for label, mu_E, mus in meat:                     # the expert keeps the distances smaller: w mostly negative
        assert np.all(np.isfinite(mus)) and np.all(mus >= 0), label
    alphas = [a for _, mu_E, mus in meat for a in ch11._fold_projection(mu_E, mus)[1]]
    assert max(alphas) > 1.05 and min(alphas) < -0.05      # clipping matters on the real features, both ways


# -- exercise 11.5: the GAIL reward from logits ------------------------------------------------------------
def good_reward(logits):
    logits = np.asarray(logits)
    return np.where(logits > 0, logits + np.log1p(np.exp(-np.abs(logits))), np.log1p(np.exp(-np.abs(logits))))


def sigmoid(logits):
    return 1.0 / (1.0 + np.exp(-logits))


# -- exercise 11.6: the success test -----------------------------------------------------------------------
def good_success(path, goal, *, armed_rule=True, descent_rule=True, above_rule=True, sticky=False, from_p0=True,
                 radius_only=False):
    from irl_course.robot.envs import meat_hook_task as mht

    path, goal = np.asarray(path, dtype=float), np.asarray(goal, dtype=float)
    h = path[:, 2] - goal[2]
    inside = (np.hypot(path[:, 0] - goal[0], path[:, 1] - goal[1]) <= mht.APPROACH_RADIUS) & (h >= -mht.BELOW_TOLERANCE)
    armed, flag = np.zeros(len(path), dtype=bool), False
    for t in range(len(path)):
        arms = inside[t] and h[t] >= mht.APPROACH_ARM_HEIGHT and (from_p0 or t > 0)
        flag = (flag or arms) if sticky else (inside[t] and (flag or arms))
        armed[t] = flag
    ok = np.linalg.norm(path[1:] - goal, axis=1) <= mht.SUCCESS_RADIUS
    if radius_only:
        return ok
    ok = ok & (h[1:] >= -mht.BELOW_TOLERANCE)
    if above_rule:
        ok &= h[:-1] > 0
    if descent_rule:
        ok &= h[:-1] - h[1:] >= mht.DESCENT_MIN
    if armed_rule:
        ok &= armed[1:]
    return ok


def test_success_cases_match_their_labels():
    """The flags the labels promise are what the env's own test reports."""
    from irl_course.robot.envs.meat_hook_task import GOAL, MeatHookTask

    want = [[0, 0, 0, 0, 1, 1, 1, 0],                                    # straight down: steps ending 1.5, 0.5, -0.5 cm
            [0] * 6, [0] * 6, [0] * 8,
            [0, 0, 0, 0, 0, 0, 0, 1],                                    # creeping: only the final drop
            [0, 1], [0, 0]]
    cases = ch11._success_cases(GOAL)
    assert len(cases) == len(want)
    for (label, path), flags in zip(cases, want):
        np.testing.assert_array_equal(MeatHookTask(goal=GOAL).success_along(path), np.array(flags, dtype=bool),
                                      err_msg=label)
    rules_1_to_4 = [MeatHookTask().is_success(p[:-1], p[1:], True).any() for _, p in cases[1:4]]
    assert all(rules_1_to_4), "each gaming path passes rules 1-4 somewhere: rule 5 is what refuses it"


def test_new_answers_pass(capsys):
    from irl_course.irl.gail import reward_from_logits
    from irl_course.robot.envs.meat_hook_task import MeatHookTask

    ch11.irl_step(good_irl_step)
    ch11.irl_step(library_irl_step)
    ch11.reward_from_logits(good_reward)
    ch11.reward_from_logits(lambda l: np.logaddexp(0.0, l))
    ch11.reward_from_logits(lambda l: reward_from_logits(l).numpy())          # the library, torch float32
    ch11.success_along(good_success)
    ch11.success_along(lambda path, goal: MeatHookTask(goal=goal).success_along(path))
    out = capsys.readouterr().out
    assert out.count("\u2714") == 7
    for n in (4, 5, 6):
        assert f"Exercise 11.{n}" in out


@pytest.mark.parametrize("check", [ch11.irl_step, ch11.reward_from_logits, ch11.success_along])
def test_new_stubs_say_not_implemented(check):
    with pytest.raises(ExerciseCheckFailed, match=r"Exercise 11\.[456] .*not implemented yet"):
        check(stub)


@pytest.mark.parametrize("bug, message", [
    (lambda e, m: good_irl_step(e, m, clip=False), "alpha is not clipped"),             # planted: no clipping
    (lambda e, m: good_irl_step(e, m, sign=-1.0), "wrong sign"),                        # planted: w = mu_bar - mu_E
    (lambda e, m: good_irl_step(e, m, normalise=False), "not normalised"),              # planted: no normalisation
    (lambda e, m: good_irl_step(e, m, sign=-1.0, normalise=False), "wrong sign"),     # |mu_E - mu_bar| = 1 first
    (lambda e, m: (good_irl_step(e, m)[0], (e - good_irl_step(e, m)[0]) / np.abs(e - good_irl_step(e, m)[0]).sum()),
     "L1"),
    (lambda e, m: good_irl_step(e, m, guard=False), "length 0"),                        # 0/0 on a repeated policy
    (lambda e, m: (m[-1], (e - m[-1]) / np.linalg.norm(e - m[-1])), "last policy's mu"),
    (lambda e, m: good_irl_step(e, m[[0, -1]]), "segment from mus\\[0\\] to the last policy only"),
    (lambda e, m: (m.mean(0), (e - m.mean(0)) / np.linalg.norm(e - m.mean(0))), "plain mean"),
    (lambda e, m: (good_irl_step(e, m)[0], good_irl_step(e, m[:-1])[1]), "before the last projection step"),
    (lambda e, m: good_irl_step(e, m)[::-1], "swapped"),
    (lambda e, m: good_irl_step(e, m)[1], "one array"),
    (lambda e, m: (good_irl_step(e, m)[0].tolist(), good_irl_step(e, m)[1]), "numpy array"),
    (lambda e, m: (good_irl_step(e, m)[0][:1], good_irl_step(e, m)[1]), "shape"),
])
def test_irl_step_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=r"Exercise 11\.4 .*" + message):
        ch11.irl_step(bug)


@pytest.mark.parametrize("bug, message", [
    (lambda l: np.log(sigmoid(l)), "log D, the 'log_d' reward"),                        # planted: log D
    (lambda l: -np.log(1.0 - sigmoid(l)), "Not numerically stable"),                    # planted: unstable
    (lambda l: np.log1p(np.exp(l)), "Not numerically stable"),                          # overflows beyond 709
    (lambda l: -np.logaddexp(0.0, l), "sign is flipped"),                               # planted: wrong sign
    (lambda l: -np.log(sigmoid(l)), "expert's label is 1"),                             # labels swapped
    (lambda l: np.asarray(l, dtype=float), "the logit itself"),
    (lambda l: sigmoid(l), "D = sigmoid\\(logit\\) itself"),
    (lambda l: -np.log(1.0 - np.asarray(l)), "not probabilities"),                      # logits taken for D
    (lambda l: np.logaddexp(0.0, l).tolist(), "numpy array"),
    (lambda l: np.logaddexp(0.0, l).ravel(), "shape"),                                  # (3, 1) flattened
    (lambda l: -np.log(1.0 - sigmoid(l) + 1e-8), "an epsilon"),                         # an epsilon "fix"
])
def test_reward_from_logits_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=r"Exercise 11\.5 .*" + message):
        ch11.reward_from_logits(bug)


def hard_coded_goal(path, goal):
    from irl_course.robot.envs.meat_hook_task import GOAL
    return good_success(path, GOAL)


@pytest.mark.parametrize("bug, message", [
    (lambda p, g: good_success(p, g, armed_rule=False), "rule 5: not armed"),           # planted: no armed rule
    (lambda p, g: good_success(p, g, descent_rule=False), "rule 3: the step goes down by 1.0 mm"),  # planted
    (lambda p, g: good_success(p, g, radius_only=True), "says success.*rule 2"),        # planted: radius only
    (lambda p, g: good_success(p, g, sticky=True), "which disarms it"),                 # armed never reset
    (lambda p, g: good_success(p, g, from_p0=False), "no success at step 1.*P_0 counts"),   # P_0 cannot arm
    (lambda p, g: good_success(p, g, above_rule=False), "rule 2: the step starts -5.0 mm"),
    (hard_coded_goal, "another hook tip"),
    (lambda p, g: np.r_[False, good_success(p, g)], "T \\+ 1 points makes T steps"),
    (lambda p, g: good_success(p, g).astype(int), "dtype bool"),
    (lambda p, g: good_success(p, g).tolist(), "numpy array"),
])
def test_success_along_bugs_are_caught(bug, message):
    with pytest.raises(ExerciseCheckFailed, match=r"Exercise 11\.6 .*" + message):
        ch11.success_along(bug)


def test_radius_only_is_caught_on_each_gaming_path():
    """The planted 'radius check only' bug fails on every path the docstring's gaming cases describe."""
    from irl_course.robot.envs.meat_hook_task import GOAL, MeatHookTask

    for label, path in ch11._success_cases(GOAL)[1:4]:
        assert not MeatHookTask().success_along(path).any(), label
        assert good_success(path, GOAL, radius_only=True).any(), label
        assert good_success(path, GOAL, armed_rule=False).any(), label


# -- every failure names its exercise (chapter 11 is left out of test_exercise_machinery's sweep) ----------
CH11_CHECKS = [ch11.running_min_distances, ch11.dtw_distance, ch11.resample_by_progress, ch11.irl_step,
               ch11.reward_from_logits, ch11.success_along]


@pytest.mark.parametrize("check", CH11_CHECKS, ids=lambda c: c.__name__)
def test_failures_start_with_the_exercise_label(check):
    number = check.__doc__.split(":")[0].split()[-1]          # "Exercise 11.4: ..." -> "11.4"
    assert check.exercise.startswith(f"Exercise {number} (")

    class Odd:  # a return value the check's own code trips over
        def __getattr__(self, attr):
            raise RuntimeError("odd object")

    for learner in (stub, lambda *args, **kwargs: Odd()):
        with pytest.raises(ExerciseCheckFailed) as info:
            check(learner)
        assert str(info.value).startswith(check.exercise + ": "), str(info.value)
        assert str(info.value).count("Exercise ") == 1, str(info.value)
