"""Many runs of one body's exported MJCF, a frame at a time: a plain loop, or
``mujoco.rollout``'s threads (the second module that imports mujoco).

The model is the exported MJCF (:func:`morphogen.physics.mjcf.mjcf_text` with the
muscle schedules): its springs are MuJoCo's tendons and its muscles MuJoCo's
actuators, so MuJoCo steps a frame open-loop from the controls of its muscles.
Each frame starts from the state the last one ended in (``mjSTATE_FULLPHYSICS``,
without the solver's warm start, as ``mujoco.rollout`` starts a call), so a rollout
over threads gives the loop's states bit for bit. ``tools/bench_rollout.py``
measures both against the MuJoCo world of :mod:`morphogen.physics.mujoco_world`.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import rollout

from morphogen.physics.body import PhysicalBody
from morphogen.physics.mjcf import mjcf_text
from morphogen.physics.mujoco_world import MujocoWorld
from morphogen.physics.plan import Plan
from morphogen.physics.scene import Scene
from morphogen.physics.settings import PhysicsSettings

#: What a frame starts from and ends in.
STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS.value


class MuscleModel:
    """The exported MJCF of ``plan`` with ``scene``, compiled, with the MuJoCo world's
    per-dof damping; its actuators' muscle groups."""

    def __init__(self, plan: Plan, body: PhysicalBody, settings: PhysicsSettings,
                 scene: Scene) -> None:
        text = mjcf_text(plan, settings, schedules=body.schedules,
                         group_names=body.group_names, scene=scene)
        self.model = mujoco.MjModel.from_xml_string(text)
        with MujocoWorld(plan, scene, settings) as world:
            self.model.dof_damping[:] = world.model.dof_damping
        #: (nu,) muscle group of each actuator.
        self.group = np.array([int(plan.spring_group[int(self.model.actuator(a).name
                                                         .split(":")[-1])])
                               for a in range(self.model.nu)], np.int64)
        data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, data)
        #: (nstate,) the state at birth.
        self.start = np.empty(mujoco.mj_stateSize(self.model, STATE))
        mujoco.mj_getState(self.model, data, self.start, STATE)

    def controls(self, activation: np.ndarray) -> np.ndarray:
        """(B, nu) actuator controls of (B, G) muscle-group activations in [0, 1]."""
        return np.asarray(activation, float)[:, self.group]


def loop_frames(muscles: MuscleModel, controls: Sequence[np.ndarray],
                substeps: int) -> np.ndarray:
    """(B, nstate) final states of B runs, one after the other on one MjData:
    ``controls[f]`` (B, nu) held for the ``substeps`` steps of frame f."""
    model = muscles.model
    data = mujoco.MjData(model)
    runs = len(controls[0]) if len(controls) else 0
    final = np.tile(muscles.start, (runs, 1))
    for b in range(runs):
        state = final[b]
        for frame in controls:
            mujoco.mj_setState(model, data, state, STATE)
            data.qacc_warmstart[:] = 0.0
            data.ctrl[:] = frame[b]
            for _ in range(substeps):
                mujoco.mj_step(model, data)
            mujoco.mj_getState(model, data, state, STATE)
    return final


def rollout_frames(muscles: MuscleModel, controls: Sequence[np.ndarray], substeps: int,
                   threads: int) -> np.ndarray:
    """:func:`loop_frames` through ``mujoco.rollout`` on ``threads`` threads: one call
    a frame for all B runs."""
    model = muscles.model
    runs = len(controls[0]) if len(controls) else 0
    state = np.tile(muscles.start, (runs, 1))
    cold = np.zeros((runs, model.nv))
    datas = [mujoco.MjData(model) for _ in range(max(threads, 1))]
    with rollout.Rollout(nthread=threads) as pool:
        for frame in controls:
            held = np.repeat(np.asarray(frame, float)[:, None, :], substeps, axis=1)
            states, _ = pool.rollout(model, datas, state, held, nstep=substeps,
                                     initial_warmstart=cold)
            state = states[:, -1].copy()
    return state
