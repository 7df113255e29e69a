"""The experiment runner: validate ► build ► train ► evaluate, into a run directory.

A reader can follow one run from top to bottom in `Run.train`: build the task and the
controller, do the controller's offline work (`prepare`), then loop over training episodes
(act, step, learn), evaluating and checkpointing on schedule; finally evaluate, render the
video and write `summary.json`. Non-learning controllers go through the same loop with zero
training episodes (they are evaluated only).
"""
from __future__ import annotations

import copy
import errno
import math
import sys
import time
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

import controllers
from rlbench.run import config as config_lib
from rlbench.run import rundir
from rlbench.run.artifacts import DeliveredPolicy, RunArtifacts
from rlbench.run.assembly import EVAL_ENV, assemble, make_env, seed_for
from rlbench.run.episode import EpisodeResult, SimulationDiverged, run_episode
from rlbench.run.evaluation import evaluate
from rlbench.run.memory import peak_rss_mb
from rlbench.problem import describe, random_state, set_random_state, supports_margin
from rlbench.run import recording, stopping

CHECKPOINT = "checkpoint"
LATEST = "latest.npz"        # the checkpoint: controller, loop position, training env generator
BEST = "best.npz"            # the controller of the best evaluation
RUNNER_JSON = "runner.json"  # a readable copy of the loop position
CONFIRMATION = 1             # the sub-stream of evaluation i's seeds that `training.stop_when_solved` confirms on
RUNNER_STATE = ("episode", "env_steps", "wall_s", "evaluations", "prepared", "prepare_figures", "best_return",
                "best_metric", "best_episode", "last_eval", "resumes", "solved_at")
# what checkpoints made before these were kept restore them as (best_metric None: such a run goes
# on picking its best evaluation by mean return alone, as it did)
RUNNER_STATE_DEFAULTS = {"best_metric": None, "best_episode": None, "solved_at": None}


class WriteFailed(RuntimeError):
    """A file of the run could not be written (a full disk); the message names it and the errno."""


def _close_recording(artifacts: RunArtifacts, run_dir: Path) -> None:
    """Finish the recording file; rerun's writer thread reports a failed write (a full disk) as
    a RuntimeError when the file is closed: an OSError naming the recording here."""
    try:
        artifacts.close()
    except RuntimeError as err:
        raise OSError(errno.EIO, f"the recording could not be finished (rerun: {err}; its own error above says "
                                 "why, e.g. no space left on device)", str(run_dir / "recording*.rrd")) from err


def _check_empty(run_dir: Path) -> None:
    """A new run goes into an empty directory only (its lock file aside)."""
    found = sorted(p.name for p in run_dir.iterdir() if p.name != rundir.LOCK)
    if "config.yaml" in found:
        raise FileExistsError(f"{run_dir} already holds a run; use --resume {run_dir} to continue it")
    if found:
        raise FileExistsError(f"{run_dir} is not empty and holds no run (it has {', '.join(found[:5])}"
                              f"{', ...' if len(found) > 5 else ''}); give --out a new or empty directory")


class Run:
    """One run directory and everything live that belongs to it."""

    def __init__(self, config: config_lib.ExperimentConfig, run_dir: Path, quiet: bool = False):
        self.config = config
        self.run_dir = run_dir
        self.quiet = quiet
        built = assemble(config)
        self.env, self.problem, self.controller, self.hold_steps = (built.env, built.problem, built.controller,
                                                                    built.hold_steps)
        if config.evaluation.task_kwargs:
            self._check_evaluation_task(config)
        if config.training.stop_when_solved and config.training.confirmation_margin != 1.0 \
                and not supports_margin(self.env):
            raise config_lib.ConfigError(
                f"training.confirmation_margin: {config.training.confirmation_margin}; task {config.task.domain}/"
                f"{config.task.name}'s success region is not a box on the state, so it cannot be shrunk; allowed: 1.0")
        self.metrics = rundir.CsvLog(run_dir / "metrics.csv", rundir.METRICS_COLUMNS)
        self.evals = rundir.CsvLog(run_dir / "eval.csv", rundir.EVAL_COLUMNS)
        self.episode = 0           # training episodes done
        self.env_steps = 0         # training env steps done
        self.wall_s = 0.0          # wall seconds spent, over all sessions of this run
        self.evaluations = 0
        self.prepared = False
        self.prepare_figures: dict[str, float] = {}
        self.best_return = -math.inf       # the best evaluation: its mean return,
        self.best_metric = -math.inf       # ... its success metric (`success.metric`; compared first)
        self.best_episode: int | None = None   # ... and the training episodes before it
        self.last_eval: dict[str, float] | None = None
        self.solved_at: int | None = None   # the episode after which `training.stop_when_solved` ended training
        self.resumes = 0
        self.restored = False      # from a checkpoint
        self._logs_trimmed = False  # the logs hold no rows beyond the loop position
        self._lock = None           # the run directory's lock while this Run owns it (`rundir.own`)
        self._rewrite_config = False  # resumed with --set: config.yaml is to say what the run now is

    def _check_evaluation_task(self, config: config_lib.ExperimentConfig) -> None:
        """The evaluation task's options must leave the controller's interface as it was."""
        judged = describe(make_env(config, 0, evaluation=True))
        for what in ("observation_spec", "action_spec", "observation_names"):
            if getattr(judged, what) != getattr(self.problem, what):
                raise config_lib.ConfigError(
                    f"evaluation.task_kwargs {dict(config.evaluation.task_kwargs)}: change the task's {what} "
                    f"({getattr(judged, what)} instead of {getattr(self.problem, what)}); only options that keep "
                    "the observation and action interface may differ between training and evaluation")

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def create(cls, config: config_lib.ExperimentConfig, out: Path | None, runs_root: Path,
               quiet: bool = False) -> "Run":
        """A new run in `out` (a new or empty directory) or in a fresh `runs_root/<name>/<stamp>-seed<k>`,
        owned by this Run (`rundir.own`) until its `train` ends."""
        run_dir = Path(out) if out else rundir.new_run_dir(runs_root, config.name, config.seed)
        run = cls(config, run_dir, quiet)  # builds the task and controller: a bad config leaves no directory
        run_dir.mkdir(parents=True, exist_ok=True)
        _check_empty(run_dir)            # before the lock file, so a refused directory keeps only its own files
        run._lock = rundir.own(run_dir)
        try:
            _check_empty(run_dir)        # again: another process may have made its run here meanwhile
            (run_dir / CHECKPOINT).mkdir()
            rundir.write_config(run_dir, config.model_dump(mode="json"))
        except BaseException:
            run._release()
            raise
        return run

    def _release(self) -> None:
        if self._lock is not None:
            rundir.release(self._lock)
            self._lock = None

    @classmethod
    def open(cls, run_dir: Path, quiet: bool = False, overrides: list[str] = ()) -> "Run":
        """The run in `run_dir`, restored from its latest checkpoint."""
        run_dir = Path(run_dir)
        config_lib.check_resume_overrides(list(overrides))
        raw = config_lib.apply_overrides(rundir.read_config(run_dir), list(overrides))
        run = cls(config_lib.validate(raw), run_dir, quiet)
        run._rewrite_config = bool(overrides)
        if (run_dir / CHECKPOINT / LATEST).is_file():
            run._restore()
        elif any((run_dir / CHECKPOINT).glob("*.pkl")):
            raise controllers.CheckpointError(
                f"{run_dir / CHECKPOINT} holds pickle checkpoints (*.pkl) of an older rlbench; they are never "
                f"loaded, since opening a pickle can run code: train the run again")
        return run

    def _restore(self) -> None:
        """The controller, the loop position and the training environment's generator, all from
        `latest.npz`, each checked against this run before the run uses any of it."""
        path = self.run_dir / CHECKPOINT / LATEST
        extra = self.controller.load(path)
        task = f"{self.config.task.domain}/{self.config.task.name}"
        if extra.get("task") != task:
            raise controllers.CheckpointError(f"checkpoint {path} was made on task {extra.get('task')}, this run "
                                              f"trains {task}")
        try:
            runner = {key: extra["runner"][key] if key not in RUNNER_STATE_DEFAULTS
                      else extra["runner"].get(key, RUNNER_STATE_DEFAULTS[key]) for key in RUNNER_STATE}
            set_random_state(self.env, extra["env_random"])
        except (KeyError, TypeError, ValueError) as err:
            raise controllers.CheckpointError(f"checkpoint {path}: no loop position or environment generator "
                                              f"({type(err).__name__}: {err})") from None
        if runner["episode"] > self.config.training.episodes:
            raise config_lib.ConfigError(f"training.episodes: {self.config.training.episodes} is fewer than the "
                                         f"{runner['episode']} episodes {self.run_dir} has trained")
        for key, value in runner.items():
            setattr(self, key, value)
        self.resumes += 1
        self.restored = True

    def _drop_rows_after_the_checkpoint(self) -> None:
        """Rows written after the last checkpoint are redone: drop them so nothing is counted
        twice (all of them for a run stopped before its first checkpoint). Only training does
        this, so `evaluate` on a run that is still training loses none of its rows."""
        if self._logs_trimmed:
            return
        self.metrics.truncate(self.episode)
        self.evals.truncate(self.episode + 1 if self.restored else 0)
        self._logs_trimmed = True

    # --- the loop ---------------------------------------------------------------------------
    def train(self) -> dict[str, Any]:
        """Train to the configured number of episodes (from wherever the run stands), evaluate, summarise.

        Under `rlbench.run.stopping.handled()` (the CLI), a SIGINT/SIGTERM stops the run: after a
        training episode with a checkpoint there, or within a prepare chunk, an evaluation
        episode or a step of the final phase with the last checkpoint kept; either way with
        status "interrupted". The run directory is owned (`rundir.own`) from before the first
        write to the end: a second owner is refused with the owner's pid."""
        if self._lock is None:
            self._lock = rundir.own(self.run_dir)
        try:
            return self._train()
        finally:
            self._release()

    def _train(self) -> dict[str, Any]:
        cfg = self.config
        if self._rewrite_config:
            rundir.update_config(self.run_dir, cfg.model_dump(mode="json"))
            self._rewrite_config = False
        self._set_aside_cut_recordings()
        artifacts = RunArtifacts(self.run_dir, self.env, self.problem, cfg, resume_index=self.resumes)
        started = time.perf_counter()
        wall_before = self.wall_s
        bar = None
        self._drop_rows_after_the_checkpoint()
        try:
            if not self.prepared:
                self._prepare()
                self.prepared = True
                artifacts.log_snapshots(self.controller, self.episode)
            bar = tqdm(total=cfg.training.episodes, initial=self.episode, desc=cfg.name, unit="ep",
                       disable=self.quiet or cfg.training.episodes == 0, dynamic_ncols=True)
            while self.episode < cfg.training.episodes and self.solved_at is None:
                record = cfg.recording.enabled and (self.episode % cfg.recording.every == 0
                                                    or self.episode == cfg.training.episodes - 1)  # the last too
                result = run_episode(self.env, self.controller, explore=True, learn=self.controller.learns,
                                     discount=self.problem.discount, hold_steps=self.hold_steps, record=record)
                self.env_steps += result.length
                self.wall_s = wall_before + time.perf_counter() - started
                self._log_training_episode(result, artifacts)
                self.episode += 1
                bar.update(1)
                bar.set_postfix(steps=self.env_steps, ret=f"{result.episode_return:.3g}",
                                sps=f"{self.env_steps / max(self.wall_s, 1e-9):.0f}")
                if self.episode % cfg.training.eval_every == 0 or self.episode == cfg.training.episodes:
                    self._evaluate(artifacts)
                    artifacts.log_snapshots(self.controller, self.episode)
                if self.episode % cfg.training.checkpoint_every == 0:
                    self._checkpoint()
                if stopping.requested():
                    self._checkpoint()
                    raise stopping.Stopped("after a training episode")
            if self.solved_at is not None:   # training ended early: the bar ends full, at that episode
                bar.total = self.episode
                bar.set_postfix_str("solved: training ended")
            bar.close()
            if self.last_eval is None or self.last_eval["episode"] != self.episode:
                self._evaluate(artifacts)
            self.wall_s = wall_before + time.perf_counter() - started
            self._checkpoint()
            stopping.check()
            self.metrics.ensure_exists()
            delivered, judged, video_seed = self._delivered_policy()
            artifacts.finish(delivered, self.metrics.rows(), self.evals.rows())
            if cfg.video.enabled:  # the final evaluation's episodes, seen again
                stopping.check()
                artifacts.render_video(delivered, make_env(cfg, video_seed, evaluation=True), self.hold_steps)
            _close_recording(artifacts, self.run_dir)
            return self._summarise(status="completed", judged=judged)
        except stopping.Stopped:
            self.wall_s = wall_before + time.perf_counter() - started
            return self._summarise(status="interrupted")
        except OSError as err:   # a full disk, a file that cannot be written
            self.wall_s = wall_before + time.perf_counter() - started
            problem = f"{err.filename}: {err.strerror} ({errno.errorcode.get(err.errno, err.errno)})"
            try:
                self._summarise(status="failed", error=problem)
                said = "summary.json says failed"
            except OSError:
                said = "summary.json could not be written"
            raise WriteFailed(f"{problem}; the last checkpoint in {self.run_dir / CHECKPOINT} is whole; {said}") \
                from err
        except SimulationDiverged as err:
            self.wall_s = wall_before + time.perf_counter() - started
            self._summarise(status="diverged", error=str(err))
            raise SimulationDiverged(f"{err} (training episode {self.episode}; last checkpoint kept in "
                                     f"{self.run_dir / CHECKPOINT}; details in summary.json)") from err
        finally:
            if bar is not None:
                bar.close()
            try:
                artifacts.close()
            except (OSError, RuntimeError):   # after another failure, the one reported; the cut recording
                pass                          # is set aside when the run resumes

    def _set_aside_cut_recordings(self) -> None:
        """A recording cut off by a killed process (or a full disk) has no footer and fails
        `rerun rrd verify`: rename it to `<name>.incomplete`, so every .rrd of the run verifies."""
        for path in sorted(self.run_dir.glob("recording*.rrd")):
            if not recording.is_finished(path):
                aside = path.with_name(path.name + ".incomplete")
                path.replace(aside)
                print(f"{path} was cut off (its process was killed, or the disk was full); set aside as {aside.name}",
                      file=sys.stderr)

    def _prepare(self) -> None:
        """The controller's offline work, with a progress bar once it reports progress."""
        bars: list[tqdm] = []

        def progress(done: int, total: int) -> None:
            stopping.check()
            if not bars:
                bars.append(tqdm(total=total, desc=f"{self.config.name}: prepare", disable=self.quiet,
                                 dynamic_ncols=True))
            bars[0].total = total
            bars[0].n = done
            bars[0].refresh()

        self.prepare_figures = {k: float(v) for k, v in self.controller.prepare(progress).items()}
        for bar in bars:
            bar.close()

    def _log_training_episode(self, result: EpisodeResult, artifacts: RunArtifacts) -> None:
        row = {"episode": self.episode, "env_steps": self.env_steps, "wall_s": round(self.wall_s, 4),
               "return": result.episode_return, "discounted_return": result.discounted_return,
               "length": result.length, "success": result.success, **result.figures}
        self.metrics.append(row)
        artifacts.log_episode(self.episode, self.env_steps, row, result.trajectory)

    def evaluate(self, episodes: int, seed: int) -> tuple[dict[str, float], list[EpisodeResult]]:
        """`evaluate` of this run's controller (an evaluation never advances its counters,
        schedules or random stream)."""
        return evaluate(self.config, self.controller, episodes, seed, self.hold_steps, self.problem.discount)

    def _evaluate(self, artifacts: RunArtifacts) -> None:
        figures, results = self.evaluate(self.config.evaluation.episodes,
                                         seed_for(self.config.seed, EVAL_ENV, self.evaluations))
        self.evaluations += 1
        row = {"episode": self.episode, "env_steps": self.env_steps, **figures}
        self.evals.append(row)
        self.last_eval = row
        artifacts.log_evaluation(self.episode, row, results[0].trajectory)
        metric, mean_return = figures[self.config.success.metric], figures["mean_return"]
        if metric >= self.config.success.threshold and self._confirmed():
            self.solved_at = self.episode
        if self.best_metric is None:
            better = mean_return > self.best_return
        else:                                        # the criterion's metric first
            better = (metric, mean_return) > (self.best_metric, self.best_return)
        if better:
            self.best_return, self.best_episode = mean_return, self.episode
            self.best_metric = None if self.best_metric is None else metric
            self.controller.save(self.run_dir / CHECKPOINT / BEST)

    def _confirmed(self) -> bool:
        """`training.stop_when_solved: M`: whether the policy that has just met the criterion meets
        it on M more fresh episodes too (seeds `seed_for(seed, EVAL_ENV, i, CONFIRMATION)` for
        evaluation i), each judged inside the region shrunk by `training.confirmation_margin`;
        False when the switch is off."""
        more = self.config.training.stop_when_solved
        if more == 0:
            return False
        figures, _ = evaluate(self.config, self.controller, more,
                              seed_for(self.config.seed, EVAL_ENV, self.evaluations - 1, CONFIRMATION),
                              self.hold_steps, self.problem.discount, recorded=0,
                              margin=self.config.training.confirmation_margin)
        return figures[self.config.success.metric] >= self.config.success.threshold

    def _checkpoint(self) -> None:
        """Save the controller, the training environment's random state and the loop position
        in ONE file (`latest.npz`, one atomic replace: an interrupted save leaves the previous
        checkpoint whole), then a readable copy of the loop position (`runner.json`).

        Checkpoints fall between episodes, so the environment's physics state is not needed:
        the next episode starts with a reset drawn from the restored generator.
        """
        directory = self.run_dir / CHECKPOINT
        position = {key: getattr(self, key) for key in RUNNER_STATE}
        self.controller.save(directory / LATEST, runner=position, env_random=random_state(self.env),
                             task=f"{self.config.task.domain}/{self.config.task.name}")
        rundir.write_json(directory / RUNNER_JSON, position)

    def _delivered_policy(self) -> tuple[DeliveredPolicy, dict[str, Any], int]:
        """(the policy the run delivers, its final evaluation's figures, that evaluation's seed).

        `training.final_policy: latest`: the trained controller and its last evaluation. `best`:
        the controller of the best evaluation (`best.npz`). A policy picked by its evaluations
        (the best one, or the latest once `training.stop_when_solved` ended training) is judged
        once more on fresh episodes (the next evaluation seed, every episode recorded), so its
        figures are not the ones it was picked by."""
        path = self.run_dir / CHECKPOINT / BEST
        if self.config.training.final_policy == "best" and path.is_file():
            policy = copy.deepcopy(self.controller)
            policy.load(path)
            after = ("an evaluation whose episode was not recorded" if self.best_episode is None
                     else f"the evaluation after training episode {self.best_episode}")
            label, episode = f"best ({after})", self.episode if self.best_episode is None else self.best_episode
        elif self.solved_at is not None:
            policy, episode = self.controller, self.episode
            margin = self.config.training.confirmation_margin
            within = "" if margin == 1.0 else f" inside {margin:g} of the region"
            label = (f"latest (training ended after episode {self.solved_at}: its evaluation and "
                     f"{self.config.training.stop_when_solved} more episodes{within} met the criterion)")
        else:
            latest = DeliveredPolicy(self.controller, "latest", self.episode)
            return latest, {**(self.last_eval or {}), "policy": "latest"}, \
                seed_for(self.config.seed, EVAL_ENV, self.evaluations - 1)
        seed = seed_for(self.config.seed, EVAL_ENV, self.evaluations)
        episodes = self.config.evaluation.episodes
        figures, results = evaluate(self.config, policy, episodes, seed, self.hold_steps, self.problem.discount,
                                    recorded=episodes)
        delivered = DeliveredPolicy(policy, label, episode, [r.trajectory for r in results])
        return delivered, {**figures, "policy": label}, seed

    def _summarise(self, status: str, error: str | None = None, judged: dict[str, Any] | None = None) -> dict[str, Any]:
        cfg = self.config.success
        final = judged if judged is not None else (self.last_eval or {})
        value = final.get(cfg.metric)
        summary = {
            "experiment": self.config.name,
            "status": status,
            "seed": self.config.seed,
            "episodes": self.episode,
            "env_steps": self.env_steps,
            "wall_s": round(self.wall_s, 3),
            "eval_mean_return": final.get("mean_return"),
            "eval_std_return": final.get("std_return"),
            "eval_mean_discounted_return": final.get("mean_discounted_return"),
            "eval_success_rate": final.get("success_rate"),
            "prepare": self.prepare_figures,
            "peak_rss_mib": round(peak_rss_mb(), 1),  # the process's (`rlbench train`: this run's)
            "criterion": (f"final evaluation {cfg.metric} >= {cfg.threshold} over {self.config.evaluation.episodes} "
                          f"episodes (an episode succeeds when the task's success region holds for its last "
                          f"{cfg.hold_seconds} s)"),
            "success": bool(status == "completed" and value is not None and value >= cfg.threshold),
        }
        if judged is not None:
            summary["final_policy"] = judged["policy"]
        if self.config.training.stop_when_solved:
            summary["solved_at_episode"] = self.solved_at   # where training ended (None: it did not)
        if error:
            summary["error"] = error
        rundir.write_json(self.run_dir / "summary.json", summary)
        return summary
