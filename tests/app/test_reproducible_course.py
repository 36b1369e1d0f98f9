"""A seeded session takes the same course however busy the machine is (the modelled compute clock)."""

from __future__ import annotations

import multiprocessing
import os

import pytest

from app.session import run_session
from config import load_config


def _spin() -> None:
    while True:
        pass


def _course(tmp_path, name: str) -> list[tuple]:
    config = load_config(
        overrides={"session": {"scene": "D1", "seed": 0, "max_minutes": 1.0, "snapshots": "none", "out_dir": str(tmp_path / name)}}
    )
    summary = run_session(config, printer=lambda *_: None)
    assert summary.compute_clock == "modelled" and summary.charged_compute_seconds > 0
    return [(a["behaviour"], a["ok"], a["reason"], repr(a["plan"]), a["robot_seconds"]) for a in summary.actions] + [(summary.result,)]


@pytest.mark.slow
def test_a_seeded_session_takes_the_same_actions_beside_busy_processes(tmp_path):
    quiet = _course(tmp_path, "quiet")
    context = multiprocessing.get_context("spawn")
    busy = [context.Process(target=_spin, daemon=True) for _ in range(os.cpu_count() or 1)]
    for process in busy:
        process.start()
    try:
        loaded = _course(tmp_path, "loaded")
    finally:
        for process in busy:
            process.kill()
            process.join()
    assert len(quiet) > 2  # some actions ran, so the comparison says something
    assert loaded == quiet
