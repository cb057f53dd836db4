"""The command line checks its inputs and outputs before it works, and fails in one line."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from dualgf.cli import main

#: Each subcommand with an output it cannot write (``/proc`` takes no new files).
UNWRITABLE = [
    ["plan", "--task", "navigation-static", "--out", "/proc/x.png"],
    ["sample", "target", "--count", "10", "--out", "/proc/x"],
    ["demo", "--out", "/proc/x.png"],
    ["figures", "--out", "/proc/x"],
    ["train", "--examples", "{examples}", "--out", "/proc/x", "--steps", "1"],
    [
        "train",
        "--examples",
        "{examples}",
        "--out",
        "{tmp}/f",
        "--steps",
        "1",
        "--checkpoint",
        "/proc/x.ckpt",
    ],
    ["train-baseline", "sac", "--steps", "10", "--out", "/proc/x"],
    ["convert-field", "{legacy}", "/proc/x.safetensors"],
]
#: Each subcommand with an input that is not there.
MISSING = [
    ["plan", "--task", "navigation-static", "--target", "{tmp}/no", "--support", "{tmp}/no"],
    ["train", "--examples", "{tmp}/no.npz", "--out", "{tmp}/f", "--steps", "1"],
    ["train-baseline", "targf-sac", "--steps", "10", "--out", "{tmp}/run", "--target", "{tmp}/no"],
    ["field-quality", "--target", "{tmp}/no"],
    ["convert-field", "{tmp}/no.pt", "{tmp}/new.safetensors"],
]


@pytest.fixture(scope="module")
def examples(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("examples") / "target.npz"
    assert main(["sample", "target", "--count", "50", "--out", str(path)]) == 0
    return path


def _run(argv: list[str], tmp_path: Path, examples: Path, capsys) -> tuple[int, str, float]:
    legacy = Path(__file__).parent / "data" / "legacy" / "navigation-target.pt"
    argv = [a.format(tmp=tmp_path, examples=examples, legacy=legacy) for a in argv]
    capsys.readouterr()
    start = time.perf_counter()
    status = main(argv)
    elapsed = time.perf_counter() - start
    return status, capsys.readouterr().err, elapsed


@pytest.mark.parametrize("argv", UNWRITABLE + MISSING, ids=lambda a: " ".join(a[:2]))
def test_a_bad_path_is_one_line_and_exit_2_before_any_work(
    argv, tmp_path, examples, capsys
) -> None:
    status, err, elapsed = _run(argv, tmp_path, examples, capsys)
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualgf: error:"), err
    assert "Traceback" not in err
    assert elapsed < 5.0  # refused up front, not after planning or training
    assert not list(tmp_path.iterdir()), "nothing written"


def test_an_output_folder_is_refused_and_the_path_written_is_the_one_printed(
    tmp_path, capsys
) -> None:
    status = main(["plan", "--task", "navigation-static", "--out", str(tmp_path)])
    assert status == 2 and "is a folder" in capsys.readouterr().err
    status = main(["plan", "--task", "navigation-static", "--out", str(tmp_path / "x")])
    out = capsys.readouterr().out
    assert status == 0
    assert (tmp_path / "x.png").is_file() and f"wrote {tmp_path / 'x.png'}" in out
