"""How long Ctrl-C takes to stop long work (issue 33's target: 0.5 s, median of 10).

Two measurements:

* **API**: one child process per kind of long work (the cases of
  ``tests/test_interrupt.py``) starts the call ``--tries`` times; SIGINT is sent half a
  second into each, and the latency is the time until the child catches
  ``KeyboardInterrupt`` (both stamps on one monotonic clock).
* **Command line**: each of ``plan``, ``eval``, ``sample``, ``train`` and
  ``train-baseline`` is started ``--tries`` times and sent SIGINT once its work has begun
  (after ``--wait`` seconds, past the imports); the latency is the time until
  ``dualgf: interrupted`` appears on its stderr, and the time until the process has exited
  (interpreter teardown included). Each try's output folder is checked to hold no file.

    python benches/bench_interrupt.py [--tries 10]
"""

from __future__ import annotations

import argparse
import select
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_interrupt import _LONG_WORK, _latencies, spawn


def _cli_commands(tmp: Path) -> dict[str, list[str]]:
    import dualgf

    data = dualgf.sample_target_examples("navigation-static", 2000, seed=0).save(tmp / "t.npz")
    return {
        "plan": ["plan", "--task", "clustering", "--episodes", "64", "--horizon", "5000",
                 "--out", "{out}/plan.png"],
        "eval": ["eval", "--tasks", "clustering", "--planners", "dualgf", "--episodes", "2000",
                 "--seeds", "0", "--out", "{out}/eval", "--quiet"],
        "sample": ["sample", "support", "--task", "navigation-static", "--layouts", "100000",
                   "--out", "{out}/support.npz"],
        "train": ["train", "--examples", str(data), "--out", "{out}/f.safetensors",
                  "--steps", "1000000", "--hidden", "16", "--threads", "1", "--quiet"],
        "train-baseline": ["train-baseline", "sac", "--steps", "1000000", "--out",
                           "{out}/run", "--quiet"],
    }  # fmt: skip


def _cli_latency(args: list[str], wait: float) -> tuple[float, float, list[str]]:
    """(seconds to the 'interrupted' line, seconds to exit, files left under the output)."""
    with tempfile.TemporaryDirectory() as out:
        argv = [a.replace("{out}", out) for a in args]
        child = spawn([sys.executable, "-m", "dualgf", *argv], stderr=subprocess.PIPE)
        time.sleep(wait)
        assert child.poll() is None, "the command ended before the signal"
        sent = time.perf_counter()
        child.send_signal(signal.SIGINT)
        line_at = None
        while line_at is None:
            ready, _, _ = select.select([child.stderr], [], [], 30)
            assert ready, "no line in 30 s"
            line = child.stderr.readline()
            if not line:
                break
            if line.strip() == "dualgf: interrupted":
                line_at = time.perf_counter() - sent
        child.wait(timeout=60)
        exited = time.perf_counter() - sent
        assert child.returncode == 130, child.returncode
        left = [str(p.relative_to(out)) for p in Path(out).rglob("*") if p.is_file()]
    assert line_at is not None
    return line_at, exited, left


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tries", type=int, default=10)
    parser.add_argument("--wait", type=float, default=6.0, help="seconds before the signal")
    args = parser.parse_args()
    print(f"API, median of {args.tries} (min / max), seconds from SIGINT to KeyboardInterrupt")
    print("| long work | median | min | max |\n|---|---|---|---|")
    for name, (setup, call) in _LONG_WORK.items():
        lat = _latencies(setup, call, rounds=args.tries)
        print(f"| {name} | {statistics.median(lat):.3f} | {min(lat):.3f} | {max(lat):.3f} |")
    print(f"\nCommand line, median of {args.tries}: seconds from SIGINT to the line / to exit")
    print("| command | to 'dualgf: interrupted' (median / max) | to exit (median / max) | "
          "files left |\n|---|---|---|---|")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        commands = _cli_commands(Path(tmp))
        for name, argv in commands.items():
            lines, exits, left = [], [], []
            for _ in range(args.tries):
                line_at, exited, files = _cli_latency(argv, args.wait)
                lines.append(line_at)
                exits.append(exited)
                left.extend(files)
            print(
                f"| {name} | {statistics.median(lines):.3f} / {max(lines):.3f} | "
                f"{statistics.median(exits):.3f} / {max(exits):.3f} | {len(left)} |"
            )


if __name__ == "__main__":
    main()
