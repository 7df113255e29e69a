"""The dm_control fast path: `InlineCheckedPhysics`, dm_control's `Physics` with its step, forward,
reset and invalid-state check run on the raw MuJoCo structs.

The results are dm_control's bit for bit (`tests/test_suite.py` and `tests/test_walker_task.py`
compare them); what it saves is dm_control's per-call Python wrappers, which cost more than the
physics itself on these small models. The raw structs are kept as plain attributes (`mj_model`,
`mj_data`, `mj_option`), so the tasks' per-step code reads them without dm_control's property
chain (`physics.data.ptr` is two Python property calls). The joint-state tasks, the walker and
the goalkeeper use it.
"""
from __future__ import annotations

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control

_RK4 = mujoco.mjtIntegrator.mjINT_RK4.value
_NO_ACTUATION = int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
_STAGE_VEL = mujoco.mjtStage.mjSTAGE_VEL


def legacy_step(model: mujoco.MjModel, data: mujoco.MjData, nstep: int, option: mujoco.MjOption | None = None) -> None:
    """dm_control's legacy step (`Physics._step_with_up_to_date_position_velocity`) on the raw
    structs, without its wrappers' attribute lookups: Euler finishes the step `mj_step1` began
    (`mj_step2`); every integrator ends with `mj_step1`, so poses and velocity terms match qpos
    and qvel. `option`: `model.opt` where the caller holds it (read, like dm_control, at every
    call)."""
    if (model.opt if option is None else option).integrator != _RK4:
        mujoco.mj_step2(model, data)
        if nstep > 1:
            mujoco.mj_step(model, data, nstep - 1)
    else:
        mujoco.mj_step(model, data, nstep)
    mujoco.mj_step1(model, data)



class InlineCheckedPhysics(dm_mujoco.Physics):
    """A `dm_control.mujoco.Physics` whose step, forward, reset and set_control are dm_control's
    own, bit for bit, on the raw MuJoCo structs, with its invalid-state check inline
    (`_checked`): dm_control's per-call wrappers cost more than the physics on small models.

    Attributes: `mj_model`, `mj_data` (the raw `mujoco.MjModel` and `mujoco.MjData`: the very
    objects `model.ptr` and `data.ptr` return) and `mj_option` (`mj_model.opt`), set wherever
    dm_control (re)loads the physics (`_reload_from_data`)."""

    mj_model: mujoco.MjModel
    mj_data: mujoco.MjData
    mj_option: mujoco.MjOption

    def _reload_from_data(self, data) -> None:
        if isinstance(data, dm_mujoco.wrapper.MjData):   # first: dm_control's reload ends with after_reset
            self.mj_model, self.mj_data = data.model.ptr, data.ptr
            self.mj_option = self.mj_model.opt
        super()._reload_from_data(data)

    def _checked(self, function, *args) -> None:
        """`function(*args)` under the semantics of dm_control's `check_invalid_state` (a new
        MuJoCo warning raises `PhysicsError`, or is logged inside `suppress_physics_errors`).
        Its generator context manager costs more than mj_forward itself on these models, so
        the warning counts are compared here; only when one grew is dm_control's own check
        replayed over the same counts, so the error and its message are dm_control's."""
        warnings = self._warnings
        before = warnings.tobytes()  # a byte compare: the cheapest "did any count change"
        function(*args)
        if warnings.tobytes() == before:
            return
        np.copyto(self._warnings_before, np.frombuffer(before, dtype=warnings.dtype).reshape(warnings.shape))
        np.greater(warnings, self._warnings_before, out=self._new_warnings)
        if any(self._new_warnings):
            after = warnings.copy()
            warnings[:] = self._warnings_before
            with self.check_invalid_state():
                warnings[:] = after

    def set_control(self, control) -> None:
        """dm_control's `Physics.set_control`, on the raw mjData.ctrl (the same memory)."""
        np.copyto(self.mj_data.ctrl, control)

    def step(self, nstep: int = 1) -> None:
        """dm_control's `Physics.step` (its legacy split step included), check inline."""
        if self.legacy_step:
            self._checked(legacy_step, self.mj_model, self.mj_data, nstep, self.mj_option)
        else:
            self._checked(mujoco.mj_step, self.mj_model, self.mj_data, nstep)

    def forward(self) -> None:
        """dm_control's `Physics.forward` (mj_forward), check inline."""
        self._checked(mujoco.mj_forward, self.mj_model, self.mj_data)

    def reset_context(self) -> _ResetContext:
        """dm_control's `reset_context` (reset on entry, a PhysicsError there ignored;
        `after_reset` on a clean exit) without its generator's overhead."""
        return _ResetContext(self)

    def reset(self, keyframe_id: int | None = None) -> None:
        """dm_control's `Physics.reset`: mj_resetData, then `forward` with actuation disabled (no
        control yet). A keyframe reset is dm_control's own."""
        if keyframe_id is not None:
            super().reset(keyframe_id)
            return
        mujoco.mj_resetData(self.mj_model, self.mj_data)
        self._forward_without_actuation()

    def after_reset(self) -> None:
        """dm_control's `Physics.after_reset`: `forward` with actuation disabled."""
        self._forward_without_actuation()

    def _forward_without_actuation(self) -> None:
        """`forward` inside dm_control's `model.disable("actuation")`: the actuation bit set in
        mjOption.disableflags for the call, the previous flags restored after it (also on error)."""
        option = self.mj_option
        flags = option.disableflags
        option.disableflags = flags | _NO_ACTUATION
        try:
            self.forward()
        finally:
            option.disableflags = flags

    def forward_after_step(self) -> None:
        """`forward()` bit for bit, right after `step` when nothing has written the state since.

        dm_control's legacy step ends with `mj_step1`: the position and velocity stages are
        already those of the current qpos and qvel, so only the acceleration stage is left
        (`mj_forwardSkip` from mjSTAGE_VEL: actuator forces, accelerations, constraint forces,
        acceleration sensors). Without the legacy step, the whole `mj_forward`."""
        if self.legacy_step:
            self._checked(mujoco.mj_forwardSkip, self.mj_model, self.mj_data, _STAGE_VEL, 0)
        else:
            self.forward()


class _ResetContext:
    """The context manager `InlineCheckedPhysics.reset_context` returns: dm_control's
    `control.Physics.reset_context`, step for step."""

    __slots__ = ("_physics",)

    def __init__(self, physics: InlineCheckedPhysics):
        self._physics = physics

    def __enter__(self) -> InlineCheckedPhysics:
        try:
            self._physics.reset()
        except control.PhysicsError:
            pass
        return self._physics

    def __exit__(self, exc_type, exc, traceback) -> bool:
        if exc_type is None:   # dm_control's generator skips after_reset when the block raised
            self._physics.after_reset()
        return False
