"""Ctrl-C stops long Rust work promptly: a SIGINT sent to a child process in the middle of
``plan`` raises KeyboardInterrupt within half a second, and the command line then exits in
one line with status 130 and writes nothing."""

from __future__ import annotations

import signal
import statistics
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

_CHILD = r"""
import sys, time, dualgf
dualgf.plan("{task}", num_episodes=1, horizon=2)  # imports done, fields loaded
print("ready", flush=True)
try:
    dualgf.plan("{task}", num_episodes={episodes}, horizon={horizon})
except KeyboardInterrupt:
    print("interrupted", time.perf_counter(), flush=True)
    sys.exit(3)
print("finished", time.perf_counter(), flush=True)
"""


def _latency(task: str, episodes: int, horizon: int) -> float:
    """Seconds from the SIGINT to the KeyboardInterrupt in the child (one monotonic clock)."""
    code = _CHILD.format(task=task, episodes=episodes, horizon=horizon)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        time.sleep(0.5)  # well inside the long call
        sent = time.perf_counter()
        child.send_signal(signal.SIGINT)
        word, stamp = child.stdout.readline().split()
        assert word == "interrupted"
        assert child.wait(timeout=30) == 3
        return float(stamp) - sent
    finally:
        child.kill()


@pytest.mark.parametrize(
    ("task", "episodes", "horizon"),
    [
        ("clustering", 64, 5000),  # the rollout: native ball fields and physics, minutes
        ("navigation-dynamic", 150_000, 1),  # building the environments, minutes
    ],
)
def test_ctrl_c_stops_plan_within_half_a_second(task, episodes, horizon) -> None:
    latencies = [_latency(task, episodes, horizon) for _ in range(3)]
    assert statistics.median(latencies) <= 0.5, latencies


def test_the_cli_exits_in_one_line_and_writes_nothing(tmp_path) -> None:
    out = tmp_path / "plan.png"
    child = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dualgf",
            "plan",
            "--task",
            "clustering",
            "--episodes",
            "64",
            "--horizon",
            "5000",
            "--out",
            str(out),
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(6.0)  # imports, then into the rollout
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=30)
    assert child.returncode == 130
    assert err.strip() == "dualgf: interrupted", err
    assert not out.exists()
