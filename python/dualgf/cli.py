"""The ``dualgf`` command line."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from dualgf._validation import FIELD_BACKENDS, check_file_creatable
from dualgf.errors import DualGFError, InvalidInputError
from dualgf.examples import SUPPORT_PROCEDURES
from dualgf.registry import FAMILIES
from dualgf.tasks import TASKS, tasks_of


def _demo(args: argparse.Namespace) -> None:
    from dualgf.demo import run_demo

    result = run_demo(args.out, task=args.task, seed=args.seed)
    print(
        f"wrote {result.path}: {len(result.trajectory) - 1} steps, return "
        f"{result.total_reward:.2f}, {int((result.collisions > 0).sum())} colliding steps"
    )


def _sample(args: argparse.Namespace) -> None:
    from dualgf import examples

    start = time.perf_counter()
    if args.kind == "rooms":
        from dualgf.families.rooms.dataset import load_room_set

        rooms = load_room_set(args.seed)
        path = rooms.save(args.out)
        elapsed = time.perf_counter() - start
        print(f"wrote {len(rooms)} rooms ({rooms.test.sum()} held out) to {path} ({elapsed:.2f} s)")
        return
    if args.kind == "target":
        ex = examples.sample_target_examples(args.task, args.count, args.seed)
    elif args.kind == "support":
        ex = examples.sample_support_examples(
            args.task, args.layouts, args.per_layout, args.seed, procedure=args.procedure
        )
    else:
        ex = examples.sample_initial_states(args.task, args.count, args.seed)
    elapsed = time.perf_counter() - start
    path = ex.save(args.out)
    print(f"wrote {len(ex)} {args.kind} examples of {args.task} to {path} ({elapsed:.2f} s)")


def _field_quality(args: argparse.Namespace) -> None:
    from dualgf.field_quality import held_out_states, measure_field_quality
    from dualgf.shipped import load_shipped_fields

    target, support = load_shipped_fields("navigation-dynamic")
    if args.target or args.support:
        from dualgf.fields import load_field

        # The comparison is with Navigation's exact fields: a field of another task is named.
        task = "navigation"
        target = load_field(args.target, kind="target", task=task) if args.target else target
        support = load_field(args.support, kind="support", task=task) if args.support else support
    states = held_out_states(args.states, args.near_goal)
    for quality in measure_field_quality((target, support), states):
        print(quality.markdown(), end="\n\n")


def _convert_field(args: argparse.Namespace) -> None:
    import zipfile
    from pathlib import Path

    from dualgf.errors import FieldFileError
    from dualgf.fields.legacy import check_output, convert_field
    from dualgf.learned.policy import POLICY_ENTRY, convert_policy

    try:
        old = Path(args.old)
        is_policy = zipfile.is_zipfile(old) and POLICY_ENTRY in zipfile.ZipFile(old).namelist()
        if is_policy:  # a policy zip whose target field is of format 1
            check_output(old, Path(args.new))
            path = convert_policy(old, args.new)
        else:
            path = convert_field(args.old, args.new)
    except FileNotFoundError as exc:  # a missing input is a one-line error like the others
        raise FieldFileError(str(exc)) from None
    print(f"wrote {path}")


def _train(args: argparse.Namespace) -> None:
    from dualgf.examples import load_examples
    from dualgf.families import family_of
    from dualgf.fields import train_field_from_examples

    examples = load_examples(args.examples)
    family = family_of(examples.task)
    result = train_field_from_examples(
        examples,
        task=family.field_task(examples.task, examples.kind),
        seed=args.seed,
        steps=args.steps,
        batch_size=args.batch_size,
        lr=args.lr,
        hidden_dim=args.hidden,
        t_max=args.t_max,
        t_min=args.t_min,
        score_target=args.score_target,
        ema_rate=args.ema_rate,
        noise_draws=args.noise_draws,
        network=args.network,
        checkpoint_path=args.checkpoint,
        resume=args.resume,
        num_threads=args.threads,
        progress=not args.quiet,
    )
    path = result.export(
        args.out,
        extra={"examples": str(args.examples), "examples_meta": examples.metadata.get("sampler")},
        any_count=examples.kind == "support" and family.support_any_count,
    )
    info = result.training_info()
    print(
        f"wrote {path}: {examples.kind} field, {result.steps_done} steps, held-out DSM loss "
        f"{info['final_held_out_loss']:.4f}, {result.total_wall_time_s:.0f} s"
    )


def _plan(args: argparse.Namespace) -> None:
    from dualgf.planning import plan
    from dualgf.shipped import load_shipped_fields

    fields = None
    if args.target or args.support:
        if not (args.target and args.support):
            from dualgf.errors import InvalidInputError

            raise InvalidInputError("give both --target and --support field files, or neither")
        fields = (args.target, args.support)
    result = plan(
        args.task,
        planner=args.planner,
        fields=fields,
        num_episodes=args.episodes,
        seed=args.seed,
        horizon=args.horizon,
        field_backend=args.field_backend,
    )
    from dualgf.families import family_of

    family = family_of(args.task)
    s = result.summary()
    metrics = ", ".join(
        f"{family.metric_titles.get(k, k)} {'n/a' if v is None else f'{v:.3g}'}"
        for k, v in s.items()
        if k != "episodes"
    )
    print(
        f"{args.planner} on {args.task}, {result.num_episodes} episodes (seed {args.seed}): "
        f"{metrics}"
    )
    if args.out:
        from dualgf.figures import plot_plan

        if fields is None:
            from dualgf.planners import PLANNERS

            target, support = load_shipped_fields(args.task, PLANNERS[args.planner].field_set)
        else:
            from dualgf.fields import load_field

            target, support = load_field(args.target), load_field(args.support)
        path = plot_plan(result, target, support, args.out)
        print(f"wrote {path}")


def _train_baseline(args: argparse.Namespace) -> None:
    from dualgf.learned import train_baseline

    result = train_baseline(
        args.method,
        args.task,
        steps=args.steps,
        seed=args.seed,
        out=args.out,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        checkpoint_every=args.checkpoint_every,
        resume=args.resume,
        progress=not args.quiet,
        target=args.target,
    )
    print(
        f"wrote {result.policy} ({args.method} on {args.task}, {result.steps} steps, "
        f"{result.wall_seconds:.0f} s); learning curve {result.curve}"
    )


def _eval(args: argparse.Namespace) -> None:
    from dualgf.evaluation import evaluate

    report = evaluate(
        args.tasks,
        args.planners,
        args.seeds,
        episodes=args.episodes,
        out=args.out,
        horizon=args.horizon,
        resume=not args.no_resume,
        progress=not args.quiet,
        step_norm=args.step_norm,
        references=not args.no_references,
        field_backend=args.field_backend,
        pages=args.pages,
        workers=args.workers,
        address=args.address,
    )
    print(report.markdown_path.read_text())
    print(f"wrote {report.markdown_path} and {report.csv_path}")
    for page in report.pages:
        print(f"wrote the tables of {page}")


def _sweep(args: argparse.Namespace) -> None:
    from dualgf.sweeps import shipped_specs
    from dualgf.sweeps.runner import run_sweep
    from dualgf.sweeps.spec import load_spec

    if args.list or args.spec is None:
        for name in shipped_specs():
            spec = load_spec(name)
            print(f"{name}: {len(spec.trials())} trials; {spec.description}")
        return
    spec = load_spec(args.spec)
    out = args.out or f"out/sweeps/{spec.name}"
    report = run_sweep(
        spec,
        out,
        workers=args.workers,
        address=args.address,
        serial=args.serial,
        progress=not args.quiet,
    )
    print((report.folder / "results.md").read_text())
    if any(r.status == "ok" for r in report.records):
        from dualgf.sweeps.figures import plot_sweep

        print(f"wrote {plot_sweep(report, report.folder / 'results.png')}")
    start = (
        ""
        if report.ray_start_seconds is None
        else f", Ray started in {report.ray_start_seconds:.1f} s"
    )
    print(
        f"{report.ran} trials run, {len(report.records) - len(report.failed)} finished, "
        f"{len(report.failed)} failed, {report.wall_seconds:.0f} s{start}; "
        f"results in {report.folder}"
    )
    for record in report.failed:
        print(f"failed {record.settings}: {record.error.splitlines()[0] if record.error else '?'}")
    if report.failed:
        raise SystemExit(1)


def _figures(args: argparse.Namespace) -> None:
    from dualgf.figures import make_figures

    for path in make_figures(args.out, seed=args.seed, families=args.family):
        print(f"wrote {path}")


#: ``--field-backend``, shared by ``plan`` and ``eval`` (dualgf.planning.FIELD_BACKENDS).
_BACKEND_FLAG = ("--field-backend",)
_BACKEND_OPTIONS: dict[str, object] = {
    "choices": list(FIELD_BACKENDS),
    "default": "auto",
    "help": "how loaded fields are evaluated: natively in Rust where the core implements the "
    "network (auto, every shipped field), or as Python callbacks once per step (python)",
}


#: The files each subcommand writes, checked before it works: ``(argument, suffix)``, the
#: suffix added where the name has none (what numpy and matplotlib would add), ``None`` for
#: a folder. ``eval`` and ``convert-field`` check their own.
_OUTPUTS: dict[str, tuple[tuple[str, str | None], ...]] = {
    "demo": (("out", ".png"),),
    "sample": (("out", ".npz"),),
    "plan": (("out", ".png"),),
    "figures": (("out", None),),
    "train": (("out", ".safetensors"), ("checkpoint", "")),
    "train-baseline": (("out", None),),
}
#: The files each subcommand reads, checked to exist before it works.
_INPUTS: dict[str, tuple[str, ...]] = {
    "plan": ("target", "support"),
    "train": ("examples",),
    "train-baseline": ("target",),
    "field-quality": ("target", "support"),
}


def check_paths(args: argparse.Namespace) -> None:
    """Check a subcommand's inputs exist and its outputs can be written, before it works;
    an output's suffix is added to ``args`` where its name has none, so that the command
    writes, and says it wrote, that path. Raises ``InvalidInputError`` naming the path."""
    for name in _INPUTS.get(args.command, ()):
        value = getattr(args, name, None)
        if value is not None and not Path(value).is_file():
            what = "does not exist" if not Path(value).exists() else "is not a file"
            raise InvalidInputError(f"--{name.replace('_', '-')} {value!r} {what}")
    for name, suffix in _OUTPUTS.get(args.command, ()):
        value = getattr(args, name, None)
        if value is None:
            continue
        path = Path(value)
        if suffix is None:  # a folder: it may exist, as a folder
            if path.exists() and not path.is_dir():
                raise InvalidInputError(f"--{name} {value!r} is not a folder")
            if not path.exists():
                check_file_creatable(path / "file")
            elif not os.access(path, os.W_OK):
                raise InvalidInputError(f"cannot write into --{name} {value!r}")
            continue
        if path.is_dir():
            raise InvalidInputError(f"--{name} {str(path)!r} is a folder, not a file")
        if suffix and not path.suffix:
            path = path.with_suffix(suffix)
            setattr(args, name, str(path))
        check_file_creatable(path)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``dualgf`` command."""
    parser = argparse.ArgumentParser(prog="dualgf", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="sample examples, roll out a policy, write a PNG")
    demo.add_argument("--task", choices=tasks_of("navigation"), default="navigation-dynamic")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--out", default="out/navigation.png")
    demo.set_defaults(run=_demo)

    sample = sub.add_parser("sample", help="sample examples (or the room set) into an .npz file")
    sample.add_argument("kind", choices=["target", "support", "initial", "rooms"])
    sample.add_argument("--task", choices=TASKS, default="navigation-dynamic")
    sample.add_argument("--count", type=int, default=100_000, help="target / initial count")
    sample.add_argument(
        "--layouts", type=int, default=200, help="support: layouts (families without: states)"
    )
    sample.add_argument(
        "--per-layout", type=int, default=None, help="support: states per layout (family's)"
    )
    sample.add_argument(
        "--procedure",
        choices=SUPPORT_PROCEDURES,
        default="uniform",
        help="support: uniform over the free space, or the paper's appendix procedure",
    )
    sample.add_argument("--seed", type=int, default=0)
    sample.add_argument("--out", required=True)
    sample.set_defaults(run=_sample)

    from dualgf.fields.constants import BATCH_SIZE, HIDDEN_DIM, LEARNING_RATE, T_EPS
    from dualgf.planners import LEARNED_PLANNERS, PLANNERS

    plan = sub.add_parser("plan", help="plan episodes of a task, print metrics, draw a PNG")
    plan.add_argument("--task", choices=TASKS, default="navigation-static")
    plan.add_argument("--planner", choices=list(PLANNERS), default="dualgf")
    plan.add_argument("--episodes", type=int, default=1)
    plan.add_argument("--seed", type=int, default=0)
    plan.add_argument("--horizon", type=int, default=None)
    plan.add_argument("--target", default=None, help="target field file (default: shipped)")
    plan.add_argument("--support", default=None, help="support field file (default: shipped)")
    plan.add_argument("--out", default=None, help="PNG of the fields and episode 0")
    plan.add_argument(*_BACKEND_FLAG, **_BACKEND_OPTIONS)
    plan.set_defaults(run=_plan)

    from dualgf.evaluation import DEFAULT_SEEDS

    tb = sub.add_parser(
        "train-baseline",
        help="train a learned baseline (SB3 SAC, TarGF(SAC), GAIL, RCE, Heuristic(SAC))",
    )
    tb.add_argument("method", choices=list(LEARNED_PLANNERS))
    tb.add_argument("--task", choices=list(TASKS), default="navigation-static")
    tb.add_argument("--steps", type=int, default=500_000, help="environment steps (paper: 0.5 M)")
    tb.add_argument("--seed", type=int, default=0)
    tb.add_argument("--out", default=None, help="run directory (default runs/learned/...)")
    tb.add_argument("--eval-every", type=int, default=10_000, help="steps between curve points")
    tb.add_argument("--eval-episodes", type=int, default=20, help="validation episodes per point")
    tb.add_argument("--checkpoint-every", type=int, default=10_000)
    tb.add_argument("--resume", action="store_true", help="continue the run in --out")
    tb.add_argument(
        "--target", default=None, help="target field file TarGF(SAC) reads (default: shipped)"
    )
    tb.add_argument("--quiet", action="store_true", help="no progress bar")
    tb.set_defaults(run=_train_baseline)

    ev = sub.add_parser("eval", help="every planner on every task over seeds: the tables")
    ev.add_argument("--tasks", nargs="+", default=list(TASKS))
    ev.add_argument("--planners", nargs="+", default=list(PLANNERS))
    ev.add_argument("--seeds", nargs="+", type=int, default=list(DEFAULT_SEEDS))
    ev.add_argument("--episodes", type=int, default=100)
    ev.add_argument("--horizon", type=int, default=None)
    ev.add_argument("--out", default="out/eval")
    ev.add_argument("--no-resume", action="store_true", help="re-run finished runs too")
    ev.add_argument(
        "--pages",
        default=None,
        help="folder of results pages (docs/reproduction): writes each fully run family's "
        "tables into <family>.md",
    )
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.add_argument(
        "--step-norm",
        choices=["l2", "inf"],
        default=None,
        help="the controller of DualGF, and of DualGF+ where it has no escape (balls); Eq. 11: l2",
    )
    ev.add_argument(
        "--no-references",
        action="store_true",
        help="leave out the reference rows (exact fields, Oracle)",
    )
    ev.add_argument(*_BACKEND_FLAG, **_BACKEND_OPTIONS)
    ev.add_argument(
        "--workers",
        type=int,
        default=None,
        help="shard the runs over a local Ray cluster of this many cores (needs ray: "
        "pip install 'dualgf[distributed]')",
    )
    ev.add_argument("--address", default=None, help="shard the runs over the Ray cluster here")
    ev.set_defaults(run=_eval)

    sw = sub.add_parser(
        "sweep", help="a grid of trainings and evaluations on Ray (App. D.1-D.3), resumable"
    )
    sw.add_argument("spec", nargs="?", help="a spec file (TOML) or a shipped spec's name")
    sw.add_argument("--out", default=None, help="results folder (default out/sweeps/<name>)")
    sw.add_argument("--workers", type=int, default=None, help="cores of the local Ray cluster")
    sw.add_argument("--address", default=None, help="a Ray cluster's host:port")
    sw.add_argument(
        "--serial", action="store_true", help="run the trials one after another here, no Ray"
    )
    sw.add_argument("--list", action="store_true", help="list the shipped specs")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(run=_sweep)

    figs = sub.add_parser("figures", help="fields, trajectories of all planners, λ traces")
    figs.add_argument("--seed", type=int, default=0)
    figs.add_argument("--out", default="out/figures")
    figs.add_argument(
        "--family", nargs="+", choices=sorted(FAMILIES), help="only these families' pictures"
    )
    figs.set_defaults(run=_figures)

    quality = sub.add_parser(
        "field-quality", help="Navigation: learned fields against the exact ones, by band"
    )
    quality.add_argument("--target", default=None, help="target field file (default: shipped)")
    quality.add_argument("--support", default=None, help="support field file (default: shipped)")
    quality.add_argument("--states", type=int, default=8000, help="uniform free states")
    quality.add_argument("--near-goal", type=int, default=2000, help="states near their goal")
    quality.set_defaults(run=_field_quality)

    convert = sub.add_parser(
        "convert-field",
        help="convert a field file of format 1 (TorchScript) to format 2 (safetensors), or a "
        "policy zip whose target field is of format 1, "
        "without running code from it",
    )
    convert.add_argument("old", help="field file of format 1 (.pt) to read")
    convert.add_argument("new", help="field file of format 2 (.safetensors) to write")
    convert.set_defaults(run=_convert_field)

    train = sub.add_parser("train", help="train a target or support field on an examples file")
    train.add_argument("--examples", required=True, help=".npz written by `dualgf sample`")
    train.add_argument("--out", required=True, help="field file to write (.safetensors)")
    train.add_argument("--steps", type=int, required=True)
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--batch-size", type=int, default=BATCH_SIZE)
    train.add_argument("--lr", type=float, default=LEARNING_RATE)
    train.add_argument("--hidden", type=int, default=HIDDEN_DIM, help="hidden width")
    train.add_argument(
        "--t-max", type=float, default=1.0, help="train on t ~ U(t_min, t_max) (paper: 1)"
    )
    train.add_argument(
        "--t-min", type=float, default=T_EPS, help="lower end of the training t (paper: 1e-5)"
    )
    train.add_argument(
        "--score-target",
        choices=("sample", "posterior"),
        default="sample",
        help="regress on the drawn noise (Eq. 16) or on its posterior mean over the examples "
        "that share the condition (ours)",
    )
    train.add_argument(
        "--ema-rate",
        type=float,
        default=0.0,
        help="keep an exponential moving average of the weights at this rate and export it "
        "(score_sde's evaluation weights; 0: off, the last iterate)",
    )
    train.add_argument(
        "--noise-draws",
        type=int,
        default=1,
        help="noise draws (t, z) per example and step (ours; 1: Eq. 16's; the image networks "
        "encode each distinct scene once a batch, so more draws cost little)",
    )
    train.add_argument(
        "--network",
        default=None,
        help="score network by name (dualgf.fields.NETWORKS; default: the family's)",
    )
    train.add_argument("--checkpoint", default=None, help="checkpoint file (enables resume)")
    train.add_argument("--resume", action="store_true", help="continue from --checkpoint")
    train.add_argument("--threads", type=int, default=None, help="torch threads")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(run=_train)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        check_paths(args)
        args.run(args)
    except (DualGFError, OSError) as err:
        # One line, as argparse's own usage errors (exit status 2); --debug for the rest.
        if args.debug:
            raise
        print(f"dualgf: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        print("dualgf: interrupted", file=sys.stderr)
        return INTERRUPTED
    return 0


#: The exit status after Ctrl-C (128 + SIGINT, the shell's convention).
INTERRUPTED = 130


def run() -> None:
    """The ``dualgf`` command: :func:`main`, then exit. After Ctrl-C the process leaves at
    once: every output is already whole or absent (``dualgf._files``), and the interpreter's
    own teardown with torch loaded takes about a second, which a person who pressed Ctrl-C
    should not wait for."""
    status = main()
    if status == INTERRUPTED:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":
    run()
