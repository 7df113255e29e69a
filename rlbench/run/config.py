"""The experiment config: schema, loading, `--set` overrides and validation.

Every section forbids unknown keys, so a typo fails before anything runs with a message naming
the key, the value and what is allowed. The controller's own `params` are validated by the
controller's `Params` model (see `controllers.registry.validate_params`).
"""
from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from controllers import ConfigError, validate_params
from rlbench.run import safe_yaml

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"   # a name, never a path: runs stay under their root
NAME_RULE = "letters, digits, '_', '.' and '-', starting with a letter or digit (a name, not a path)"


class Section(BaseModel):
    """Strict: an int is an int (not a bool, a string or 2.0), a float is finite."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class TaskConfig(Section):
    domain: str = Field(description="rlbench.suite domain, e.g. rotary_pendulum")
    name: str = Field(description="task of the domain, e.g. swingup")
    kwargs: dict[str, Any] = Field(default_factory=dict, description="task options, e.g. time_limit")


class ControllerConfig(Section):
    name: str
    params: dict[str, Any] = Field(default_factory=dict)


class TrainingConfig(Section):
    episodes: int = Field(0, ge=0, description="training episodes; 0 for a controller that does not learn online")
    eval_every: int = Field(10, ge=1, description="evaluate every N training episodes, and at the end")
    checkpoint_every: int = Field(10, ge=1, description="save the latest state every N training episodes")
    final_policy: Literal["latest", "best"] = Field(
        "latest", description="the policy the run delivers, judged by the final evaluation, the video and "
                              "summary.json: the last one trained, or the one of the best evaluation "
                              "(checkpoint/best.npz: the highest success.metric, ties broken by mean return), "
                              "judged again on fresh evaluation episodes")
    stop_when_solved: int = Field(
        0, ge=0, description="M > 0: once an evaluation meets the success criterion (success.metric >= "
                             "success.threshold), the same policy is judged on M more fresh episodes; when they "
                             "meet it too, training ends, and the latest policy is delivered, judged once more on "
                             "fresh evaluation episodes. 0: train all the episodes")
    confirmation_margin: float = Field(
        1.0, gt=0, le=1, description="with stop_when_solved: the M more episodes succeed only inside the task's "
                                     "success region shrunk about its centre to this fraction of its size on "
                                     "every bound (0.8: 0.8 of each bound), for the last success.hold_seconds; "
                                     "1.0: the region itself. Below 1 only on tasks whose region is a box on the "
                                     "state; no effect while stop_when_solved is 0")


class EvaluationConfig(Section):
    episodes: int = Field(5, ge=1)
    task_kwargs: dict[str, Any] = Field(
        default_factory=dict,
        description="task options that replace task.kwargs' for evaluations and videos (e.g. the goalkeeper "
                    "trains on the projected camera and is judged on the rendered one); the observation and "
                    "action specs must stay the same")


class RecordingConfig(Section):
    enabled: bool = True
    every: int = Field(10, ge=1, description="record every Nth training episode, and the first of each evaluation")


class VideoConfig(Section):
    enabled: bool = True
    episodes: int = Field(1, ge=1)
    camera: str = "overview"
    width: int = Field(480, ge=16, le=4096)
    height: int = Field(360, ge=16, le=4096)


class SuccessConfig(Section):
    hold_seconds: float = Field(1.0, ge=0, description="an episode succeeds when the success region holds for its last N seconds")
    metric: Literal["success_rate", "mean_return"] = "success_rate"
    threshold: float = 1.0


class ExperimentConfig(Section):
    name: str = Field(pattern=NAME_PATTERN, description=f"the run directory's folder under runs/: {NAME_RULE}")
    description: str = ""
    seed: int = Field(0, ge=0)
    task: TaskConfig
    controller: ControllerConfig
    training: TrainingConfig = Field(default_factory=TrainingConfig)
    evaluation: EvaluationConfig = Field(default_factory=EvaluationConfig)
    recording: RecordingConfig = Field(default_factory=RecordingConfig)
    video: VideoConfig = Field(default_factory=VideoConfig)
    success: SuccessConfig = Field(default_factory=SuccessConfig)


def _describe_error(err: ValidationError, model: type[BaseModel]) -> str:
    """One line: per problem the dotted key, what is wrong, the value given, what is allowed."""
    problems = []
    for e in err.errors():
        loc = [str(p) for p in e["loc"]]
        key = ".".join(loc)
        allowed = _allowed_keys(model, loc[:-1]) if e["type"] == "extra_forbidden" else None
        line = f"{key}: {e['msg']}"
        if e["type"] != "missing":
            line += f" (got {_short(e.get('input'))})"
        if allowed:
            line += f"; allowed keys here: {allowed}"
        problems.append(line)
    return "invalid config: " + "; ".join(problems)


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _allowed_keys(model: type[BaseModel], loc: list[str]) -> list[str]:
    for part in loc:
        field = model.model_fields.get(part)
        annotation = getattr(field, "annotation", None)
        if not (isinstance(annotation, type) and issubclass(annotation, BaseModel)):
            return []
        model = annotation
    return sorted(model.model_fields)


def parse_override(text: str) -> tuple[list[str], Any]:
    """`a.b=value` -> (["a", "b"], value), the value parsed as YAML (numbers, lists, bools)."""
    key, value = text.split("=", 1) if "=" in text else ("", "")
    path = key.strip().split(".")
    if not all(path):
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE with a dotted KEY, e.g. training.episodes=10")
    return path, safe_yaml.parse(value, f"--set {text!r}")


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """A copy of `raw` with each `a.b=value` override set."""
    raw = copy.deepcopy(raw)
    for text in overrides:
        path, value = parse_override(text)
        set_key(raw, path, value, what=f"--set {text!r}")
    return raw


RESUME_KEYS = ("training.episodes", "recording.", "video.")


def check_resume_overrides(overrides: list[str]) -> None:
    """With `--resume`, `--set` may only extend the schedule (`training.episodes`) or change what
    the run leaves for people (`recording.*`, `video.*`): anything else would make the run's
    first and later episodes two different experiments under one config.yaml."""
    for text in overrides:
        key = ".".join(parse_override(text)[0])
        if not any(key == allowed or (allowed.endswith(".") and key.startswith(allowed)) for allowed in RESUME_KEYS):
            raise ConfigError(f"--resume --set {text!r}: {key} would change the experiment the run started as; "
                              f"a resumed run may only set training.episodes, recording.* and video.* "
                              f"(start a new run for another {key})")


def set_key(raw: dict[str, Any], path: list[str], value: Any, what: str) -> None:
    """Set `raw[path[0]][path[1]]... = value` in place, creating sections; `what` names the source in errors."""
    node = raw
    for part in path[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{what}: {part!r} is not a section")
        node = child
    node[path[-1]] = value


def validate(raw: Any) -> ExperimentConfig:
    """The validated config, or a ConfigError that names every bad key."""
    if not isinstance(raw, dict):
        raise ConfigError(f"invalid config: expected a mapping at the top level, got {type(raw).__name__}")
    try:
        config = ExperimentConfig.model_validate(raw)
    except ValidationError as err:
        raise ConfigError(_describe_error(err, ExperimentConfig)) from None
    from rlbench.suite import check_task  # local: the suite imports MuJoCo models

    check_task(config.task.domain, config.task.name)
    validate_params(config.controller.name, config.controller.params)
    check_task_kwargs(config.task.kwargs, "task.kwargs")
    check_task_kwargs(config.evaluation.task_kwargs, "evaluation.task_kwargs")
    return config


def check_task_kwargs(kwargs: dict[str, Any], key: str) -> None:
    """Task options hold finite numbers, and `time_limit` (seconds) is finite and positive: an
    infinite episode could not be stopped between episodes and grows without bound."""
    def walk(value: Any, where: str) -> None:
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{where}: {value} is not a finite number")
        for k, v in (value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()):
            walk(v, f"{where}.{k}")

    walk(kwargs, key)
    limit = kwargs.get("time_limit")
    if "time_limit" in kwargs and (isinstance(limit, bool) or not isinstance(limit, (int, float)) or limit <= 0):
        raise ConfigError(f"{key}.time_limit: {limit!r}; allowed: a finite number of seconds > 0")


def load(path: str | Path, overrides: list[str] = ()) -> ExperimentConfig:
    """Read (`safe_yaml`), override and validate the experiment YAML at `path`."""
    raw = safe_yaml.read(path)
    return validate(apply_overrides(raw or {}, list(overrides)))
