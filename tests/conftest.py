"""Shared test set-up: every test runs in quick mode, with figures written to a temporary folder."""

import os

import pytest

os.environ.setdefault("IRL_COURSE_QUICK", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("IRL_COURSE_PROGRESS", "0")


@pytest.fixture(autouse=True)
def _outputs_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("IRL_COURSE_OUTPUTS", str(tmp_path / "outputs"))
