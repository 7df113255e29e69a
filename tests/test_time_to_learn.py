"""`first_met`, which reads time to criterion from a run directory (rlbench/bench/time_to_learn.py),
and Stable-Baselines3 on the DC pendulum swing-up with the ER experiment's criterion
(rlbench/bench/sb3_mujoco.py; skipped when the extra is absent)."""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from rlbench.bench import time_to_learn
from rlbench.bench.time_to_learn import first_met

EPISODE_STEPS = 600   # the swing-up's 3 s at Ts 5 ms


def write_run(path, evals, metrics, summary=None):
    path.mkdir()
    (path / "eval.csv").write_text("episode,env_steps,success_rate\n" + "".join(
        f"{episode},{steps},{rate}\n" for episode, steps, rate in evals))
    (path / "metrics.csv").write_text("episode,env_steps,wall_s\n" + "".join(
        f"{episode},{steps},{wall}\n" for episode, steps, wall in metrics))
    if summary is not None:
        (path / "summary.json").write_text(json.dumps(summary))


def test_an_online_run_reports_the_steps_and_wall_seconds_of_its_first_evaluation_at_the_criterion(tmp_path):
    write_run(tmp_path / "run", evals=[(1, 100, 0.5), (2, 250, 1.0), (3, 400, 1.0)],
              metrics=[(0, 100, 0.7), (1, 250, 1.9), (2, 400, 3.1)])
    assert first_met(tmp_path / "run", "success_rate", 1.0) == (250, 1.9)
    assert first_met(tmp_path / "run", "success_rate", 0.5) == (100, 0.7)


def test_a_run_that_never_meets_the_criterion_gives_none(tmp_path):
    write_run(tmp_path / "run", evals=[(1, 100, 0.2), (2, 250, 0.6)], metrics=[(0, 100, 0.7), (1, 250, 1.9)])
    assert first_met(tmp_path / "run", "success_rate", 0.8) is None


def test_an_offline_run_counts_the_model_transitions_it_drew_and_its_whole_wall_time(tmp_path):
    write_run(tmp_path / "fuzzy", evals=[(0, 0, 1.0)], metrics=[],
              summary={"prepare": {"transitions": 4200, "iterations": 464}, "wall_s": 1.25})
    assert first_met(tmp_path / "fuzzy", "success_rate", 1.0) == (4200, 1.25)
    write_run(tmp_path / "fitted", evals=[(0, 0, 1.0)], metrics=[], summary={"prepare": {"samples": 1395}, "wall_s": 0.5})
    assert first_met(tmp_path / "fitted", "success_rate", 1.0) == (1395, 0.5)


def sb3_mujoco():
    pytest.importorskip("stable_baselines3", reason="stable-baselines3 (extra `bench`) is not installed")
    from rlbench.bench import sb3_mujoco
    return sb3_mujoco


def test_sb3_dqn_acts_with_the_er_experiments_five_voltages():
    study = sb3_mujoco()
    import gymnasium
    from rlbench.run import config as config_lib
    from rlbench import gym as rlbench_gym

    actions = study.experiment_actions(config_lib.load(study.EXPERIMENT))
    np.testing.assert_allclose(actions.values.ravel(), [-3.0, -0.72075922, 0.0, 0.72075922, 3.0], atol=1e-8)
    env = study.DiscreteActions(gymnasium.make(rlbench_gym.env_id("dcsc_pendulum", "swingup")), actions)
    assert env.action_space.n == 5
    assert env.action(4)[0] == 3.0 and env.action(1)[0] == pytest.approx(-0.72075922)


@pytest.mark.parametrize("setting, budget, extra", [
    ("SB3 SAC defaults", EPISODE_STEPS, {"learning_starts": 500}),  # 100 updates: seconds
    ("SB3 DQN defaults", 2 * EPISODE_STEPS, None),
    ("SB3 PPO tuned", 2 * EPISODE_STEPS, {"n_steps": 640, "batch_size": 64})])  # past the budget: not judged
def test_a_short_sb3_run_on_the_swingup_gives_none_or_whole_episodes_within_its_budget(setting, budget, extra):
    result = sb3_mujoco().sb3_time_to_learn(setting, 0, budget, extra=extra)
    assert result is None or (result[0] % EPISODE_STEPS == 0 and 0 < result[0] <= budget and result[1] > 0)


def test_sb3_is_judged_after_every_episode_by_the_experiments_criterion():
    study = sb3_mujoco()
    setting = "SB3 DQN defaults"
    by_return = "success.metric=mean_return"    # the experiment's own criterion is its success region
    # every return meets a threshold of -1e9: the check after the first episode stops the run
    steps, wall = study.sb3_time_to_learn(setting, 0, 2 * EPISODE_STEPS, overrides=(by_return, "success.threshold=-1e9"))
    assert steps == EPISODE_STEPS and wall > 0
    # every reward is a cost (<= 0): no policy reaches a return of 1, the run is censored
    returns = []
    assert study.sb3_time_to_learn(setting, 0, 2 * EPISODE_STEPS, overrides=(by_return, "success.threshold=1"), metrics=returns) is None
    assert len(returns) == 2 and all(r < 0 for r in returns)   # one check per finished episode
    returns = []
    assert study.sb3_time_to_learn(setting, 0, 2 * EPISODE_STEPS, overrides=(by_return, "success.threshold=1"), metrics=returns,
                             check_every=2) is None
    assert len(returns) == 1   # one check per two episodes


def test_experiments_sweep_runs_each_seed_once_and_resumes_from_its_files(tmp_path, monkeypatch):
    from rlbench.bench import experiment_seeds as sweep
    paths = ["experiments/cleaning_robot_q_learning.yaml", "experiments/cleaning_robot_q_iteration.yaml"]
    rows = sweep.sweep(paths, 2, tmp_path, jobs=2, quiet=True)
    assert [(r["path"], r["seed"]) for r in rows] == [(p, s) for p in paths for s in (0, 1)]
    online, offline = rows[0], rows[2]
    assert online["mode"] == "online, evaluated every 50 episodes" and online["result"] is not None
    # its checks up to the first that met the criterion, the last one at the result's env steps
    assert online["checks"][-1] >= 1.0 > max(online["checks"][:-1], default=0.0)
    assert online["check_steps"][-1] == online["result"][0] and "checks" not in offline
    # the training wall at each check grows, and the last one is the result's (the checks not counted)
    walls = online["check_walls"]
    assert len(walls) == len(online["checks"]) and walls == sorted(walls) and walls[-1] == online["result"][1]
    assert offline["mode"].startswith("offline") and offline["result"][0] == 0  # a planner: no env steps
    # the online result is the one-env time to learn at the experiment's evaluation period
    assert tuple(online["result"])[0] == time_to_learn.experiment_time_to_learn(paths[0], 0, eval_every=50)[0]
    summaries = sweep.table(rows)
    assert summaries[paths[0]]["runs"] == 2 and summaries[paths[0]]["met"] == 2
    assert "| cleaning_robot_q_learning | online, evaluated every 50 episodes (of 500 episodes) |" in sweep.format_table(summaries)
    # a second call reuses every file: nothing is run again
    monkeypatch.setattr(sweep, "run_one", lambda *args: pytest.fail("ran again"))
    assert sweep.sweep(paths, 2, tmp_path, quiet=True) == rows


def test_experiments_sweep_refuses_an_invalid_yaml_before_any_run(tmp_path):
    from rlbench.bench import experiment_seeds as sweep
    bad = tmp_path / "bad.yaml"
    raw = yaml.safe_load(Path("experiments/cleaning_robot_q_learning.yaml").read_text())
    bad.write_text(yaml.safe_dump({**raw, "training": {**raw["training"], "episodes": -3}}))
    with pytest.raises(Exception, match="episodes"):
        sweep.sweep(["experiments/cleaning_robot_q_learning.yaml", str(bad)], 1, tmp_path / "out", quiet=True)
    assert not (tmp_path / "out").exists()


def test_time_to_learn_at_an_evaluation_period_is_met_at_one_of_its_evaluations():
    path = "experiments/cleaning_robot_q_learning.yaml"
    every = time_to_learn.experiment_time_to_learn(path, 0, eval_every=1)
    coarse = time_to_learn.experiment_time_to_learn(path, 0, eval_every=7)
    assert every is not None and coarse is not None and coarse[0] >= every[0]


def test_time_to_learn_finds_the_runners_first_evaluation_meeting_the_criterion(tmp_path):
    """`experiment_time_to_learn` (no run directory, stops at the first success) must find the
    env steps at which the runner's own run (`runner_experiment`, its eval.csv) first meets the
    criterion, at the same evaluation period: same seeds, same episodes, same evaluations."""
    path = "experiments/dcsc_pendulum_swingup_er_q_learning.yaml"
    overrides = ("training.episodes=16", "success.metric=mean_return",
                 "success.threshold=-22000")   # met at the 3rd evaluation (7,200 steps)
    runner = time_to_learn.runner_experiment(path, 0, tmp_path, eval_every=4, overrides=overrides)
    direct = time_to_learn.experiment_time_to_learn(path, 0, eval_every=4, overrides=overrides)
    assert runner is not None and direct is not None
    assert direct[0] == runner[0] > 4 * 600   # after the first evaluation (4 episodes of 600 steps)


def test_experiments_sweep_reruns_an_interrupted_offline_run_and_counts_a_divergence_as_not_met(tmp_path, monkeypatch):
    from rlbench.run.episode import SimulationDiverged
    from rlbench.bench import experiment_seeds as sweep
    offline = "experiments/cleaning_robot_q_iteration.yaml"
    stale = tmp_path / "runs" / "cleaning_robot_q_iteration_seed0" / "cleaning_robot_q_iteration_seed0"
    stale.mkdir(parents=True)
    (stale / "config.yaml").write_text("left by an interrupted call\n")   # its result was never saved
    assert sweep.run_one(offline, 0, tmp_path)["result"] == [0, pytest.approx(0.0, abs=5.0)]

    def diverges(*args, **kwargs):
        raise SimulationDiverged("qpos is not finite")
    monkeypatch.setattr(time_to_learn, "experiment_time_to_learn", diverges)
    row = sweep.run_one("experiments/cleaning_robot_q_learning.yaml", 0, tmp_path)
    assert row["result"] is None and row["error"] == "SimulationDiverged: qpos is not finite"
    assert json.loads(sweep.result_path(tmp_path, "experiments/cleaning_robot_q_learning.yaml", 0).read_text()) == row


SPRING_ARM = "experiments/spring_arm_move_er_q_learning.yaml"   # 60-step episodes (3 s at Ts 50 ms), never terminates


def test_sb3_settings_apply_to_the_experiments_actions():
    study = sb3_mujoco()
    from rlbench.run import config as config_lib
    spring, cascade, grid = (config_lib.load(path) for path in (
        SPRING_ARM, "experiments/rotary_pendulum_track_actor_critic_cascade.yaml", "experiments/gridworld_q_learning.yaml"))
    assert study.applies("SB3 DQN defaults", spring) and study.applies("SB3 PPO defaults", spring)
    # the cascade's inner actor is continuous: no discrete actions for DQN
    assert not study.applies("SB3 DQN tuned", cascade) and study.applies("SB3 SAC defaults", cascade)
    # an MDP's observation is a state index: not a vector for SB3's MLPs (section 3's DQN rows are separate)
    assert not any(study.applies(setting, grid) for setting in study.SETTINGS)
    with pytest.raises(ValueError, match="does not apply"):
        study.sb3_time_to_learn("SB3 PPO defaults", 0, None, "experiments/gridworld_q_learning.yaml", budget_episodes=1)


def test_sb3_with_an_episode_budget_is_judged_at_its_period_and_after_its_last_episode():
    study = sb3_mujoco()
    checks = []
    assert study.sb3_time_to_learn("SB3 DQN defaults", 0, None, SPRING_ARM, overrides=("success.threshold=2",),
                                   metrics=checks, check_every=2, budget_episodes=5) is None
    assert len(checks) == 3   # after episodes 2, 4 and the budget's last, 5; then it stops
    # a criterion every policy meets: met at the first check, after 2 whole episodes
    steps, wall = study.sb3_time_to_learn("SB3 PPO tuned", 0, None, SPRING_ARM, overrides=("success.threshold=0",),
                                          check_every=2, budget_episodes=5)
    assert steps == 2 * 60 and wall > 0


def test_a_model_that_meets_the_criterion_is_saved_and_replays_as_it_was_judged(tmp_path):
    study = sb3_mujoco()
    for setting in ("SB3 PPO defaults", "SB3 DQN defaults"):   # DQN acts through the experiment's 3 torques
        saved, returns = tmp_path / f"{setting}.zip", []
        # judged by mean return, met at the first check (after 2 episodes)
        assert study.sb3_time_to_learn(setting, 3, None, SPRING_ARM, overrides=("success.metric=mean_return",
                                       "success.threshold=-1e9"), metrics=returns, check_every=2,
                                       budget_episodes=4, save_to=saved) is not None
        replayed = study.replay(setting, SPRING_ARM, saved, seed=3)   # the same evaluation seed as that check
        assert replayed["evaluation"]["mean_return"] == returns[0]
        assert np.mean([e["return"] for e in replayed["episodes"]]) == pytest.approx(returns[0])
    not_met = tmp_path / "not_met.zip"
    assert study.sb3_time_to_learn("SB3 PPO defaults", 0, None, SPRING_ARM, overrides=("success.threshold=2",),
                                   check_every=2, budget_episodes=2, save_to=not_met) is None
    assert not not_met.exists()
    video = tmp_path / "ppo.mp4"
    assert study.main(["ppo", SPRING_ARM, str(tmp_path / "SB3 PPO defaults.zip"), "--seed", "3",
                       "--video", str(video)]) == 0
    assert video.stat().st_size > 1000


def test_experiments_sweep_times_sb3_next_to_the_experiment_and_resumes(tmp_path, monkeypatch):
    sb3_mujoco()
    from rlbench.bench import experiment_seeds as sweep
    from rlbench.run import config as config_lib
    short = tmp_path / "spring_arm_short.yaml"   # 4 episodes, evaluated every 2
    short.write_text(Path(SPRING_ARM).read_text().replace("episodes: 200", "episodes: 4").replace("eval_every: 20", "eval_every: 2"))
    assert config_lib.load(str(short)).training.episodes == 4
    with pytest.raises(config_lib.ConfigError, match="allowed: .*'ppo'"):
        sweep.sweep([str(short)], 1, tmp_path / "out", quiet=True, sb3=["td3"])
    # DQN applies (the experiment's 3 torques); an offline experiment gets no SB3 rows
    offline = "experiments/spring_arm_move_lqr.yaml"
    assert sweep.learners(str(short), ["dqn", "ppo"]) == ["experiment", "SB3 DQN defaults", "SB3 PPO defaults"]
    assert sweep.learners(offline, ["dqn", "ppo"]) == ["experiment"]
    rows = sweep.sweep([str(short)], 1, tmp_path / "out", quiet=True, sb3=["dqn"])
    assert [r["learner"] for r in rows] == ["experiment", "SB3 DQN defaults"]
    assert len(rows[1]["checks"]) == 2 and rows[1]["check_steps"] == [2 * 60, 4 * 60]
    assert (tmp_path / "out" / "spring_arm_short_sb3-dqn_seed0.json").is_file()
    # the model is saved beside its result only when it met the criterion
    assert (tmp_path / "out" / "spring_arm_short_sb3-dqn_seed0.zip").is_file() == (rows[1]["result"] is not None)
    summaries = sweep.table(rows)
    assert set(summaries) == {str(short), f"{short} · SB3 DQN defaults"}
    assert "| spring_arm_short · SB3 DQN defaults | online, evaluated every 2 episodes (of 4 episodes) |" in \
        sweep.format_table(summaries)
    monkeypatch.setattr(sweep, "run_one", lambda *args: pytest.fail("ran again"))
    assert sweep.sweep([str(short)], 1, tmp_path / "out", quiet=True, sb3=["dqn"]) == rows


def test_a_capped_sb3_budget_is_its_own_result_and_bounds_the_runs_not_met(tmp_path):
    sb3_mujoco()
    from rlbench.bench import experiment_seeds as sweep
    short = tmp_path / "spring_arm_short.yaml"   # 4 episodes, evaluated every 2
    short.write_text(Path(SPRING_ARM).read_text().replace("episodes: 200", "episodes: 4").replace("eval_every: 20", "eval_every: 2"))
    never = tmp_path / "never.yaml"   # a criterion no policy meets: every run is censored
    never.write_text(short.read_text().replace("threshold: 1.0", "threshold: 2.0"))
    rows = sweep.sweep([str(never)], 1, tmp_path / "out", quiet=True, sb3=["dqn"], sb3_steps=100)  # 2 episodes of 60 steps
    experiment, dqn = rows
    assert experiment["budget_episodes"] == 4 and len(experiment["checks"]) == 2   # the experiment keeps its own budget
    assert dqn["budget_episodes"] == 2 and dqn["check_steps"] == [2 * 60] and dqn["result"] is None
    assert len(dqn["check_walls"]) == 1 and 0 < dqn["check_walls"][0] < dqn["total_wall_s"]
    assert (tmp_path / "out" / "never_sb3-dqn_of2_seed0.json").is_file()
    summaries = sweep.table(rows)
    # not met: its first success, if any, lies beyond the steps it used
    assert summaries[f"{never} · SB3 DQN defaults"]["steps_median_all_runs_and_worst"] == ("> 120", "> 120")
    spent = sweep._seconds(dqn["check_walls"][0])   # and beyond the training wall it spent
    assert summaries[f"{never} · SB3 DQN defaults"]["wall_median_all_runs_and_worst"] == (f"> {spent}", f"> {spent}")
    assert "| never · SB3 DQN defaults | online, evaluated every 2 episodes (of 2 episodes) |" in sweep.format_table(summaries)
    # a cap at or above the experiment's budget is no cap: the uncapped result's file
    assert sweep.sweep([str(never)], 1, tmp_path / "out", quiet=True, sb3=["dqn"], sb3_steps=240)[1]["budget_episodes"] == 4
    assert (tmp_path / "out" / "never_sb3-dqn_seed0.json").is_file()
    with pytest.raises(SystemExit) as exit_info:
        sweep.main([str(never), "--sb3", "dqn", "--sb3-steps", "0", "--results", str(tmp_path / "bad")])
    assert exit_info.value.code == 2 and not (tmp_path / "bad").exists()


def test_the_median_and_worst_run_over_all_runs_count_the_runs_not_met_as_beyond_their_steps():
    from rlbench.bench.experiment_seeds import median_and_worst
    met = lambda steps: (steps, False)
    beyond = lambda steps: (steps, True)
    assert median_and_worst([met(300), met(100), met(200)]) == ("200", "300")
    assert median_and_worst([met(300), beyond(100), beyond(200)]) == ("> 200", ">= 300")
    assert median_and_worst([met(100), met(200), beyond(65_000)]) == ("200", "> 65,000")
    assert median_and_worst([beyond(50), met(200), met(300)]) == (">= 200", ">= 300")
    assert median_and_worst([met(100), None]) == ("-", "-")   # an offline run not met gives no bound


def test_the_sb3_option_names_settings_and_a_bare_one_means_the_defaults(capsys):
    from rlbench.cli import _parser, main
    from rlbench.bench import sb3_settings
    parse = lambda *argv: sb3_settings.chosen(_parser().parse_args(["bench", *argv]).sb3)
    assert parse() == ()
    assert parse("--sb3") == ("dqn", "ppo") == sb3_settings.DEFAULTS
    assert parse("--sb3", "sac", "ppo-tuned") == ("sac", "ppo-tuned")
    assert [sb3_settings.SETTINGS[sb3_settings.SLUGS[name]][0] for name in sb3_settings.DEFAULTS] == ["DQN", "PPO"]
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "--experiments", "all", "--sb3", "td3"])
    assert exit_.value.code == 2 and "invalid choice: 'td3'" in capsys.readouterr().err
