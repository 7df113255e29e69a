"""N physics states of one compiled model stepped at once through `mujoco.rollout`: `BatchedPhysics`.

A row is a full physics state (mjSTATE_FULLPHYSICS: time, qpos, qvel, act, plugin state); a
control period's sub-steps run with the controls held (zero-order hold), and the rollout's
threads share the rows. From the same full state and controls this is each copy's own
`Environment.step` bit for bit, where a step depends on the full state and the controls alone:

- the solver's warm start must be off (`<flag warmstart="disable"/>`) wherever the model has
  constraints, else an Environment's step would depend on the previous step's accelerations,
  which the rollout does not carry (`BatchedPhysics` refuses such a model);
- dm_control's legacy step (`fast_physics.legacy_step`) finishes a step with `mj_step2` on the
  position and velocity stages `mj_step1` computed at the end of the previous one; they equal
  `mj_step`'s own while nothing but the controls is written between steps.

The sensor values a rollout returns for a sub-step are those computed during it, at the
state it starts from: for the last sub-step, the values an Environment's mjData holds after its
step for the acceleration-stage sensors (touch, force). A position-stage sensor of a sub-step's
end state is therefore in the next sub-step's values (`trajectory`); position-stage quantities
of the end state (site poses) come from `site_positions`, MuJoCo's forward kinematics of each
row.
"""
from __future__ import annotations

import os

import mujoco
import numpy as np
from dm_control.rl import control
from mujoco import rollout

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
_QPOS_OFFSET_SPEC = mujoco.mjtState.mjSTATE_TIME  # a full physics state starts: time, qpos, qvel, ...


def default_threads() -> int:
    """Rollout threads unless told otherwise: min(4, CPU count)."""
    return min(4, os.cpu_count() or 1)


class BatchedPhysics:
    """Rows of full physics states of `model`, `n_sub_steps` physics steps per call (module docstring).

    Args:
      model: the compiled MjModel (not edited here; it must not be edited while this is used).
      n_sub_steps: physics steps per `step`.
      nthread: rollout threads (`default_threads()` if None); 0 runs on the calling thread.

    Attributes: `state_size`; `qpos_columns` (nq,), `qvel_columns` (nv,): where qpos and qvel lie
    in a row.
    """

    def __init__(self, model: mujoco.MjModel, n_sub_steps: int, nthread: int | None = None):
        flags, disable = model.opt.disableflags, mujoco.mjtDisableBit
        if not flags & disable.mjDSBL_WARMSTART and not flags & disable.mjDSBL_CONSTRAINT:
            raise ValueError("the model's solver warm start is enabled: a step then depends on the previous "
                             "step's accelerations, which a full physics state does not carry")
        self.model, self.n_sub_steps = model, int(n_sub_steps)
        self.state_size = mujoco.mj_stateSize(model, STATE_SPEC)
        offset = mujoco.mj_stateSize(model, _QPOS_OFFSET_SPEC)
        self.qpos_columns = offset + np.arange(model.nq)
        self.qvel_columns = offset + model.nq + np.arange(model.nv)
        nthread = default_threads() if nthread is None else nthread
        self._rollout = rollout.Rollout(nthread=nthread)
        self._datas = [mujoco.MjData(model) for _ in range(max(1, nthread))]
        self._kinematics = mujoco.MjData(model)

    def state_of(self, data: mujoco.MjData) -> np.ndarray:
        """The full physics state (state_size,) of an MjData of this model."""
        state = np.empty(self.state_size)
        mujoco.mj_getState(self.model, data, state, STATE_SPEC)
        return state

    def _warning_count(self) -> int:
        """MuJoCo's warnings so far, all kinds, summed over the rollout threads' data."""
        return int(sum(data.warning.number.sum() for data in self._datas))

    def step(self, states: np.ndarray, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(end states (N, state_size), sensor values of the last sub-step (N, nsensordata)) of N
        rows under controls (N, nu) held for the `n_sub_steps` (`trajectory`'s last sub-step)."""
        trajectory, sensordata = self.trajectory(states, controls)
        return trajectory[:, -1], sensordata[:, -1]

    def trajectory(self, states: np.ndarray, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the state after each sub-step (N, n_sub_steps, state_size), the sensor values computed
        during each (N, n_sub_steps, nsensordata)) of N rows under controls (N, nu) held for the
        `n_sub_steps`. Raises dm_control's `PhysicsError` if MuJoCo flags an invalid state (it
        would otherwise silently reset it)."""
        held = np.repeat(np.asarray(controls, dtype=np.float64)[:, None, :], self.n_sub_steps, axis=1)
        warnings_before = self._warning_count()
        trajectory, sensordata = self._rollout.rollout(self.model, self._datas, states, held)
        if self._warning_count() > warnings_before:
            raise control.PhysicsError("MuJoCo flagged an invalid state in the batched step")
        return trajectory, sensordata

    def site_positions(self, qpos: np.ndarray, sites: np.ndarray) -> np.ndarray:
        """World positions (N, len(sites), 3) of the sites at each row's qpos (N, nq): MuJoCo's
        forward kinematics, the same bits an mjData's site_xpos holds at that qpos."""
        data, positions = self._kinematics, np.empty((len(qpos), len(sites), 3))
        for row, q in enumerate(qpos):
            data.qpos[:] = q
            mujoco.mj_kinematics(self.model, data)
            positions[row] = data.site_xpos[sites]
        return positions
