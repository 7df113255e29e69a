"""One stop mechanism: SIGINT or SIGTERM stops a run within one prepare chunk or one episode,
wherever it is (prepare, training, evaluation, the final phase); a second signal stops it at
once; a sweep on a process pool stops its workers cleanly, leaving no process behind."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

import controllers
from rlbench.run import evaluation, experiment
from rlbench.cli import main

CLEANING = {"name": "cleaning", "seed": 0, "task": {"domain": "cleaning_robot", "name": "default"},
            "controller": {"name": "q_learning", "params": {"alpha": 0.5}},
            "training": {"episodes": 20, "eval_every": 5, "checkpoint_every": 5},
            "evaluation": {"episodes": 5}, "recording": {"enabled": True, "every": 1}, "video": {"enabled": False}}
PLANNER = {**CLEANING, "controller": {"name": "q_iteration", "params": {}}, "training": {"episodes": 0}}


def _config(tmp_path, raw):
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def _summary(run_dir):
    return json.loads((run_dir / "summary.json").read_text())


def _verify_recordings(run_dir):
    """Every recording of the run is a whole file (`rerun rrd verify`)."""
    recordings = sorted(run_dir.glob("*.rrd"))
    assert recordings
    for path in recordings:
        result = subprocess.run([str(Path(sys.executable).with_name("rerun")), "rrd", "verify", str(path)],
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 0, result.stderr


def _episodes_signalling(monkeypatch, explore, at, signals=(signal.SIGINT,)):
    """run_episode, sending `signals` to this process as episode number `at` (of the training
    episodes when `explore`, else of the evaluation ones) starts; returns the count of those run."""
    counted, original = [], experiment.run_episode

    def signalling(*args, **kwargs):
        if kwargs["explore"] == explore:
            counted.append(1)
            if len(counted) == at:
                for number in signals:
                    os.kill(os.getpid(), number)
        return original(*args, **kwargs)

    monkeypatch.setattr(experiment, "run_episode", signalling)    # training episodes
    monkeypatch.setattr(evaluation, "run_episode", signalling)    # evaluation episodes
    return counted


def test_a_signal_during_prepare_stops_within_one_chunk(tmp_path, monkeypatch, capsys):
    chunks = []

    def slow_prepare(self, progress=None):
        for chunk in range(100):
            progress(chunk, 100)
            chunks.append(chunk)
            if chunk == 3:
                os.kill(os.getpid(), signal.SIGTERM)
        return {}

    monkeypatch.setattr(controllers.REGISTRY["q_iteration"], "prepare", slow_prepare)
    run_dir = tmp_path / "run"
    assert main(["train", _config(tmp_path, PLANNER), "--out", str(run_dir), "--quiet"]) == 130
    assert chunks == [0, 1, 2, 3], "the chunk under way ends, the next does not start"
    assert _summary(run_dir)["status"] == "interrupted"
    assert not (run_dir / "checkpoint" / "latest.npz").exists(), "an unfinished prepare is not checkpointed"


def test_a_signal_during_an_evaluation_stops_after_that_episode(tmp_path, monkeypatch):
    evaluated = _episodes_signalling(monkeypatch, explore=False, at=2)
    run_dir = tmp_path / "run"
    assert main(["train", _config(tmp_path, CLEANING), "--out", str(run_dir), "--quiet"]) == 130
    assert len(evaluated) == 2, "of the first evaluation's 5 episodes"
    summary = _summary(run_dir)
    assert summary["status"] == "interrupted" and summary["episodes"] == 5
    _verify_recordings(run_dir)
    monkeypatch.undo()
    assert main(["train", "--resume", str(run_dir), "--quiet"]) == 0
    assert _summary(run_dir)["episodes"] == 20
    _verify_recordings(run_dir)


def test_a_signal_in_the_final_phase_of_a_run_without_training_stops_it(tmp_path, monkeypatch):
    evaluated = _episodes_signalling(monkeypatch, explore=False, at=1)
    run_dir = tmp_path / "run"
    assert main(["train", _config(tmp_path, PLANNER), "--out", str(run_dir), "--quiet"]) == 130
    assert len(evaluated) == 1 and _summary(run_dir)["status"] == "interrupted"


def test_a_second_signal_stops_at_once(tmp_path, monkeypatch, capsys):
    trained = _episodes_signalling(monkeypatch, explore=True, at=3, signals=(signal.SIGINT, signal.SIGINT))
    run_dir = tmp_path / "run"
    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
    assert main(["train", _config(tmp_path, CLEANING), "--out", str(run_dir), "--quiet"]) == 130
    assert len(trained) == 3, "the episode under way is abandoned"
    assert "interrupted; the last checkpoint is kept" in capsys.readouterr().err
    assert {number: signal.getsignal(number) for number in handlers} == handlers, "restored after the run"
    _verify_recordings(run_dir)


def _children(pid):
    children = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            children.append(int(stat.parent.name))
    return children


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture
def long_sweep(tmp_path):
    """Starts `rlbench sweep` of 6 long runs on 2 workers in its own process group; returns
    (process, sweep directory, worker pids) once `training` of its runs train."""
    started = []

    def start(training, backend="local"):
        raw = {**CLEANING, "training": {"episodes": 10 ** 6, "eval_every": 10 ** 6, "checkpoint_every": 10 ** 6},
               "recording": {"enabled": False}}
        out = tmp_path / "sweep"
        process = subprocess.Popen([sys.executable, "-m", "rlbench.cli", "sweep", _config(tmp_path, raw),
                                    "--seeds", "0-5", "--workers", "2", "--out", str(out), "--backend", backend],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        deadline = time.monotonic() + 120
        while len(list(out.glob("runs/base/seed*/metrics.csv"))) < training and time.monotonic() < deadline:
            time.sleep(0.1)
        workers = [pid for pid in _children(process.pid) if _alive(pid)]
        started.append((process, workers))
        return process, out, workers

    yield start
    for process, workers in started:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        for pid in workers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


LOOPBACK = {"0100007F", "00000000000000000000000001000000", "0000000000000000FFFF00000100007F"}  # as /proc/net/tcp*


def _listening():
    """(address, port) of this machine's listening TCP sockets, addresses as hex in /proc/net/tcp*."""
    sockets = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A":
                address, port = local.split(":")
                sockets.add((address, port))
    return sockets


def _gone(pids, within):
    deadline = time.monotonic() + within
    while any(_alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return not any(_alive(pid) for pid in pids)


def test_ctrl_c_stops_a_sweep_s_pool_cleanly(long_sweep):
    process, out, workers = long_sweep(training=2)
    assert len(workers) >= 2
    os.killpg(process.pid, signal.SIGINT)      # what a terminal's Ctrl-C does: the whole group
    stdout, _ = process.communicate(timeout=30)
    assert process.returncode == 130
    assert "interrupted; run the same command again to resume" in stdout
    assert _gone(workers, within=5)
    statuses = sorted(json.loads(p.read_text())["status"] for p in out.glob("runs/base/seed*/summary.json"))
    assert statuses == ["interrupted", "interrupted"], "the two running jobs stopped, no other started"


def test_a_second_signal_stops_a_sweep_at_once(long_sweep):
    process, _, workers = long_sweep(training=1)
    os.kill(process.pid, signal.SIGTERM)
    os.kill(process.pid, signal.SIGTERM)
    process.communicate(timeout=30)
    assert process.returncode == 130
    assert _gone(workers, within=5)


def test_ctrl_c_stops_a_sweep_on_ray_and_its_runs_resume(long_sweep):
    """A local Ray instance started by the sweep, every server on 127.0.0.1: the stop cancels the
    running tasks, starts no other, and the sweep exits 130 with no Ray process left."""
    pytest.importorskip("ray")
    before = _listening()
    process, out, children = long_sweep(training=2, backend="ray")
    opened = _listening() - before
    assert opened and all(address in LOOPBACK for address, _ in opened), opened
    os.kill(process.pid, signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr[-2000:]
    assert "interrupted; run the same command again to resume" in stdout
    assert _gone(children, within=20), "no Ray process outlives the sweep"
    assert not list(out.glob("runs/base/seed*/failure.json")), "a cancelled run is interrupted, not failed"
    assert len(list(out.glob("runs/base/seed*/metrics.csv"))) == 2, "no further run started"


def test_the_workers_of_a_killed_sweep_stop(long_sweep):
    """The sweep process killed outright: each worker stops its run at an episode boundary and
    exits, instead of taking the next queued job or waiting on the pool's queue for ever."""
    process, out, workers = long_sweep(training=2)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert _gone(workers, within=10), "no orphaned worker"
    statuses = sorted(json.loads(p.read_text())["status"] for p in out.glob("runs/base/seed*/summary.json"))
    assert statuses == ["interrupted", "interrupted"], "the two running jobs stopped in order, no other started"
