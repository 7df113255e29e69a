"""Every bad input is exit 2 and one line naming the key or path and what is allowed, and
nothing is written: no run directory, no file changed in the directories the command was given."""
import shutil
import subprocess
import sys

import pytest
import yaml

from rlbench.cli import main

GOOD = {"name": "cleaning", "seed": 0, "task": {"domain": "cleaning_robot", "name": "default"},
        "controller": {"name": "q_learning", "params": {"alpha": 0.5}},
        "training": {"episodes": 2, "eval_every": 2, "checkpoint_every": 2},
        "evaluation": {"episodes": 1}, "recording": {"enabled": False}, "video": {"enabled": False}}
BOMB = "\n".join(["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
                 + [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)])
FILES = {   # name -> contents of files the cases below refer to
    "good.yaml": yaml.safe_dump(GOOD),
    "duplicate.yaml": yaml.safe_dump(GOOD) + "training: {episodes: 500}\n",
    "bomb.yaml": BOMB + "\n" + yaml.safe_dump(GOOD),
    "latin1.yaml": yaml.safe_dump({**GOOD, "description": "caf\u00e9"}, allow_unicode=True).encode("latin-1"),
    "syntax.yaml": "name: [unclosed\n",
    "list.yaml": "- name: cleaning\n",
    "huge.yaml": yaml.safe_dump(GOOD) + "description: " + "x" * (1 << 20) + "\n",
    "file.txt": "a file, not a directory\n",
    "sweep_escape.yaml": yaml.safe_dump({"sweep": {"name": "../../escape", "experiment": "good.yaml", "seeds": 0}}),
}


def S(setting):   # noqa: N802  a `train good.yaml --set setting` case
    return ["train", "good.yaml", "--quiet", "--set", setting]


CASES = [   # (argv, what the one line must say)
    (S("controller.params.alpha=.nan"), "controller.params.alpha.float: Input should be a finite number (got nan)"),
    (S("controller.params.alpha=.inf"), "controller.params.alpha.float: Input should be a finite number (got inf)"),
    (S("success.threshold=.nan"), "success.threshold: Input should be a finite number"),
    (S("success.hold_seconds=.inf"), "success.hold_seconds: Input should be a finite number"),
    (S("success.hold_seconds=-1"), "success.hold_seconds: Input should be greater than or equal to 0"),
    (S("task.kwargs.time_limit=-1"), "task.kwargs.time_limit: -1; allowed: a finite number of seconds > 0"),
    (S("task.kwargs.time_limit=0"), "task.kwargs.time_limit: 0; allowed: a finite number of seconds > 0"),
    (S("task.kwargs.time_limit=.inf"), "task.kwargs.time_limit: inf is not a finite number"),
    (S("task.kwargs.time_limit=soon"), "task.kwargs.time_limit: 'soon'; allowed: a finite number"),
    (S("task.kwargs.time_limit=true"), "task.kwargs.time_limit: True; allowed: a finite number"),
    (S("training.episodes=true"), "training.episodes: Input should be a valid integer (got True)"),
    (S("training.episodes=1.5"), "training.episodes: Input should be a valid integer"),
    (S("training.episodes='3'"), "training.episodes: Input should be a valid integer (got '3')"),
    (S("training.episodes=-1"), "training.episodes: Input should be greater than or equal to 0"),
    (S("training.eval_every=0"), "training.eval_every: Input should be greater than or equal to 1"),
    (S("training.final_policy=first"), "training.final_policy: Input should be 'latest' or 'best'"),
    (S("training.confirmation_margin=0"), "training.confirmation_margin: Input should be greater than 0"),
    (S("training.confirmation_margin=1.5"), "training.confirmation_margin: Input should be less than or equal to 1"),
    (S("training={episodes: 2, stop_when_solved: 2, confirmation_margin: 0.8}"),
     "training.confirmation_margin: 0.8; task cleaning_robot/default's success region is not a box on the state"),
    (S("evaluation.episodes=0"), "evaluation.episodes: Input should be greater than or equal to 1"),
    (S("recording.every=0"), "recording.every: Input should be greater than or equal to 1"),
    (S("video.width=10"), "video.width: Input should be greater than or equal to 16"),
    (S("success.metric=luck"), "success.metric: Input should be 'success_rate' or 'mean_return'"),
    (S("name=../../x"), "name: String should match pattern"),
    (S("name=/tmp/absolute"), "name: String should match pattern"),
    (S("nonsense=1"), "nonsense: Extra inputs are not permitted (got 1); allowed keys here: ['controller'"),
    (S("task.domain=moon"), "task.domain: unknown domain 'moon'; allowed: ["),
    (S("task.name=fly"), "task.name: unknown task 'fly' of domain 'cleaning_robot'; allowed: ['default']"),
    (S("task.kwargs.gravity=1"), "task.kwargs: task cleaning_robot/default cannot be made with {'gravity': 1}: "),
    (S("evaluation.task_kwargs.gravity=1"), "evaluation.task_kwargs: task cleaning_robot/default cannot be made"),
    (S("controller.name=teleport"), "controller.name: unknown controller 'teleport'; allowed: ["),
    (S("controller={name: energy_lqr}"), "controller.name: 'energy_lqr' does not fit task cleaning_robot/default"),
    (S("controller.params.speed=1"), "controller.params.speed: Extra inputs are not permitted"),
    (S("training.episodes=[unclosed"), "--set 'training.episodes=[unclosed': not valid YAML"),
    (S("training.episodes"), "--set 'training.episodes': expected KEY=VALUE with a dotted KEY"),
    (S("=3"), "--set '=3': expected KEY=VALUE"),
    (S("seed.inner=3"), "--set 'seed.inner=3': 'seed' is not a section"),
    (["train", "good.yaml", "--seed", "-1"], "seed: Input should be greater than or equal to 0"),
    (["train", "duplicate.yaml"], "duplicate.yaml: not valid YAML: key 'training' given twice in one mapping"),
    (["train", "bomb.yaml"], "bomb.yaml: not valid YAML: the document expands to more than 100000 values"),
    (["train", "latin1.yaml"], "latin1.yaml: not UTF-8 text"),
    (["train", "syntax.yaml"], "syntax.yaml: not valid YAML"),
    (["train", "list.yaml"], "invalid config: expected a mapping at the top level, got list"),
    (["train", "huge.yaml"], "huge.yaml: 1048"),
    (["train", "missing.yaml"], "config file not found: missing.yaml"),
    (["train", "."], "config file not found: ."),
    (["train"], "give a CONFIG (an experiment YAML) or --resume RUN_DIR"),
    (["train", "good.yaml", "--out", "file.txt/run"], "file.txt/run: Not a directory"),
    (["train", "good.yaml", "--out", "nonempty"], "nonempty is not empty and holds no run (it has notes.txt)"),
    (["train", "good.yaml", "--out", "run"], "run already holds a run; use --resume run to continue it"),
    (["train", "--resume", "nonempty"], "nonempty is not a run directory (no config.yaml)"),
    (["train", "--resume", "run", "good.yaml"], "--resume RUN_DIR takes no CONFIG, --out or --seed"),
    (["train", "--resume", "run", "--set", "seed=7"], "--resume --set 'seed=7': seed would change the experiment"),
    (["train", "--resume", "run", "--set", "controller.params.alpha=0.9"], "controller.params.alpha would change"),
    (["train", "--resume", "run", "--set", "training.episodes=1"], "training.episodes: 1 is fewer than the 2"),
    (["train", "--resume", "damaged"], "damaged/checkpoint/latest.npz: not an rlbench checkpoint"),
    (["evaluate", "run", "--episodes", "0"], "argument --episodes: '0': expected an integer >= 1"),
    (["evaluate", "run", "--episodes", "-3"], "argument --episodes: '-3': expected an integer >= 1"),
    (["evaluate", "nonempty"], "nonempty is not a run directory (no config.yaml)"),
    (["evaluate", "damaged"], "damaged/checkpoint/latest.npz: not an rlbench checkpoint"),
    (["evaluate", "bombed"], "bombed/config.yaml: not valid YAML: the document expands to more than 100000"),
    (["evaluate", "run", "--checkpoint", "worst"], "argument --checkpoint: invalid choice: 'worst'"),
    (["report", "nonempty"], "nonempty is not a sweep directory (no sweep.yaml)"),
    (["render", "run", "--episodes", "0"], "argument --episodes: '0': expected an integer >= 1"),
    (["report", "run", "--confidence", "1.5"], "argument --confidence: '1.5': expected a confidence level between"),
    (["report", "run", "--confidence", "nan"], "argument --confidence: 'nan': expected a confidence level"),
    (["report", "run", "--reps", "0"], "argument --reps: '0': expected an integer >= 1"),
    (["sweep", "sweep_escape.yaml"], "name: '../../escape': a sweep's name is letters, digits"),
    (["sweep", "good.yaml", "--seeds", "many"], "seeds: 'many' is not a seed list"),
    (["sweep", "good.yaml", "--seeds", "0", "--grid", "seed=1,2"], "'seed': give seeds with `seeds:` or --seeds"),
    (["sweep", "good.yaml", "--seeds", "0", "--workers", "0"], "--workers 0: must be >= 1"),
    (["sweep", "good.yaml", "--seeds", "0", "--grid", "controller.params.alpha=.nan"],
     "setting alpha=NaN: controller.params.alpha.float: Input should be a finite number"),
]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """The files above, a finished 2-episode run `run`, copies of it with a torn checkpoint
    (`damaged`) and an alias bomb in its config.yaml (`bombed`), and `nonempty`, a directory of
    someone's notes."""
    root = tmp_path_factory.mktemp("inputs")
    for name, contents in FILES.items():
        (root / name).write_bytes(contents if isinstance(contents, bytes) else contents.encode())
    assert main(["train", str(root / "good.yaml"), "--out", str(root / "run"), "--quiet"]) == 0
    shutil.copytree(root / "run", root / "damaged")
    latest = root / "damaged" / "checkpoint" / "latest.npz"
    latest.write_bytes(latest.read_bytes()[:100])
    shutil.copytree(root / "run", root / "bombed")
    (root / "bombed" / "config.yaml").write_text(BOMB + "\n" + (root / "run" / "config.yaml").read_text())
    (root / "nonempty").mkdir()
    (root / "nonempty" / "notes.txt").write_text("mine")
    return root


def _files(root):
    return {p: p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_the_table_has_the_cases_it_promises():
    assert len(CASES) >= 40


@pytest.mark.parametrize("argv, message", CASES, ids=[" ".join(argv)[:60] for argv, _ in CASES])
def test_a_bad_input_is_exit_2_one_line_and_writes_nothing(argv, message, workspace, monkeypatch, capsys):
    monkeypatch.chdir(workspace)
    before = _files(workspace)
    try:
        code = main(argv)
    except SystemExit as exit_:      # argparse's own refusals
        code = exit_.code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith(("usage:", " "))]
    assert code == 2, err
    assert len(lines) == 1 and message in lines[0], err
    assert _files(workspace) == before
    assert not (workspace / "runs").exists() and not (workspace / "sweeps").exists()


def test_a_bad_input_from_the_shell_is_exit_2_and_one_line(workspace):
    result = subprocess.run([sys.executable, "-m", "rlbench.cli", "train", "good.yaml", "--set",
                             "controller.params.alpha=.nan"], cwd=workspace, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "rlbench train: error: controller.params.alpha.float: Input should be a finite number (got nan)"), result.stderr
    assert not (workspace / "runs").exists()
