"""The argument tuples of a scene evaluation's kernels, by field name.

:class:`mbsim.scene_plan.ScenePlan` builds them once per plan and state
binding; the backends (:mod:`mbsim.backends`) and their compiled kernels read
them by name. Each field order is the parameter order of the kernel in
:mod:`mbsim.compiled.scene_kernels` that takes the whole tuple (``f(*shift)``).
numba types them as named tuples: attribute access compiles to the same
static index as ``shift[4]`` did.

A named tuple passed straight to a compiled function is typed in Python (about
1.5 us for 22 arrays, against 0.1 us for a plain tuple, typed in C): callers
on the per-evaluation path pass a plain copy, made once per tuple, and the
kernel names the fields again (``Loads(*loads)``, free in compiled code);
inside a bundle (a structref) the tuples are typed once.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Shift", "Publish", "Loads", "ConstraintRows", "ConstraintBuffers", "SolveTail",
           "MassChecks", "MASS_CHANGED_BEFORE", "MASS_CHANGED_AFTER", "MASS_CHANGED_AT_TICK",
           "MASS_CHANGED_IN_INTERVAL"]

#: :attr:`MassChecks.status` set by a fused kernel that found a body's
#: mass_properties_in_msg different from the backend's values, before the
#: kinematics or after the dynamics-task program (the Python path applies the
#: change from there: mbsim.mass_inputs.MassInputs.apply).
MASS_CHANGED_BEFORE, MASS_CHANGED_AFTER = 1, 2
#: The compiled tick loop's status when it stopped for a changed mass input:
#: written by the tasks of the tick it stopped at (nothing of the next interval
#: run), or by the dynamics-task program within an interval.
MASS_CHANGED_AT_TICK, MASS_CHANGED_IN_INTERVAL = -1, -2


class Shift(NamedTuple):
    """``shift_to_origin``'s arguments: the state seen from the co-moving origin."""

    q: np.ndarray  #: (nq,) the scene's configuration (a view of its state)
    v: np.ndarray  #: (nv,) its velocity
    free_pos: np.ndarray  #: (f, 3) qpos indices of the free joints' translations
    free_vel: np.ndarray  #: (f, 3) their dofs
    q_shifted: np.ndarray  #: (nq,) q relative to the origin (out)
    v_shifted: np.ndarray  #: (nv,) v relative to the origin (out)
    origin: np.ndarray  #: (3,) the origin's position in N (out)
    origin_v: np.ndarray  #: (3,) its velocity (out)


class Publish(NamedTuple):
    """``publish_kinematics``'s arguments but t: frame and joint messages."""

    r_N: np.ndarray  #: (nf, 3) the backend's frame outputs, as forward_kinematics fills them
    v_N: np.ndarray  #: (nf, 3)
    dcm_NF: np.ndarray  #: (nf, 3, 3)
    omega_F: np.ndarray  #: (nf, 3)
    frame_rows: np.ndarray  #: rows of the published frames
    origin: np.ndarray  #: (3,) co-moving origin (Shift.origin)
    origin_v: np.ndarray  #: (3,)
    q: np.ndarray  #: (nq,)
    v: np.ndarray  #: (nv,)
    joint_q: np.ndarray  #: qpos index of each published scalar joint
    joint_v: np.ndarray  #: its dof
    arena: np.ndarray  #: the message slots (KernelSlots.array)
    frame_starts: np.ndarray
    frame_times: np.ndarray
    pos_starts: np.ndarray
    pos_times: np.ndarray
    vel_starts: np.ndarray
    vel_times: np.ndarray


class Loads(NamedTuple):
    """``assemble_loads``' arguments: actuator inputs and passive joint forces
    into ``tau`` and ``frame_wrench`` (see :class:`mbsim.actuators.LoadTable`)."""

    arena: np.ndarray
    q: np.ndarray
    v: np.ndarray
    ja_starts: np.ndarray
    ja_dof: np.ndarray
    ja_gear: np.ndarray
    ja_lo: np.ndarray
    ja_hi: np.ndarray
    damping: np.ndarray
    stiff_q: np.ndarray
    stiff_v: np.ndarray
    stiff_k: np.ndarray
    stiff_ref: np.ndarray
    load_kind: np.ndarray
    load_frame: np.ndarray
    load_starts: np.ndarray
    load_gear: np.ndarray
    load_lo: np.ndarray
    load_hi: np.ndarray
    dcm_NF: np.ndarray
    tau: np.ndarray  #: (nv,) generalized forces (out)
    frame_wrench: np.ndarray  #: (nf, 6) [force, torque] in N at each frame origin (out)


class ConstraintRows(NamedTuple):
    """``constraint_rows``' inputs (see :class:`mbsim.joint_constraints.JointConstraints`)."""

    lock_v: np.ndarray
    presc_v: np.ndarray
    presc_starts: np.ndarray
    lim_v: np.ndarray
    contact: np.ndarray


class ConstraintBuffers(NamedTuple):
    """The active constraint rows, filled by ``constraint_rows`` / ``step_projection``."""

    dofs: np.ndarray
    target: np.ndarray
    sign: np.ndarray
    unit: np.ndarray


class SolveTail(NamedTuple):
    """``solve_constraints``' output arguments: the constraint forces and their messages."""

    force: np.ndarray
    arena: np.ndarray
    joint_v: np.ndarray
    force_starts: np.ndarray
    force_times: np.ndarray


class MassChecks(NamedTuple):
    """The bodies whose ``mass_properties_in_msg`` a fused evaluation compares
    with the backend's current values (a change is rare: constant or
    piecewise-constant messages are the common case)."""

    bodies: np.ndarray  #: (k,) int64 body ids
    #: (k,) int64 addresses of each linked message's slot [time, mass, c_B (3), I_B (9)]
    sources: np.ndarray
    status: np.ndarray  #: (1,) int64: 0, else MASS_CHANGED_BEFORE or _AFTER (the kernel's find)
    y_start: np.ndarray  #: (n_y,) work: the state at the start of a compiled tick interval
    saved: np.ndarray  #: (k, 14) work: the slots at the start of a compiled interval
