"""Shared test settings."""

import pytest


@pytest.fixture(autouse=True)
def sb3_logs_in_tmp_path(tmp_path, monkeypatch):
    """Stable-Baselines3 makes a log folder for every `learn` it is given no logger for, under
    `SB3_LOGDIR` if set, else as `SB3-<date>` in the system's temporary folder, where nothing
    removes it: the tests' go into pytest's own temporary folder instead."""
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path / "sb3"))
