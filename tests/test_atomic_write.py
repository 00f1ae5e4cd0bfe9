"""Issue 21: an interrupted save leaves the old file intact (every writer goes through utils.atomic)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from torch import nn

from irl_course.deep.actor_critic_nets import load_state_npz, save_state_npz
from irl_course.irl.demonstrations import Trajectories
from irl_course.robot import vive
from irl_course.utils.atomic import atomic_write, check_not_an_input

ROOT = Path(__file__).resolve().parents[1]


def _trajectories(value: float, n: int = 200) -> Trajectories:
    return Trajectories(np.full((n + 1, 3), value), np.zeros(n, dtype=int), np.array([n]))


def _run(code: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120)


# A save that dies half-way through its data: np.savez's array writer puts out some bytes, then the process
# gets the signal. Before issue 21, Trajectories.save wrote in place and left a truncated file.
DYING_SAVE = """
    import os, signal, numpy as np
    from irl_course.irl.demonstrations import Trajectories
    n = 200
    t = Trajectories(np.full((n + 1, 3), 2.0), np.zeros(n, dtype=int), np.array([n]))
    def dying(fp, array, *args, **kwargs):
        fp.write(b"half an array")
        fp.flush()
        os.kill(os.getpid(), signal.{sig})
    np.lib.format.write_array = dying
    t.save("demo.npz")
"""


def test_a_killed_trajectories_save_keeps_the_old_file(tmp_path):
    old = _trajectories(1.0).save(tmp_path / "demo.npz")
    before = old.read_bytes()
    done = _run(DYING_SAVE.format(sig="SIGKILL"), tmp_path)
    assert done.returncode == -signal.SIGKILL, done.stderr
    assert old.read_bytes() == before
    np.testing.assert_array_equal(Trajectories.load(old).observations, 1.0)
    # SIGKILL cannot be cleaned up after: at most one hidden temporary file is left beside it
    assert all(p.name.startswith(".demo.npz.") for p in tmp_path.iterdir() if p.name != "demo.npz")


def test_an_interrupted_save_keeps_the_old_file_and_leaves_nothing_behind(tmp_path, monkeypatch):
    """Ctrl-C (SIGINT) in Python is a KeyboardInterrupt raised where the program is: here, mid-array."""
    old = _trajectories(1.0).save(tmp_path / "demo.npz")
    before = old.read_bytes()
    _raise_in_the_middle(monkeypatch, np.lib.format, "write_array", KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        _trajectories(2.0).save(old)
    assert old.read_bytes() == before and os.listdir(tmp_path) == ["demo.npz"]


def test_saves_killed_at_random_moments_never_leave_a_broken_file(tmp_path):
    """The real thing, no patching: a loop of saves of ~6 MB, SIGKILLed at some moment."""
    _trajectories(0.0).save(tmp_path / "big.npz")
    code = """
        import numpy as np
        from irl_course.irl.demonstrations import Trajectories
        n = 200_000
        i = 0
        while True:
            i += 1
            Trajectories(np.full((n + 1, 3), float(i)), np.zeros(n, dtype=int), np.array([n])).save("big.npz")
            print(i, flush=True)
    """
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for delay in (0.13,):           # one kill: each process start imports torch (seconds on a busy machine)
        proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], cwd=tmp_path, env=env,
                                stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "1"            # the first save is done: now the loop is saving
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        loaded = Trajectories.load(tmp_path / "big.npz")        # whole: one complete save or the previous one
        assert np.unique(loaded.observations).size == 1


def test_atomic_write_removes_its_temporary_file_on_error_and_keeps_permissions(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    target.chmod(0o640)
    with pytest.raises(RuntimeError):
        with atomic_write(target, "w") as f:
            f.write("new, half")
            raise RuntimeError("disk full")
    assert target.read_text() == "old" and sorted(os.listdir(tmp_path)) == ["a.txt"]
    with atomic_write(target, "w") as f:
        f.write("new")
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o640
    with pytest.raises(FileNotFoundError):
        with atomic_write(tmp_path / "missing" / "b.txt", "w") as f:
            f.write("x")
    with pytest.raises(ValueError, match="mode"):
        with atomic_write(target, "a"):
            pass


def test_check_not_an_input_sees_through_relative_paths_and_links(tmp_path, monkeypatch):
    src = tmp_path / "poses.csv"
    src.write_text("x")
    (tmp_path / "link.csv").symlink_to(src)
    monkeypatch.chdir(tmp_path)
    for same in ("poses.csv", "./poses.csv", str(src), "link.csv"):
        with pytest.raises(ValueError, match="destroy the input"):
            check_not_an_input(same, "poses.csv", "tracker.csv")
    check_not_an_input("out.json", "poses.csv", None)


def _raise_in_the_middle(monkeypatch, module, name, exc=OSError(28, "No space left on device")):
    """Make ``module.name`` write a few bytes to its file argument and then fail, like a full disk."""
    def failing(*args, **kwargs):
        f = next((a for a in list(args) + list(kwargs.values()) if hasattr(a, "write")), None)
        if f is not None:
            f.write(b"partial" if "b" in getattr(f, "mode", "b") else "partial")
        raise exc
    monkeypatch.setattr(module, name, failing)


def test_write_tracker_csv_is_atomic(tmp_path, monkeypatch):
    T = np.stack([np.eye(4)] * 3)
    path = vive.write_tracker_csv(tmp_path / "log.csv", [0.0, 1.0, 2.0], T)
    before = path.read_bytes()

    class Failing:
        def __init__(self, f):
            self.f, self.rows = f, 0

        def writerow(self, row):
            self.rows += 1
            if self.rows == 3:
                raise OSError(28, "No space left on device")
            self.f.write(",".join(map(str, row)) + "\n")

    monkeypatch.setattr(vive.csv, "writer", Failing)
    with pytest.raises(OSError):
        vive.write_tracker_csv(path, [0.0, 1.0, 2.0], T)
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["log.csv"]


def test_write_tracker_csv_refuses_what_the_reader_refuses(tmp_path):
    T = np.stack([np.eye(4)] * 2)
    with pytest.raises(vive.TrackerLogError, match="strictly increasing"):
        vive.write_tracker_csv(tmp_path / "a.csv", [1.0, 1.0], T)
    far = T.copy()
    far[:, 0, 3] = 313.0   # millimetres
    with pytest.raises(vive.TrackerLogError, match="metres"):
        vive.write_tracker_csv(tmp_path / "a.csv", [0.0, 1.0], far)
    assert not (tmp_path / "a.csv").exists()


def test_state_npz_save_is_atomic(tmp_path, monkeypatch):
    net = nn.Linear(3, 2)
    save_state_npz(net, tmp_path / "actor.npz", hidden=[3])
    before = (tmp_path / "actor.npz").read_bytes()
    _raise_in_the_middle(monkeypatch, np.lib.format, "write_array")
    with pytest.raises(OSError):
        save_state_npz(nn.Linear(3, 2), tmp_path / "actor.npz", hidden=[3])
    assert (tmp_path / "actor.npz").read_bytes() == before
    state, meta = load_state_npz(tmp_path / "actor.npz")
    assert set(state) == {"weight", "bias"} and meta["hidden"].tolist() == [3]


def test_rlc_plot_output_is_atomic(tmp_path, monkeypatch, capsys):
    from matplotlib.figure import Figure

    from irl_course.__main__ import main

    out = tmp_path / "fig.png"
    out.write_bytes(b"old figure")
    _raise_in_the_middle(monkeypatch, Figure, "savefig")
    assert main(["rlc", "plot", "thesis", "-o", str(out)]) == 2
    assert "No space left" in capsys.readouterr().err
    assert out.read_bytes() == b"old figure" and os.listdir(tmp_path) == ["fig.png"]


def test_calibrate_output_is_atomic(tmp_path, monkeypatch, capsys):
    from irl_course.robot import calibrate_cli

    s = vive.synthetic_session(8, seed=0, tracker=vive.PERFECT_TRACKER)
    t = np.arange(8.0)
    poses = vive.write_tracker_csv(tmp_path / "poses.csv", t, s.T_base_tool)
    tracker = vive.write_tracker_csv(tmp_path / "tracker.csv", t, s.T_world_tracker)
    out = tmp_path / "x.json"
    out.write_text('{"old": true}')
    _raise_in_the_middle(monkeypatch, json, "dump")
    assert calibrate_cli.main([str(poses), str(tracker), "-o", str(out)]) == 2
    assert "No space left" in capsys.readouterr().err
    assert json.loads(out.read_text()) == {"old": True}
    assert sorted(os.listdir(tmp_path)) == ["poses.csv", "tracker.csv", "x.json"]
