"""`rlbench bench`: environment steps per second against raw MuJoCo and dm_control, in one run.

Every figure is one control step (a task's control period, with its physics sub-steps):
- `raw mj_step`: a Python loop of `mujoco.mj_step(model, data, nstep=n_sub)` with random
  controls on the task's own compiled model: the floor any Python wrapper stands on;
- `mujoco.rollout (batch N)`: the task's batched transition model stepping N states at once
  (control steps per second summed over the batch); for a task the vector env batches on full
  physics states instead (the walker, the goalkeeper), `mujoco.rollout` alone on N states the
  task's Environment visits under random actions, with random controls (`state_rollout_rate`);
- `rlbench env`: `Environment.step` of the rlbench task (dm_control's machinery plus the task);
- `rlbench vector (N)`: `rlbench.vector.VectorEnv` with N copies, auto-resets included
  (batched through the transition model where the task allows, else each copy in turn);
- `dm_control pendulum/swingup` and `dm_control walker/walk`: dm_control's own suite tasks, as
  the reference wrapper costs (`REFERENCES`); each task is compared with the closer one.
Ratios are printed against raw mj_step (env), against the rollout at the same N (vector) and
against the task's dm_control reference. Learner figures (updates per second) come from the learner
families' own bench hooks; `peak_rss_mb` is the process's peak resident memory after all of it.
With `learning=True` (`rlbench bench --learning`): the time-to-learn table
(`rlbench.bench.time_to_learn`), and Stable-Baselines3 on the same tasks when installed. With
`experiments` (`--experiments all`): every experiment's time to its own success criterion over
the seeds (`rlbench.bench.experiment_seeds`).
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import mujoco
import numpy as np

from rlbench.run.memory import peak_rss_mb


def _rate(step: Callable[[], None], steps: int) -> float:
    """Calls per second of `step`, over `steps` calls after a short warm-up."""
    for _ in range(min(100, steps)):
        step()
    start = time.perf_counter()
    for _ in range(steps):
        step()
    return steps / (time.perf_counter() - start)


def env_rate(env, steps: int, seed: int = 0) -> float:
    """Control steps per second of a dm_env Environment under uniform random actions (resets included)."""
    rng = np.random.default_rng(seed)
    spec = env.action_spec()
    actions = rng.uniform(spec.minimum, spec.maximum, size=(steps + 100, *spec.shape))
    state = {"i": 0, "ts": env.reset()}

    def step():
        if state["ts"].last():
            state["ts"] = env.reset()
        state["ts"] = env.step(actions[state["i"] % len(actions)])
        state["i"] += 1

    return _rate(step, steps)


def random_controls(model: mujoco.MjModel, count: int, rng: np.random.Generator) -> np.ndarray:
    """`count` controls (count, nu), uniform in the actuators' control ranges: what `raw_rate`'s
    bare mj_step loop feeds (the model's actuators, which need not match a task's action spec)."""
    low, high = model.actuator_ctrlrange.T
    return rng.uniform(low, high, size=(count, model.nu))


def raw_rate(model: mujoco.MjModel, n_substeps: int, steps: int, seed: int = 0) -> float:
    """Control steps per second of bare `mj_step` on `model` (n_substeps physics steps each)."""
    data = mujoco.MjData(model)
    controls = random_controls(model, 1024, np.random.default_rng(seed))
    state = {"i": 0}

    def step():
        data.ctrl[:] = controls[state["i"] % 1024]
        mujoco.mj_step(model, data, nstep=n_substeps)
        state["i"] += 1

    return _rate(step, steps)


def wrapper_cpu_us(env, n_substeps: int, steps: int, blocks: int = 9, seed: int = 0) -> float:
    """CPU microseconds per control step that `env` adds to bare `mj_step(model, data, n_substeps)`
    on the same states. Each block steps `env` `steps` times under uniform random actions (resets
    included), saving its physics before each step (`mj_getState`, mjSTATE_INTEGRATION: positions,
    velocities, controls, warm start...); then a bare loop on a copy of the model restores each
    saved state (`mj_setState`, the same cost as the save) and steps it. So both loops integrate
    the same states, contacts included: on the walker a bare loop left to itself soon lies on the
    floor with other contacts than the env's episodes. The two loops alternate block by block, so
    both see the same load; process CPU time, the best block of each; the wrapper is their difference."""
    rng = np.random.default_rng(seed)
    spec = env.action_spec()
    actions = rng.uniform(spec.minimum, spec.maximum, size=(steps, *spec.shape))
    model, live = env.physics.model.ptr, env.physics.data.ptr
    data = mujoco.MjData(model)
    signature = mujoco.mjtState.mjSTATE_INTEGRATION
    states = np.empty((steps, mujoco.mj_stateSize(model, signature)))
    timestep = env.reset()
    best_env = best_raw = float("inf")
    for _ in range(blocks):
        start = time.process_time()
        for action, state in zip(actions, states):
            mujoco.mj_getState(model, live, state, signature)
            timestep = env.reset() if timestep.last() else env.step(action)
        best_env = min(best_env, time.process_time() - start)
        start = time.process_time()
        for state in states:
            mujoco.mj_setState(model, data, state, signature)
            mujoco.mj_step(model, data, nstep=n_substeps)
        best_raw = min(best_raw, time.process_time() - start)
    return 1e6 * (best_env - best_raw) / steps


def batched_rate(transition_model, batch: int, repeats: int = 20, seed: int = 0) -> float:
    """(state, action) control steps per second of a batched transition model at batch size `batch`."""
    rng = np.random.default_rng(seed)
    states = rng.uniform(transition_model.state_low, transition_model.state_high,
                         size=(batch, transition_model.state_dim))
    actions = rng.uniform(-1.0, 1.0, size=(batch, transition_model.action_dim))
    transition_model.step(states, actions)  # warm-up (thread pool, buffers)
    start = time.perf_counter()
    for _ in range(repeats):
        transition_model.step(states, actions)
    return batch * repeats / (time.perf_counter() - start)


VISIT_STRIDE = 5   # control steps between the visited states `visited_states` keeps


def visited_states(env, physics, count: int, seed: int = 0) -> np.ndarray:
    """`count` full physics states (`physics.state_of`) the Environment `env` passes through
    under uniform random actions, resets included: one every `VISIT_STRIDE` control steps, so
    the batch holds what a vector env's copies step (a walker fallen or falling, its feet in
    contact), not N copies of the start."""
    rng = np.random.default_rng(seed)
    spec = env.action_spec()
    timestep, states = env.reset(), []
    while len(states) < count:
        for _ in range(VISIT_STRIDE):
            timestep = env.reset() if timestep.last() else env.step(rng.uniform(spec.minimum, spec.maximum))
        states.append(physics.state_of(env.physics.data.ptr))
    return np.array(states)


def state_rollout_rate(env, batch: int, repeats: int = 20, seed: int = 0) -> float:
    """Control steps per second of bare `mujoco.rollout` (`rlbench.suite.batched_physics`) on
    `batch` full physics states the Environment visits under random actions (`visited_states`),
    under uniform random controls in the actuators' ranges held for the control period."""
    from rlbench.suite.batched_physics import BatchedPhysics

    model = env.physics.model.ptr
    physics = BatchedPhysics(model, round(env.control_timestep() / model.opt.timestep))
    states = visited_states(env, physics, batch, seed)
    controls = random_controls(model, batch, np.random.default_rng(seed))
    physics.step(states, controls)  # warm-up (thread pool, buffers)
    start = time.perf_counter()
    for _ in range(repeats):
        physics.step(states, controls)
    return batch * repeats / (time.perf_counter() - start)


def learner_rates() -> dict[str, dict[str, float]]:
    """Updates per second of each learner family's methods (their own bench hooks)."""
    from rlbench.bench.approximate_rates import approximate_update_rates
    from rlbench.bench.tabular_rates import tabular_update_rates

    return {"tabular (gridworld; updates/s, planners backups/s)": tabular_update_rates(),
            "approximate (DC pendulum, the experiments' parameters)": approximate_update_rates()}


# dm_control's suite tasks the rlbench tasks are compared with: its pendulum (one hinge, one
# actuator: the DC pendulum's equivalent, and the reference of every task without a closer one)
# and its planar walker (the walker's equivalent: a planar biped with floor contacts).
REFERENCES = {"dm_control pendulum/swingup": ("pendulum", "swingup"), "dm_control walker/walk": ("walker", "walk")}
CLOSEST_REFERENCE = {"walker": "dm_control walker/walk"}   # by rlbench domain; the rest: the pendulum


def reference_for(task_name: str) -> str:
    """The `REFERENCES` entry a "domain/task" is compared with."""
    return CLOSEST_REFERENCE.get(task_name.split("/")[0], "dm_control pendulum/swingup")


def reference_rates(domain: str, task: str, steps: int) -> dict[str, Any]:
    """The env, raw mj_step and wrapper figures of dm_control's own suite task `domain/task`."""
    from dm_control import suite as dm_suite

    env = dm_suite.load(domain, task, task_kwargs={"random": 0})
    n_sub = int(round(env.control_timestep() / env.physics.model.opt.timestep))
    return {"env_steps_per_s": env_rate(env, steps), "raw_mj_step_per_s": raw_rate(env.physics.model.ptr, n_sub, steps),
            "wrapper_cpu_us": wrapper_cpu_us(env, n_sub, steps), "physics_substeps": n_sub}


PER_COPY_MAX = 8   # per-copy vectors step one Environment after another: N beyond this adds nothing but build time


def vector_rate(vector, steps: int, seed: int = 0) -> float:
    """Control steps per second, summed over the copies, of a `VectorEnv` under uniform random
    actions (auto-resets included), over about `steps` control steps in all."""
    rng = np.random.default_rng(seed)
    spec = vector.action_spec()
    lockstep = max(10, steps // vector.num_envs)
    actions = rng.uniform(spec.minimum, spec.maximum, size=(lockstep + 10, vector.num_envs, *spec.shape))
    vector.reset()
    for i in range(10):
        vector.step(actions[i])
    start = time.perf_counter()
    for i in range(10, lockstep + 10):
        vector.step(actions[i])
    return vector.num_envs * lockstep / (time.perf_counter() - start)


def task_rates(domain: str, task: str, steps: int, batches: Sequence[int]) -> dict[str, Any] | None:
    """The figures of one MuJoCo task (None for a discrete MDP)."""
    from rlbench import suite
    from rlbench.vector import VectorEnv

    env = suite.load(domain, task, {"random": 0})
    physics = getattr(env, "physics", None)
    if physics is None:
        return None
    n_sub = int(round(env.control_timestep() / physics.model.opt.timestep))
    row = {"env_steps_per_s": env_rate(env, steps),
           "raw_mj_step_per_s": raw_rate(physics.model.ptr, n_sub, steps),
           "wrapper_cpu_us": wrapper_cpu_us(env, n_sub, steps),
           "physics_substeps": n_sub, "rollout_per_s": {}, "vector_per_s": {},
           "reference": reference_for(f"{domain}/{task}")}
    model = env.task.transition_model(physics)
    row["vector_batched"] = batched = VectorEnv(domain, task, [0]).batched
    for n in batches:
        if batched or n <= PER_COPY_MAX:
            row["vector_per_s"][n] = vector_rate(VectorEnv(domain, task, range(n)), steps)
        if model is not None:
            row["rollout_per_s"][n] = batched_rate(model, n, repeats=max(5, steps // n))
        elif batched:
            row["rollout_per_s"][n] = state_rollout_rate(env, n, repeats=max(5, steps // n))
    return row


def run(steps: int = 20000, batches: Sequence[int] = (1, 8, 64, 256), learning: bool = False,
        seeds: int = 5, tasks: Sequence[str] | None = None, experiments: Sequence[str] = (),
        jobs: int = 1, results_dir: Path = Path("runs/time_to_learn"), sb3: Sequence[str] = ()) -> dict[str, Any]:
    """All figures: per task, against its dm_control reference, the learners' update rates, peak memory;
    with `learning`, the time-to-learn table. `tasks`: "domain/task" names (default: all).
    `experiments`: experiment YAMLs ("all": every one in experiments/) whose time to learn over
    `seeds` seeds is measured in `jobs` processes, each result kept in `results_dir` and reused
    by the next call (`rlbench.bench.experiment_seeds`), with the SB3 settings `sb3` (short
    names) next to each online one."""
    from rlbench import suite

    start_load = os.getloadavg()[0]
    results: dict[str, Any] = {"references": {name: reference_rates(*task, steps) for name, task in REFERENCES.items()},
                               "tasks": {}, "batches": list(batches)}
    for domain, task in suite.ALL_TASKS:
        if tasks is not None and f"{domain}/{task}" not in tasks:
            continue
        row = task_rates(domain, task, steps, batches)
        if row is not None:
            results["tasks"][f"{domain}/{task}"] = row
    results["learners"] = learner_rates()
    if learning:
        from rlbench.bench.time_to_learn import time_to_learn

        results["time_to_learn"] = time_to_learn(seeds=seeds)
    if experiments:
        from rlbench.bench import experiment_seeds

        paths = experiment_seeds.all_experiments() if list(experiments) == ["all"] else list(experiments)
        rows = experiment_seeds.sweep(paths, seeds, Path(results_dir), jobs, sb3=sb3)
        results["experiments_time_to_learn"] = experiment_seeds.table(rows)
    results["peak_rss_mb"] = peak_rss_mb()
    results["load_average_1min"] = {"start": start_load, "end": os.getloadavg()[0]}
    return results


def _count(value: float | None) -> str:
    return "-" if value is None else f"{value:,.0f}"


def wrapper_us(row: dict[str, Any]) -> float:
    """Microseconds per control step that the environment adds to the bare mj_step loop."""
    return 1e6 * (1.0 / row["env_steps_per_s"] - 1.0 / row["raw_mj_step_per_s"])


def _env_line(name: str, row: dict[str, Any], reference: dict[str, Any], against: str) -> str:
    return (f"| {name} | {against} | {row['physics_substeps']} | {row['raw_mj_step_per_s']:,.0f} | "
            f"{row['env_steps_per_s']:,.0f} | {row['env_steps_per_s'] / row['raw_mj_step_per_s']:.3f} | "
            f"{row['env_steps_per_s'] / reference['env_steps_per_s']:.2f} | {wrapper_us(row):.0f} | "
            f"{wrapper_us(row) / wrapper_us(reference):.2f} | {row['wrapper_cpu_us']:.1f} | "
            f"{row['wrapper_cpu_us'] / reference['wrapper_cpu_us']:.2f} |")


def format_table(results: dict[str, Any]) -> str:
    references = results["references"]
    batches = results.get("batches", [])
    lines = ["Control steps per second; wrapper = microseconds per step the environment adds to bare mj_step "
             "(the fair comparison across models with different sub-steps): from the wall-clock rates, and as "
             "CPU time with bare mj_step replaying the env's own states, the two loops alternating (best block of "
             "each; steadier on a loaded machine, and fair on contact-rich models).", "",
             "| task | dm_control reference | substeps | raw mj_step /s | env /s | env / raw | env / dm_control | "
             "wrapper us | wrapper / dm_control's | wrapper CPU us | CPU wrapper / dm_control's |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [_env_line(f"{name} (reference)", row, row, "itself") for name, row in references.items()]
    for name, row in results["tasks"].items():
        against = row["reference"]
        lines.append(_env_line(name, row, references[against], against.removeprefix("dm_control ")))
    lines += ["", "Control steps per second summed over N copies: rollout = the batched transition model "
              "alone, vector = rlbench.vector.VectorEnv (resets included); ratio = vector / rollout.", "",
              "| task | vector mode | " + " | ".join(f"N={n} rollout | N={n} vector | ratio" for n in batches) + " |",
              "|---|---|" + "---:|---:|---:|" * len(batches)]
    for name, row in results["tasks"].items():
        cells = []
        for n in batches:
            rollout, vector = row["rollout_per_s"].get(n), row["vector_per_s"].get(n)
            ratio = "-" if rollout is None or vector is None else f"{vector / rollout:.2f}"
            cells.append(f"{_count(rollout)} | {_count(vector)} | {ratio}")
        mode = "batched" if row.get("vector_batched") else "per copy"
        lines.append(f"| {name} | {mode} | " + " | ".join(cells) + " |")
    lines += ["", "| learner family | method or measure | value |", "|---|---|---:|"]
    for family, rates in results.get("learners", {}).items():
        lines += [f"| {family} | {method} | {rate:,.0f} |" for method, rate in rates.items()]
    if "time_to_learn" in results:
        from rlbench.bench.time_to_learn import format_time_to_learn

        lines += ["", "Time to learn (greedy policy optimal from every start state):", "",
                  format_time_to_learn(results["time_to_learn"])]
    if "experiments_time_to_learn" in results:
        from rlbench.bench import experiment_seeds

        lines += ["", "Time to learn of the experiments, each to its own success criterion:", "",
                  experiment_seeds.format_table(results["experiments_time_to_learn"])]
    load = results.get("load_average_1min", {})
    lines += ["", f"peak resident memory of this process: {results['peak_rss_mb']:.0f} MiB; 1-min load "
              f"average {load.get('start', float('nan')):.1f} at the start, {load.get('end', float('nan')):.1f} "
              f"at the end, on {os.cpu_count()} cores"]
    return "\n".join(lines)
