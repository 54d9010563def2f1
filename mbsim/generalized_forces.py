"""A scene's generalized forces by kind, published at its ticks.

``scene.generalized_forces_out_msg`` (see
:func:`mbsim.messages.generalized_forces_msg_type` for the fields and the
convention) is a diagnostic: nobody pays for it per evaluation. A scene
computes it only once it was asked for, in Python, at the end of each
integration interval, after the dynamics task's run at the accepted state
(``DynamicObject.propagate_to``), so that every load is that state's: it
redoes the evaluation's load assembly, forward dynamics and constraint solve
with each kind kept apart, with the same kernels.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mbsim.compiled import scene_kernels as _k
from mbsim.messages import Message, generalized_forces_msg_type

if TYPE_CHECKING:
    from mbsim.scene import Scene

__all__ = ["GeneralizedForces"]

_NO_INDEX = np.zeros(0, dtype=np.int64)


class GeneralizedForces:
    """The generalized forces of ``scene`` and their message ``msg``."""

    def __init__(self, scene: Scene) -> None:
        self._scene = scene
        nv = scene.nv
        self.msg: Message = generalized_forces_msg_type(nv)(
            f"{scene.name}.generalized_forces_out_msg")
        self._no_damping = np.zeros(nv)
        self._tau = np.zeros(nv)

    def publish(self, t: float) -> None:
        """The kinds at the scene's state and inputs into :attr:`msg`, stamped ``t`` (s).

        At the masses the tick's other outputs were published with: a mass a
        dynamics-task model (a fuel tank) just wrote applies from the next
        evaluation, and M qacc holds with ``mass_matrix_out_msg``'s M.
        """
        sc = self._scene
        if sc._load_slots.needs_pull:
            sc._load_slots.pull()
        args = sc._plan.args or sc._plan.kernel_args()
        be = sc.backend
        sc._set_backend_state(args.q, args.v)
        be.forward_kinematics()
        p = self.msg.payload
        loads = args.loads
        # assemble_loads twice: the passive forces alone (no actuator or frame
        # load rows), then the actuators and frame wrenches (no damping or spring).
        _k.assemble_loads(*loads._replace(ja_starts=_NO_INDEX, load_kind=_NO_INDEX,
                                          tau=p.tau_passive))
        _k.assemble_loads(*loads._replace(damping=self._no_damping, stiff_q=_NO_INDEX,
                                          tau=p.tau_actuator))
        wrench = loads.frame_wrench
        np.add(p.tau_actuator, p.tau_passive, out=self._tau)
        p.qacc[...] = be.forward_dynamics(self._tau, wrench)
        be.frame_wrench_forces(wrench, p.tau_external)
        p.tau_bias[...] = be.bias_forces()
        sc._constraints.apply(p.qacc, t, be, p.tau_constraint)
        self.msg.stamp(t)
