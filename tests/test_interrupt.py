"""Ctrl-C stops long work promptly and leaves no half-written file.

A child process warms up (imports, fields loaded), then starts a long call; the test sends
SIGINT half a second in and measures how long the child takes to raise KeyboardInterrupt,
for every kind of long Rust work: building environments, rollouts, PRM roadmaps, DualGF+'s
lookahead, sampling, large native-network batches. The command line then exits in one line
with status 130 and writes nothing; training keeps its last checkpoint whole. (The
latency bound is loose for a noisy machine; ``benches/bench_interrupt.py`` measures the
median of 10 per command.)
"""

from __future__ import annotations

import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dualgf._files import atomic_output, deferred_interrupt

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def _default_sigint() -> None:
    # A process started in the background by a shell without job control inherits SIGINT
    # ignored, and Python then installs no KeyboardInterrupt handler: give the child the
    # disposition a terminal's process has.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def spawn(args: list[str], **options) -> subprocess.Popen:
    """``args`` in a child process whose SIGINT acts as at a terminal."""
    return subprocess.Popen(args, preexec_fn=_default_sigint, text=True, **options)


_CHILD = r"""
import sys, time
import dualgf
from dualgf.planners import DualGFPlusParams, PRMParams
# Warm up: torch imported and the shipped fields loaded (a signal inside an import would
# break the next round's).
dualgf.plan("clustering", horizon=2)
dualgf.plan("navigation-dynamic", horizon=2)
{setup}
work = lambda: {call}
for _ in range({rounds}):
    print("ready", flush=True)
    started = time.perf_counter()
    try:
        work()
    except KeyboardInterrupt:
        print("interrupted", time.perf_counter(), flush=True)
    else:
        print("finished", time.perf_counter() - started, flush=True)
"""

# (what is long, set-up in the child, the call). Each call runs for seconds at least.
_LONG_WORK = {
    "rollout": ("", 'dualgf.plan("clustering", num_episodes=64, horizon=5000)'),
    "environments": ("", 'dualgf.plan("navigation-dynamic", num_episodes=150_000, horizon=1)'),
    "prm-roadmap": (
        "",
        'dualgf.plan("navigation-static", planner="prm", horizon=1, '
        "params=PRMParams(num_samples=100_000, k_neighbours=100))",
    ),
    "dualgf-plus-lookahead": (
        "",
        'dualgf.plan("navigation-dynamic", planner="dualgf-plus", num_episodes=2048, '
        "horizon=100, params=DualGFPlusParams(lookahead=1000))",
    ),
    "navigation-sampling": ("", 'dualgf.sample_support_examples("navigation-static", 50_000)'),
    "ball-sampling": ("", 'dualgf.sample_target_examples("clustering", 200_000)'),
    "native-batch": (
        "from dualgf.fields.native import native_fields\n"
        'fields = native_fields(*dualgf.load_shipped_fields("clustering"))\n'
        'states = dualgf.sample_initial_states("clustering", 40_000).states',
        "fields(states)",
    ),
}


def _latencies(setup: str, call: str, rounds: int = 3) -> list[float]:
    """Seconds from each SIGINT to the KeyboardInterrupt in the child (one clock)."""
    code = _CHILD.format(setup=setup, call=call, rounds=rounds)
    child = spawn([sys.executable, "-c", code], stdout=subprocess.PIPE)
    latencies = []
    try:
        for _ in range(rounds):
            assert child.stdout.readline().strip() == "ready"
            time.sleep(0.5)  # well inside the long call
            sent = time.perf_counter()
            child.send_signal(signal.SIGINT)
            word, stamp = child.stdout.readline().split()
            assert word == "interrupted", f"the call finished first, in {stamp} s"
            latencies.append(float(stamp) - sent)
        assert child.wait(timeout=30) == 0
    finally:
        child.kill()
    return latencies


@pytest.mark.parametrize("work", list(_LONG_WORK))
def test_ctrl_c_stops_long_work_within_half_a_second(work: str) -> None:
    latencies = _latencies(*_LONG_WORK[work])
    assert statistics.median(latencies) <= 0.5, latencies


def _cli(args: list[str], wait: float) -> tuple[int, str]:
    """Runs ``dualgf ARGS``, sends SIGINT after ``wait`` seconds; (status, stderr)."""
    child = spawn([sys.executable, "-m", "dualgf", *args], stderr=subprocess.PIPE)
    time.sleep(wait)  # imports, then into the work
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    return child.returncode, err


def test_the_cli_exits_in_one_line_and_writes_nothing(tmp_path) -> None:
    out = tmp_path / "plan.png"
    args = ["plan", "--task", "clustering", "--episodes", "64", "--horizon", "5000"]
    status, err = _cli([*args, "--out", str(out)], wait=6.0)
    assert status == 130
    assert err.strip() == "dualgf: interrupted", err
    assert list(tmp_path.iterdir()) == []


def test_sample_interrupted_writes_nothing(tmp_path) -> None:
    out = tmp_path / "support.npz"
    args = ["sample", "support", "--task", "navigation-static", "--layouts", "100000"]
    status, err = _cli([*args, "--out", str(out)], wait=4.0)
    assert (status, err.strip()) == (130, "dualgf: interrupted"), err
    assert list(tmp_path.iterdir()) == []


def test_training_interrupted_keeps_its_checkpoint_whole_and_resumes(tmp_path) -> None:
    """SIGINT during ``dualgf train``: one line, exit 130, no field file, and the last
    checkpoint intact: ``--resume`` goes on from it to the end."""
    import dualgf

    examples = dualgf.sample_target_examples("navigation-static", 2000, seed=0)
    data = examples.save(tmp_path / "target.npz")
    field, ckpt = tmp_path / "target.safetensors", tmp_path / "target.ckpt"
    args = ["train", "--examples", str(data), "--out", str(field), "--checkpoint", str(ckpt)]
    args += ["--hidden", "16", "--batch-size", "64", "--threads", "1", "--quiet"]
    child = spawn(
        [sys.executable, "-m", "dualgf", *args, "--steps", "10000000"], stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 60
    while not ckpt.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ckpt.exists(), "no checkpoint written in a minute"
    time.sleep(0.3)  # somewhere between checkpoints, perhaps inside one
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert (child.returncode, err.strip()) == (130, "dualgf: interrupted"), err
    assert not field.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [ckpt.name, data.name]
    import torch

    step = torch.load(ckpt, map_location="cpu", weights_only=True)["step"]
    resumed = subprocess.run(
        [sys.executable, "-m", "dualgf", *args, "--steps", str(step + 50), "--resume"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert field.exists()


def test_an_atomic_output_is_whole_or_absent(tmp_path) -> None:
    path = tmp_path / "sub" / "x.npz"
    with atomic_output(path) as tmp:
        assert tmp.parent == path.parent and tmp.suffix == ".npz"
        np.savez(tmp, a=np.arange(3))
    assert np.load(path)["a"].tolist() == [0, 1, 2]
    with pytest.raises(KeyboardInterrupt), atomic_output(path) as tmp:
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt
    # The old file stands and no temporary one is left.
    assert np.load(path)["a"].tolist() == [0, 1, 2]
    assert [p.name for p in path.parent.iterdir()] == ["x.npz"]


def test_ctrl_c_in_a_deferred_block_takes_effect_after_it() -> None:
    done = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            signal.raise_signal(signal.SIGINT)
            done.append("rest of the block")
    assert done == ["rest of the block"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_the_temporary_file_is_hidden_beside_its_destination(tmp_path) -> None:
    """The temporary names are hidden and beside the destination, never elsewhere."""
    path = Path(tmp_path) / "f.bin"
    with atomic_output(path) as tmp:
        assert tmp.name.startswith(".f.bin.")
        tmp.write_bytes(b"x")
    assert path.read_bytes() == b"x"


def test_a_learned_baseline_interrupted_keeps_its_checkpoint_and_resumes(tmp_path) -> None:
    """SIGINT during ``dualgf train-baseline``: one line, exit 130, no partial file, and
    ``--resume`` goes on from the last checkpoint (its signed manifest intact)."""
    import torch

    run = tmp_path / "run"
    args = ["train-baseline", "sac", "--task", "navigation-static", "--out", str(run)]
    args += ["--checkpoint-every", "200", "--eval-every", "100000", "--quiet"]
    child = spawn([sys.executable, "-m", "dualgf", *args, "--steps", "1000000"],
                  stderr=subprocess.PIPE)  # fmt: skip
    manifest = run / "manifest.json"
    deadline = time.monotonic() + 120
    while not manifest.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert manifest.exists(), "no checkpoint in two minutes"
    time.sleep(0.3)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert (child.returncode, err.strip()) == (130, "dualgf: interrupted"), err
    assert not [p.name for p in run.iterdir() if "partial" in p.name]
    state = torch.load(run / "state.pt", map_location="cpu", weights_only=True)
    resumed = subprocess.run(
        [sys.executable, "-m", "dualgf", *args, "--steps", str(state["next_checkpoint"]),
         "--resume"],
        capture_output=True,
        text=True,
        timeout=300,
    )  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
