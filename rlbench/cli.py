"""`rlbench` command line: train, evaluate, render, view, list, bench, sweep, report."""
from __future__ import annotations

import argparse
import errno
import json
import shutil
import subprocess
import sys
from pathlib import Path

from rlbench.cli_types import positive_int
from rlbench.sweeps.commands import add_parsers as add_sweep_parsers, report_command, sweep_command
from rlbench.bench import sb3_settings

EXAMPLES = """examples:
  rlbench train experiments/rotary_pendulum_swingup_energy_lqr.yaml
  rlbench train experiments/dcsc_pendulum_swingup_energy_lqr.yaml --set training.episodes=5 --seed 3
  rlbench train --resume runs/<name>/<stamp>-seed0
  rlbench evaluate runs/<name>/<stamp>-seed0 --episodes 10
  rlbench render runs/<name>/<stamp>-seed0 --out swingup.mp4
  rlbench view runs/<name>/<stamp>-seed0
"""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rlbench", description="TU Delft's RL-for-control demo robots in MuJoCo: train, evaluate, "
        "record and render learning controllers from experiment YAMLs.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    train = sub.add_parser("train", help="train (or just evaluate) a controller from an experiment YAML",
                           description="Train from CONFIG into runs/<name>/<stamp>-seed<k>/ (or --out DIR), "
                           "or continue a run with --resume RUN_DIR.")
    train.add_argument("config", nargs="?", type=Path, help="experiment YAML (see experiments/)")
    train.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                       help="override a config key, e.g. --set training.episodes=10 (repeatable)")
    train.add_argument("--seed", type=int, help="the run's seed (overrides the config's)")
    train.add_argument("--out", type=Path, help="write the run into exactly this directory")
    train.add_argument("--runs", type=Path, default=Path("runs"), help="root of run directories (default: runs)")
    train.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue RUN_DIR from its latest checkpoint "
                       "(--set may only raise training.episodes or change recording.* and video.*)")
    train.add_argument("--quiet", action="store_true", help="no progress bar")

    evaluate = sub.add_parser("evaluate", help="evaluate a run's delivered (or best, or latest) controller")
    evaluate.add_argument("run_dir", type=Path)
    evaluate.add_argument("--episodes", type=positive_int, default=10, help="greedy episodes to judge (default 10)")
    evaluate.add_argument("--checkpoint", choices=("best", "latest"),
                          help="default: the one the run delivers (its training.final_policy)")
    evaluate.add_argument("--seed", type=int, default=12345,
                          help="seed of the evaluation episodes: their start states and the task's noise (default 12345)")

    render = sub.add_parser("render", help="render a run's controller to an mp4 (off-screen)")
    render.add_argument("run_dir", type=Path)
    render.add_argument("--out", type=Path, help="output file (default: RUN_DIR/video.mp4)")
    render.add_argument("--episodes", type=positive_int, default=1, help="episodes to film (default 1)")
    render.add_argument("--checkpoint", choices=("best", "latest"),
                        help="default: the one the run delivers (its training.final_policy)")
    render.add_argument("--camera", help="camera name (default: the config's)")

    view = sub.add_parser("view", help="open a run's recording in the rerun viewer (or say how, when headless)")
    view.add_argument("run_dir", type=Path)

    sub.add_parser("list", help="list tasks, controllers and experiments")

    bench = sub.add_parser("bench", help="benchmarks: steps/s against raw MuJoCo and dm_control, learner rates")
    bench.add_argument("--steps", type=int, default=20000, help="environment steps per measurement")
    bench.add_argument("--out", type=Path, help="also write the results as JSON here")
    bench.add_argument("--batches", type=int, nargs="+", default=[1, 8, 64, 256], help="vector/rollout sizes N")
    bench.add_argument("--tasks", nargs="+", help="only these domain/task names (default: all)")
    bench.add_argument("--learning", action="store_true", help="also the time-to-learn table (with SB3 if installed)")
    bench.add_argument("--seeds", type=int, default=5, help="seeds per time-to-learn entry")
    bench.add_argument("--experiments", nargs="+", default=[], metavar="YAML",
                       help="time to learn of these experiments to their own success criteria over --seeds "
                            "seeds ('all': every YAML in experiments/; slow ones take minutes to an hour a seed)")
    bench.add_argument("--jobs", type=int, default=1, help="processes for --experiments (default 1)")
    sb3_settings.add_option(bench, "with --experiments: also Stable-Baselines3 next to each online experiment, "
                                   "on its task, criterion and budget")
    bench.add_argument("--results", type=Path, default=Path("runs/time_to_learn"),
                       help="where --experiments keeps each seed's result; a rerun reuses them (default: "
                            "runs/time_to_learn)")
    add_sweep_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from controllers import CheckpointError, ConfigError
    from rlbench.run.episode import SimulationDiverged
    from rlbench.run.experiment import WriteFailed
    from rlbench.run.rundir import InUse

    try:
        return COMMANDS[args.command](args)
    except (ConfigError, CheckpointError, InUse, FileNotFoundError, FileExistsError) as err:
        print(f"rlbench {args.command}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:   # a path that cannot be made or written: say which and why, in one line
        print(f"rlbench {args.command}: error: {err.filename or ''}: {err.strerror or err} "
              f"({errno.errorcode.get(err.errno, err.errno)})", file=sys.stderr)
        return 2
    except SimulationDiverged as err:
        print(f"rlbench {args.command}: simulation diverged: {err}", file=sys.stderr)
        return 3
    except WriteFailed as err:
        print(f"rlbench {args.command}: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"rlbench {args.command}: interrupted; the last checkpoint is kept (resume with --resume RUN_DIR)",
              file=sys.stderr)
        return 130


def _train(args) -> int:
    from rlbench.run import config as config_lib, stopping
    from rlbench.run.experiment import Run

    if args.resume:
        if args.config or args.out or args.seed is not None:
            raise config_lib.ConfigError("--resume RUN_DIR takes no CONFIG, --out or --seed (the run has them)")
        run = Run.open(args.resume, quiet=args.quiet, overrides=args.overrides)
    else:
        if args.config is None:
            raise config_lib.ConfigError("train: give a CONFIG (an experiment YAML) or --resume RUN_DIR")
        overrides = list(args.overrides) + ([f"seed={args.seed}"] if args.seed is not None else [])
        run = Run.create(config_lib.load(args.config, overrides), args.out, args.runs, quiet=args.quiet)
    with stopping.handled():
        summary = run.train()
    print(json.dumps(summary, indent=2))
    print(f"run directory: {run.run_dir}")
    if summary["status"] == "interrupted":
        print(f"rlbench train: interrupted after training episode {summary['episodes']}; resume from the last "
              f"checkpoint with --resume {run.run_dir}", file=sys.stderr)
        return 130
    return 0


def _evaluate(args) -> int:
    from rlbench.run.experiment import Run

    run = Run.open(args.run_dir, quiet=True)
    checkpoint = _load_checkpoint(run, args)
    figures, _ = run.evaluate(args.episodes, args.seed)
    print(json.dumps({"run_dir": str(args.run_dir), "checkpoint": checkpoint, "episodes": args.episodes,
                      **figures}, indent=2))
    return 0


def _load_checkpoint(run, args) -> str:
    """Load `--checkpoint` (default: the one the run delivers, its training.final_policy) into
    the run's controller; returns its name."""
    from rlbench.run.experiment import CHECKPOINT

    name = args.checkpoint or run.config.training.final_policy
    run.controller.load(args.run_dir / CHECKPOINT / f"{name}.npz")
    return name


def _render(args) -> int:
    from rlbench.run.assembly import make_env
    from rlbench.run.experiment import Run

    run = Run.open(args.run_dir, quiet=True)
    _load_checkpoint(run, args)
    out = args.out or args.run_dir / "video.mp4"
    from rlbench.run import rundir
    from rlbench.run.artifacts import render_video

    video = run.config.video.model_copy(update={"episodes": args.episodes,
                                                **({"camera": args.camera} if args.camera else {})})
    # a video written into the run directory is the run's file: not while another process owns the run
    lock = rundir.own(args.run_dir) if out.resolve().parent == args.run_dir.resolve() else None
    try:
        frames = render_video(out, run.controller, make_env(run.config, 12345, evaluation=True), run.problem, video,
                              run.hold_steps)
    finally:
        if lock is not None:
            rundir.release(lock)
    print(f"wrote {out} ({frames} frames)")
    return 0


def _view(args) -> int:
    recordings = sorted(Path(args.run_dir).glob("recording*.rrd"))
    if not recordings:
        raise FileNotFoundError(f"no recording*.rrd in {args.run_dir}")
    rerun = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    command = [rerun, *map(str, recordings)]
    import os

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        from rlbench.run.viewer import how_to_view

        print("no display here; " + how_to_view(recordings))
        return 0
    return subprocess.call(command)


def _list(args) -> int:
    import controllers
    from rlbench import suite

    print("tasks (domain/task):")
    for domain, tasks in suite.task_names().items():
        for task in tasks:
            print(f"  {domain}/{task}")
    print("controllers:")
    for name, cls in sorted(controllers.REGISTRY.items()):
        doc = (cls.__doc__ or sys.modules[cls.__module__].__doc__ or "").strip().splitlines()[0:1]
        doc = doc[0] if doc else ""   # the class's summary line, else its module's
        print(f"  {name:28s} {'learns ' if cls.learns else '       '}{doc}")
    experiments = Path("experiments")
    if experiments.is_dir():
        print("experiments:")
        for path in sorted(experiments.glob("*.yaml")):
            print(f"  {path}")
    return 0


def _bench(args) -> int:
    from rlbench.bench import speed as bench

    results = bench.run(steps=args.steps, batches=args.batches, learning=args.learning, seeds=args.seeds,
                        tasks=args.tasks, experiments=args.experiments, jobs=args.jobs, results_dir=args.results,
                        sb3=sb3_settings.chosen(args.sb3))
    if args.out:
        args.out.write_text(json.dumps(results, indent=2))
    print(bench.format_table(results))
    return 0


COMMANDS = {"train": _train, "evaluate": _evaluate, "render": _render, "view": _view, "list": _list,
            "bench": _bench, "sweep": sweep_command, "report": report_command}

if __name__ == "__main__":
    sys.exit(main())
