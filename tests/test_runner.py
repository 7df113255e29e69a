"""`rlbench train` end to end: every file of the run directory, resume, recording and video read back."""
import copy
import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import imageio_ffmpeg
import numpy as np
import pytest
import yaml

from rlbench.run import config as config_lib
from rlbench.cli import main
from rlbench.run.episode import SimulationDiverged
from rlbench.run import evaluation, experiment
from rlbench.run.experiment import Run
from rlbench.run.recording import read_column, read_entities

RUN_FILES = ("config.yaml", "metrics.csv", "eval.csv", "checkpoint/latest.npz", "checkpoint/best.npz",
             "checkpoint/runner.json", "recording.rrd", "summary.json")
LEARNER = {
    "name": "cleaning_q_learning",
    "seed": 4,
    "task": {"domain": "cleaning_robot", "name": "default"},
    "controller": {"name": "q_learning", "params": {"alpha": 0.2}},
    "training": {"episodes": 12, "eval_every": 4, "checkpoint_every": 4},
    "evaluation": {"episodes": 3},
    "recording": {"every": 2},
    "video": {"enabled": False},
    "success": {"hold_seconds": 1.0},
}


def _write(tmp_path, raw) -> Path:
    path = tmp_path / f"{raw['name']}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _verify(rrd: Path) -> None:
    rerun = Path(sys.executable).with_name("rerun")
    result = subprocess.run([str(rerun), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_train_writes_the_whole_run_directory_and_video(tmp_path):
    out = tmp_path / "run"
    code = main(["train", "experiments/dcsc_pendulum_swingup_energy_lqr.yaml", "--out", str(out), "--quiet",
                 "--set", "evaluation.episodes=1", "--set", "video.width=160", "--set", "video.height=120"])
    assert code == 0
    for name in RUN_FILES + ("video.mp4", "trajectory.png"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["success"] is True, summary
    assert "success_rate >= 1.0" in summary["criterion"]
    assert 50 < summary["peak_rss_mib"] < 1e5   # the process's peak resident memory, MiB
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["seed"] == 0 and config["_provenance"]["versions"]["mujoco"]
    assert len(_csv(out / "eval.csv")) == 1

    # The video: one 3 s episode at Ts = 5 ms (600 steps), the start and every 4th step after it
    # rendered (50 fps, real time): 151 frames, 3.02 s.
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out / "video.mp4"))
    assert frames == 151 and seconds == pytest.approx(3.02, abs=0.03)
    reader = imageio_ffmpeg.read_frames(str(out / "video.mp4"))
    meta = next(reader)
    assert meta["fps"] == pytest.approx(50.0)
    first = np.frombuffer(next(reader), dtype=np.uint8)
    assert first.std() > 5, "the first frame is blank"

    # The recording: it verifies, holds the geometry and reads back the evaluation's states.
    _verify(out / "recording.rrd")
    entities = read_entities(out / "recording.rrd")
    assert any(e.startswith("world/") for e in entities)
    steps, angles = read_column(out / "recording.rrd", "evaluations/after_episode_00000/state/pendulum_angle",
                                timeline="eval_step")
    assert len(angles) == 600 and angles[0] == pytest.approx(-np.pi), "the evaluation starts hanging"


def test_learner_run_resumes_from_its_checkpoint(tmp_path):
    config = _write(tmp_path, LEARNER)
    whole = tmp_path / "whole"
    assert main(["train", str(config), "--out", str(whole), "--quiet"]) == 0

    # The same run, stopped after 8 episodes (its checkpoint) and resumed to 12.
    part = tmp_path / "part"
    assert main(["train", str(config), "--out", str(part), "--quiet", "--set", "training.episodes=8"]) == 0
    assert main(["train", "--resume", str(part), "--quiet", "--set", "training.episodes=12"]) == 0
    rows_whole, rows_part = _csv(whole / "metrics.csv"), _csv(part / "metrics.csv")
    assert [r["episode"] for r in rows_part] == [str(i) for i in range(12)]
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(rows_part) == strip(rows_whole), "a resumed run continues exactly where it stopped"
    assert (part / "recording-resume1.rrd").is_file()
    _verify(part / "recording.rrd")
    _, returns = read_column(part / "recording.rrd", "metrics/return", timeline="episode")
    assert list(returns) == [float(r["return"]) for r in rows_part[:8]]


def kill_during_episode(episode: int, run: Run, monkeypatch) -> None:
    """Train `run` until it is stopped (as if SIGKILLed) when episode `episode` starts."""
    started = []
    original = experiment.run_episode

    def killed(*args, **kwargs):
        if kwargs["explore"]:  # a training episode (evaluations are greedy)
            if len(started) == episode:
                raise SystemExit("killed")
            started.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(experiment, "run_episode", killed)
    with pytest.raises(SystemExit):
        run.train()
    monkeypatch.undo()


def test_a_run_killed_before_its_first_checkpoint_starts_again_without_duplicate_rows(tmp_path, monkeypatch):
    whole = Run.create(config_lib.validate(LEARNER), tmp_path / "whole", tmp_path, quiet=True)
    whole.train()
    killed = Run.create(config_lib.validate(LEARNER), tmp_path / "killed", tmp_path, quiet=True)
    kill_during_episode(3, killed, monkeypatch)  # before the first checkpoint (after episode 4)
    assert len(_csv(tmp_path / "killed" / "metrics.csv")) == 3
    assert not (tmp_path / "killed" / "checkpoint" / "runner.json").exists()
    Run.open(tmp_path / "killed", quiet=True).train()
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(_csv(tmp_path / "killed" / "metrics.csv")) == strip(_csv(tmp_path / "whole" / "metrics.csv"))


@pytest.mark.parametrize("crash", ["before the checkpoint file's replace", "after it, before runner.json"])
def test_a_run_killed_while_checkpointing_resumes_from_a_whole_checkpoint(crash, tmp_path, monkeypatch):
    """The checkpoint is one file written by one atomic replace: killed before the replace, the
    previous checkpoint (episode 4) is whole; killed after it, the new one (8) is, even though
    the readable runner.json is still the old one. Either way the resumed run equals an
    uninterrupted one."""
    whole = Run.create(config_lib.validate(LEARNER), tmp_path / "whole", tmp_path, quiet=True)
    whole.train()
    run = Run.create(config_lib.validate(LEARNER), tmp_path / "killed", tmp_path, quiet=True)
    calls = []

    def killed_at_the_second(name, original):
        def wrapped(path, *args):
            if Path(path).name == name:
                calls.append(name)
                if len(calls) == 2:      # the checkpoint after episode 8
                    raise SystemExit("killed")
            return original(path, *args)
        return wrapped

    if crash.startswith("before"):
        monkeypatch.setattr(Path, "replace", killed_at_the_second("latest.npz.tmp", Path.replace))
    else:
        monkeypatch.setattr(experiment.rundir, "write_json",
                            killed_at_the_second("runner.json", experiment.rundir.write_json))
    with pytest.raises(SystemExit):
        run.train()
    monkeypatch.undo()
    expected_episode = 4 if crash.startswith("before") else 8
    assert json.loads((tmp_path / "killed" / "checkpoint" / "runner.json").read_text())["episode"] == 4
    resumed = Run.open(tmp_path / "killed", quiet=True)
    assert resumed.episode == expected_episode
    resumed.train()
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(_csv(tmp_path / "killed" / "metrics.csv")) == strip(_csv(tmp_path / "whole" / "metrics.csv"))


@pytest.mark.parametrize("final_policy", ["latest", "best"])
def test_the_delivered_policy_is_the_one_judged_in_the_summary(final_policy, tmp_path):
    """latest: the summary holds the last evaluation. best: the controller of the evaluation with
    the best success rate (the criterion's metric), then the best mean return (the first such),
    judged again on the next evaluation seed."""
    config = config_lib.validate({**LEARNER, "training": {**LEARNER["training"], "final_policy": final_policy}})
    run = Run.create(config, tmp_path / final_policy, tmp_path, quiet=True)
    summary = run.train()
    evals = _csv(tmp_path / final_policy / "eval.csv")
    recording = tmp_path / final_policy / "recording.rrd"
    _, (text,) = read_column(recording, "delivered/policy", "TextDocument:text", timeline=None)
    assert str(text) == f"delivered policy: {summary['final_policy']}"       # the recording says which
    delivered = sorted({e.split("/")[1] for e in read_entities(recording) if e.startswith("delivered/episode_")})
    recorded, _ = read_column(recording, "reward", timeline="episode")
    assert set(recorded) == {0, 2, 4, 6, 8, 10, 11}          # every 2nd training episode, and the last
    if final_policy == "latest":
        assert summary["final_policy"] == "latest"
        assert summary["eval_mean_return"] == float(evals[-1]["mean_return"])
        assert delivered == ["episode_0"]                                   # the last evaluation's recorded one
        _, judged = read_column(recording, "delivered/episode_0/reward", timeline="eval_step")
        _, last = read_column(recording, "evaluations/after_episode_00012/reward", timeline="eval_step")
        np.testing.assert_array_equal(judged, last)
        return
    assert delivered == [f"episode_{k}" for k in range(config.evaluation.episodes)]   # every judged episode
    returns = [read_column(recording, f"delivered/{name}/reward", timeline="eval_step")[1].sum() for name in delivered]
    assert np.mean(returns) == pytest.approx(summary["eval_mean_return"])
    best_row = max(evals, key=lambda row: (float(row["success_rate"]), float(row["mean_return"])))
    assert summary["final_policy"] == f"best (the evaluation after training episode {best_row['episode']})"
    judge = copy.deepcopy(run.controller)
    judge.load(tmp_path / final_policy / "checkpoint" / "best.npz")
    figures, _ = experiment.evaluate(config, judge, config.evaluation.episodes,
                                     experiment.seed_for(config.seed, experiment.EVAL_ENV, run.evaluations),
                                     run.hold_steps, run.problem.discount)
    assert summary["eval_mean_return"] == figures["mean_return"]
    assert summary["eval_success_rate"] == figures["success_rate"]


@pytest.mark.parametrize("seed", [0, 5])
def test_training_ends_once_a_policy_meets_the_criterion_on_more_fresh_episodes(seed, tmp_path, capsys):
    """`training.stop_when_solved: 10`: after an evaluation meets the criterion the same policy
    plays 10 more fresh episodes; training ends when they meet it too (seed 0: at its first
    such evaluation), and goes on when they do not (seed 5's evaluations meet it four times, its
    policies never on 10 more episodes). Evaluations never change training, so a run without
    the switch logs the same evaluations. The latest policy is then judged again on the next
    evaluation seed, and a resumed run trains no further."""
    quiet = {**LEARNER, "seed": seed, "recording": {"enabled": False}}
    training = {"episodes": 30, "eval_every": 1, "checkpoint_every": 4}
    whole = Run.create(config_lib.validate({**quiet, "training": training}), tmp_path / "whole", tmp_path, quiet=True)
    whole.train()
    met = [float(row["success_rate"]) >= 1.0 for row in _csv(tmp_path / "whole" / "eval.csv")]
    config = config_lib.validate({**quiet, "training": {**training, "stop_when_solved": 10}})
    run = Run.create(config, tmp_path / "stopped", tmp_path, quiet=False)
    summary = run.train()
    evals = _csv(tmp_path / "stopped" / "eval.csv")
    bar = capsys.readouterr().err.split("\r")[-1]   # the progress bar's last state
    assert evals == _csv(tmp_path / "whole" / "eval.csv")[:len(evals)]
    assert summary["episodes"] == len(evals) == len(_csv(tmp_path / "stopped" / "metrics.csv"))
    if seed == 5:
        assert sum(met) == 4 and summary["solved_at_episode"] is None and summary["episodes"] == 30
        assert summary["final_policy"] == "latest" and "30/30" in bar and "solved" not in bar
        return
    assert f"{len(evals)}/{len(evals)}" in bar and "solved: training ended" in bar   # ended full, saying why
    assert summary["solved_at_episode"] == len(evals) == met.index(True) + 1
    assert summary["final_policy"] == (f"latest (training ended after episode {len(evals)}: its evaluation and "
                                       "10 more episodes met the criterion)")
    judge = lambda episodes, *stream: experiment.evaluate(  # noqa: E731
        config, run.controller, episodes, experiment.seed_for(config.seed, experiment.EVAL_ENV, *stream),
        run.hold_steps, run.problem.discount)[0]
    assert judge(10, len(evals) - 1, experiment.CONFIRMATION)["success_rate"] == 1.0
    fresh = judge(config.evaluation.episodes, len(evals))
    assert summary["eval_mean_return"] == fresh["mean_return"]
    assert summary["eval_success_rate"] == fresh["success_rate"]
    again = Run.open(tmp_path / "stopped", quiet=True, overrides=["training.episodes=40"]).train()
    assert again["episodes"] == len(evals) and len(_csv(tmp_path / "stopped" / "eval.csv")) == len(evals)


def test_a_confirmation_margin_judges_the_confirmation_in_the_shrunk_region(tmp_path):
    """`training.confirmation_margin`: the confirmation episodes of `stop_when_solved` succeed
    only inside the region shrunk to that fraction. The energy + LQR baseline settles the Furuta
    pendulum to within 1e-7 rad of upright: its policy confirms within 0.05 of the region (5 mrad
    of pendulum angle), so training ends after episode 1, and not within 1e-9 of it, so all three
    episodes are trained. The first evaluations, on the region itself, are the same."""
    raw = {"name": "lqr_margin", "task": {"domain": "rotary_pendulum", "name": "swingup",
                                          "kwargs": {"arm_damping": 0.00027, "pendulum_damping": 0.00005}},
           "controller": {"name": "energy_lqr"}, "evaluation": {"episodes": 1},
           "video": {"enabled": False}, "recording": {"enabled": False}}
    summaries, evals = {}, {}
    for margin in (0.05, 1e-9):
        training = {"episodes": 3, "eval_every": 1, "checkpoint_every": 3, "stop_when_solved": 2,
                    "confirmation_margin": margin}
        run = Run.create(config_lib.validate({**raw, "training": training}), tmp_path / str(margin), tmp_path,
                         quiet=True)
        summaries[margin] = run.train()
        evals[margin] = _csv(tmp_path / str(margin) / "eval.csv")
    assert summaries[0.05]["solved_at_episode"] == 1 and summaries[0.05]["episodes"] == 1
    assert summaries[0.05]["final_policy"] == ("latest (training ended after episode 1: its evaluation and 2 more "
                                               "episodes inside 0.05 of the region met the criterion)")
    assert summaries[1e-9]["solved_at_episode"] is None and summaries[1e-9]["episodes"] == 3
    assert float(evals[1e-9][0]["success_rate"]) == 1.0 and evals[0.05] == evals[1e-9][:1]


@pytest.mark.parametrize("signal_number", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_training_at_the_episode_boundary_with_a_checkpoint_there(signal_number, tmp_path,
                                                                                  monkeypatch, capsys):
    """Ctrl-C (or `timeout`'s SIGTERM) during training episode 6: `rlbench train` finishes that
    episode, checkpoints after it (not at the scheduled 4), exits 130, and the resumed run equals
    an uninterrupted one."""
    whole = Run.create(config_lib.validate(LEARNER), tmp_path / "whole", tmp_path, quiet=True)
    whole.train()
    started, original = [], experiment.run_episode
    # the handlers this process started with (SIG_IGN for SIGINT when launched in the background)
    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}

    def signalled(*args, **kwargs):
        if kwargs["explore"]:
            started.append(1)
            if len(started) == 7:
                os.kill(os.getpid(), signal_number)
        return original(*args, **kwargs)

    monkeypatch.setattr(experiment, "run_episode", signalled)
    config = _write(tmp_path, LEARNER)
    assert main(["train", str(config), "--out", str(tmp_path / "stopped"), "--quiet"]) == 130
    monkeypatch.undo()
    assert "interrupted after training episode 7" in capsys.readouterr().err
    assert json.loads((tmp_path / "stopped" / "summary.json").read_text())["status"] == "interrupted"
    assert Run.open(tmp_path / "stopped", quiet=True).episode == 7
    assert {number: signal.getsignal(number) for number in handlers} == handlers   # restored after the run
    assert main(["train", "--resume", str(tmp_path / "stopped"), "--quiet"]) == 0
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(_csv(tmp_path / "stopped" / "metrics.csv")) == strip(_csv(tmp_path / "whole" / "metrics.csv"))


def test_the_best_evaluation_is_the_criterion_s_metric_first_then_the_return(tmp_path):
    run = Run.create(config_lib.validate(LEARNER), tmp_path / "run", tmp_path, quiet=True)
    sequence = iter([(1.0, -10.0), (0.0, -1.0), (1.0, -5.0), (1.0, -7.0)])

    class NoArtifacts:
        def log_evaluation(self, *args):
            pass

    def evaluate(episodes, seed):
        success, mean_return = next(sequence)
        return {"mean_return": mean_return, "std_return": 0.0, "mean_discounted_return": mean_return,
                "success_rate": success}, [SimpleNamespace(trajectory=None)]
    run.evaluate = evaluate
    for episode in range(4):
        run.episode = episode
        run._evaluate(NoArtifacts())
    assert (run.best_episode, run.best_metric, run.best_return) == (2, 1.0, -5.0)


def test_existing_run_directory_is_not_overwritten(tmp_path):
    config = _write(tmp_path, {**LEARNER, "training": {"episodes": 1}})
    assert main(["train", str(config), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    assert main(["train", str(config), "--out", str(tmp_path / "r"), "--quiet"]) == 2


def test_diverging_simulation_is_reported_not_written_as_nan(tmp_path, monkeypatch):
    raw = config_lib.apply_overrides(yaml.safe_load(Path("experiments/dcsc_pendulum_swingup_energy_lqr.yaml").read_text()),
                                     ["video.enabled=false", "evaluation.episodes=1"])
    run = Run.create(config_lib.validate(raw), tmp_path / "run", tmp_path, quiet=True)

    stable_env = evaluation.make_env   # the evaluation's environment diverges

    def unstable_env(config, seed, evaluation=False):
        env = stable_env(config, seed, evaluation)
        env.physics.model.opt.timestep = 1e3   # a physics step no integrator survives
        return env

    monkeypatch.setattr(evaluation, "make_env", unstable_env)
    with pytest.raises(SimulationDiverged, match="diverged"):
        run.train()
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["success"] is False and "error" in summary
    assert "nan" not in (tmp_path / "run" / "summary.json").read_text().lower()


def test_evaluation_task_kwargs_change_the_judged_task_only(tmp_path):
    raw = {**LEARNER, "name": "slippery_evaluation", "training": {"episodes": 2, "eval_every": 2},
           "evaluation": {"episodes": 2, "task_kwargs": {"slip": 0.3}}, "recording": {"enabled": False}}
    run = Run.create(config_lib.validate(raw), tmp_path / "run", tmp_path, quiet=True)
    stays = lambda env: env.mdp.P[2, 0, 2]  # noqa: E731 - the probability that "left" at cell 2 slips
    assert stays(run.env) == 0.0 and stays(experiment.make_env(run.config, 0, evaluation=True)) == 0.3


def test_evaluation_task_kwargs_that_change_the_interface_are_refused(tmp_path):
    raw = {"name": "lqr_other_limit", "task": {"domain": "rotary_pendulum", "name": "balance"},
           "controller": {"name": "lqr"}, "evaluation": {"task_kwargs": {"voltage_limit": 5.0}},
           "training": {"episodes": 1}, "video": {"enabled": False}, "recording": {"enabled": False}}
    with pytest.raises(config_lib.ConfigError, match="evaluation.task_kwargs.*action_spec"):
        Run.create(config_lib.validate(raw), tmp_path / "run", tmp_path, quiet=True)
    assert not (tmp_path / "run").exists()


def test_evaluations_do_not_change_what_the_learner_learns(tmp_path):
    """Per-trial exploration decay and greedy tie-breaks must not see evaluation episodes."""
    base = {**LEARNER, "name": "gridworld_decay", "task": {"domain": "gridworld", "name": "default"},
            "controller": {"name": "q_learning", "params": {"alpha": 0.5, "exploration": {
                "kind": "epsilon_greedy", "epsilon": {"start": 0.9, "decay": 0.95, "per": "trial"}}}},
            "recording": {"enabled": False}}
    rows = []
    for eval_every in (1, 12):
        raw = {**base, "training": {"episodes": 12, "eval_every": eval_every, "checkpoint_every": 12}}
        run = Run.create(config_lib.validate(raw), tmp_path / f"every{eval_every}", tmp_path, quiet=True)
        run.train()
        rows.append([(r["episode"], r["return"], r["length"]) for r in _csv(run.run_dir / "metrics.csv")])
    assert rows[0] == rows[1]


@pytest.mark.parametrize("final_policy", ["latest", "best"])
def test_evaluate_judges_the_delivered_checkpoint_unless_told_another(final_policy, tmp_path, capsys):
    raw = {**LEARNER, "recording": {"enabled": False},
           "training": {**LEARNER["training"], "final_policy": final_policy}}
    Run.create(config_lib.validate(raw), tmp_path / "run", tmp_path, quiet=True).train()
    said = {}
    for checkpoint in (None, "latest", "best"):
        assert main(["evaluate", str(tmp_path / "run"), "--episodes", "4",
                     *(["--checkpoint", checkpoint] if checkpoint else [])]) == 0
        said[checkpoint] = json.loads(capsys.readouterr().out)
    assert said[None] == said[final_policy] and said[None]["checkpoint"] == final_policy


def test_evaluating_a_run_keeps_every_row_it_has_logged(tmp_path, monkeypatch):
    raw = {**LEARNER, "training": {"episodes": 12, "eval_every": 2, "checkpoint_every": 4}}
    run = Run.create(config_lib.validate(raw), tmp_path / "run", tmp_path, quiet=True)
    kill_during_episode(6, run, monkeypatch)  # still "training": rows 0-5 logged, checkpoint at 4
    before = (tmp_path / "run" / "metrics.csv").read_text()
    assert main(["evaluate", str(tmp_path / "run"), "--episodes", "2"]) == 0
    assert len(before.splitlines()) == 1 + 6
    assert (tmp_path / "run" / "metrics.csv").read_text() == before
