"""Compiled kernels of the MuJoCo backend: MuJoCo's C API called from numba.

The mujoco package ships ``libmujoco``; loading it into llvmlite's symbol table
lets compiled code call ``mj_fwdPosition`` and friends directly on the raw
``mjModel*``/``mjData*`` of the Python bindings (``MjModel._address``), which
skips the bindings' per-call argument conversion (~1 us a call) and lets the
frame and wrench arithmetic around those calls run in the same compiled call.
The symbols are resolved by name when a kernel is loaded, so the on-disk cache
stays valid across processes (raw function addresses would not).
"""

from __future__ import annotations

import ctypes
import glob
import math
import os

import llvmlite.binding as llvm
import mujoco
import numba
import numpy as np
from numba import typeof, types
from numba.experimental import structref

from mbsim.compiled.borrow import borrowed, borrowed_type
from mbsim.compiled.interpreter import _floats_at, run_due_tasks, run_program
from mbsim.compiled.jit import jit, jit_inline
from mbsim.compiled.layouts import (
    MASS_CHANGED_AFTER,
    MASS_CHANGED_AT_TICK,
    MASS_CHANGED_BEFORE,
    MASS_CHANGED_IN_INTERVAL,
    Loads,
    Publish,
    Shift,
)
from mbsim.compiled.scene_kernels import (
    RkArrays,
    assemble_loads,
    constraint_rows,
    copy_into,
    finish_scene_derivative,
    fixed_substeps,
    next_tick_ns,
    publish_kinematics_of,
    rk_steps,
    shift_to_origin,
    solve_constraints,
    write_com_slot,
)

__all__ = ["forward_kinematics", "forward_dynamics", "derivative_bundle", "scene_dynamics",
           "scene_kinematics", "propagate_rk", "run_ticks", "solve_m", "system_com"]


def _load_libmujoco() -> str:
    here = os.path.dirname(mujoco.__file__)
    libs = sorted(glob.glob(os.path.join(here, "libmujoco.so*"))
                  + glob.glob(os.path.join(here, "libmujoco*.dylib"))
                  + glob.glob(os.path.join(here, "mujoco*.dll")))
    if not libs:
        raise ImportError(f"mbsim: no libmujoco shared library found in {here}")
    llvm.load_library_permanently(libs[0])
    return libs[0]


# The C functions the kernels call, by their arguments: p a pointer (mjModel*,
# mjData*), d a float64 array (its ``.ctypes``), i an int.
_C_FUNCTIONS = {"mj_fwdPosition": "pp", "mj_fwdVelocity": "pp", "mj_forwardSkip": "ppii",
                "mj_solveM": "ppddi", "mj_fullM": "ppd"}


def _bind_c_functions(library: str) -> tuple:
    """The functions of :data:`_C_FUNCTIONS`, in its order, as the kernels call them.

    Under ``NUMBA_DISABLE_JIT=1`` numba runs the kernels as Python (to debug
    them step by step), where an ExternalFunction cannot be called: the same C
    functions of the same library are then called through ctypes, on the same
    raw pointers, so that the kernels keep one source and their results.
    """
    if numba.config.DISABLE_JIT:
        lib = ctypes.CDLL(library)
        kinds = {"p": ctypes.c_void_p, "d": ctypes.c_void_p, "i": ctypes.c_int}
        bound = []
        for name, args in _C_FUNCTIONS.items():
            f = getattr(lib, name)
            f.restype, f.argtypes = None, [kinds[a] for a in args]
            bound.append(f)
        return tuple(bound)
    kinds = {"p": types.voidptr, "d": types.CPointer(types.float64), "i": types.intc}
    return tuple(types.ExternalFunction(name, types.void(*(kinds[a] for a in args)))
                 for name, args in _C_FUNCTIONS.items())


_mm, _mv, _skip, _solve, _full_m = _bind_c_functions(_load_libmujoco())
_STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)


@jit
def forward_kinematics(m: int, d: int, xpos: np.ndarray, xmat: np.ndarray,
                       cvel: np.ndarray, subtree_com: np.ndarray, frame_body: np.ndarray,
                       frame_root: np.ndarray, frame_pos_F_B: np.ndarray,
                       frame_dcm_BF: np.ndarray, r_N: np.ndarray, dcm_NF: np.ndarray,
                       v_N: np.ndarray, omega_F: np.ndarray) -> None:
    """Position and velocity stages at mjData's qpos/qvel, then the frames.

    mjData views: ``xpos`` (nbody, 3), ``xmat`` (nbody, 3, 3), ``cvel``
    (nbody, 6) = [w, v] with v the velocity of the point ``subtree_com[root]``
    (nbody, 3), all in world axes. Frames (nf,): body, its tree's root body,
    offset ``frame_pos_F_B`` (nf, 3) and axes ``frame_dcm_BF`` (nf, 3, 3). Out:
    ``r_N``, ``v_N`` (nf, 3), ``dcm_NF`` (nf, 3, 3), ``omega_F`` (nf, 3).
    """
    _mm(m, d)
    _mv(m, d)
    for i in range(frame_body.size):
        b = frame_body[i]
        R, p, c = xmat[b], frame_pos_F_B[i], subtree_com[frame_root[i]]
        for k in range(3):
            r_N[i, k] = xpos[b, k] + R[k, 0] * p[0] + R[k, 1] * p[1] + R[k, 2] * p[2]
            for col in range(3):
                dcm_NF[i, k, col] = (R[k, 0] * frame_dcm_BF[i, 0, col]
                                     + R[k, 1] * frame_dcm_BF[i, 1, col]
                                     + R[k, 2] * frame_dcm_BF[i, 2, col])
        wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        ax, ay, az = r_N[i, 0] - c[0], r_N[i, 1] - c[1], r_N[i, 2] - c[2]
        v_N[i, 0] = cvel[b, 3] + wy * az - wz * ay
        v_N[i, 1] = cvel[b, 4] + wz * ax - wx * az
        v_N[i, 2] = cvel[b, 5] + wx * ay - wy * ax
        for k in range(3):
            omega_F[i, k] = dcm_NF[i, 0, k] * wx + dcm_NF[i, 1, k] * wy + dcm_NF[i, 2, k] * wz


@jit
def scene_kinematics(galilean: bool, shift: tuple, m: int, d: int, qpos: np.ndarray,
                     qvel: np.ndarray, xpos: np.ndarray, xmat: np.ndarray, cvel: np.ndarray,
                     subtree_com: np.ndarray, frame_body: np.ndarray, frame_root: np.ndarray,
                     frame_pos_F_B: np.ndarray, frame_dcm_BF: np.ndarray, publish: tuple,
                     t: float) -> None:
    """``MultibodyBackend.scene_kinematics`` in one call: with ``galilean`` the
    shift to the co-moving origin (``mbsim.compiled.scene_kernels.shift_to_origin(*shift)``),
    the state (shifted or not) into mjData's ``qpos``/``qvel``,
    :func:`forward_kinematics` into the frame outputs of ``publish``, then
    ``mbsim.compiled.scene_kernels.publish_kinematics(*publish, t)``. ``shift``
    and ``publish``: the fields of a :class:`~mbsim.compiled.layouts.Shift` and
    a :class:`~mbsim.compiled.layouts.Publish`, as plain tuples (see there)."""
    _kinematics_part((galilean, Shift(*shift), m, d, qpos, qvel, xpos, xmat, cvel, subtree_com,
                      frame_body, frame_root, frame_pos_F_B, frame_dcm_BF, Publish(*publish)), t)


@jit
def forward_dynamics(m: int, d: int, tau: np.ndarray, frame_wrench_N: np.ndarray,
                     frame_body: np.ndarray, r_N: np.ndarray, xipos: np.ndarray,
                     xfrc: np.ndarray, qfrc: np.ndarray, qacc_d: np.ndarray,
                     qacc: np.ndarray) -> None:
    """qacc (nv,) under ``tau`` (nv,) and ``frame_wrench_N`` (nf, 6) at the frames.

    A wrench [f, t] at a frame origin r_N (world axes) is the wrench
    [f, t + (r_N - xipos) x f] at the body's CoM ``xipos`` (nbody, 3), where
    mjData's ``xfrc`` (nbody, 6) acts. Then the acceleration stage of
    ``mj_forward`` (positions and velocities are current: forward_kinematics ran).
    """
    xfrc[:] = 0.0
    for i in range(frame_body.size):
        b = frame_body[i]
        fx, fy, fz = frame_wrench_N[i, 0], frame_wrench_N[i, 1], frame_wrench_N[i, 2]
        ax, ay, az = r_N[i, 0] - xipos[b, 0], r_N[i, 1] - xipos[b, 1], r_N[i, 2] - xipos[b, 2]
        xfrc[b, 0] += fx
        xfrc[b, 1] += fy
        xfrc[b, 2] += fz
        xfrc[b, 3] += frame_wrench_N[i, 3] + ay * fz - az * fy
        xfrc[b, 4] += frame_wrench_N[i, 4] + az * fx - ax * fz
        xfrc[b, 5] += frame_wrench_N[i, 5] + ax * fy - ay * fx
    copy_into(qfrc, tau)
    _skip(m, d, _STAGE_VEL, 1)
    copy_into(qacc, qacc_d)


@jit
def scene_dynamics(loads: tuple, m: int, d: int, frame_body: np.ndarray, r_N: np.ndarray,
                   xipos: np.ndarray, xfrc: np.ndarray, qfrc: np.ndarray, qacc_d: np.ndarray,
                   qacc: np.ndarray) -> None:
    """``MultibodyBackend.scene_dynamics`` in one call:
    ``mbsim.compiled.scene_kernels.assemble_loads(*loads)``, then :func:`forward_dynamics` under
    the generalized forces and frame wrenches it filled (``loads.tau``, ``frame_wrench``);
    ``loads``: the fields of a :class:`~mbsim.compiled.layouts.Loads` as a plain tuple."""
    _forces_part(Loads(*loads), (m, d, frame_body, r_N, xipos, xfrc, qfrc, qacc_d, qacc))


@jit
def solve_m(m: int, d: int, rhs: np.ndarray, out: np.ndarray, n: int) -> None:
    """out[:n] = rows of M^-1 rhs[:n] (both (>= n, nv)), on mjData's factorised M."""
    _solve(m, d, out.ctypes, rhs.ctypes, n)


@jit
def system_com(body_mass: np.ndarray, xipos: np.ndarray, cvel: np.ndarray,
               subtree_com: np.ndarray, root: np.ndarray, r_C: np.ndarray,
               v_C: np.ndarray) -> None:
    """System CoM position ``r_C`` (3,) = subtree_com[0] and velocity ``v_C`` (3,):
    the mass-weighted velocities of the body CoMs ``xipos`` (nbody, 3), each
    from its body's ``cvel`` about ``subtree_com[root]``; ``body_mass`` (nbody,).
    No mass at all (an empty vehicle): the origin and zero velocity, as
    ``mbsim.messages.CenterOfMassStateMsg`` defines it."""
    total, vx, vy, vz = 0.0, 0.0, 0.0, 0.0
    for b in range(body_mass.size):
        m, c = body_mass[b], subtree_com[root[b]]
        ax, ay, az = xipos[b, 0] - c[0], xipos[b, 1] - c[1], xipos[b, 2] - c[2]
        wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        vx += m * (cvel[b, 3] + wy * az - wz * ay)
        vy += m * (cvel[b, 4] + wz * ax - wx * az)
        vz += m * (cvel[b, 5] + wx * ay - wy * ax)
        total += m
    copy_into(r_C, subtree_com[0])
    if total == 0.0:  # MuJoCo's subtree_com of no mass is the origin already
        v_C[0], v_C[1], v_C[2] = 0.0, 0.0, 0.0
    else:
        v_C[0], v_C[1], v_C[2] = vx / total, vy / total, vz / total


@jit_inline
def _mass_changed(mass: tuple, stage: int) -> bool:
    """Whether a body's mass_properties_in_msg differs from the backend's values
    (``mass`` = (MassChecks, body_mass (nbody,), body_com_B (nbody, 3),
    body_inertia_C_B (nbody, 3, 3))); if so ``status[0] = stage`` and the
    caller stops: the Python path applies the change (MassInputs.apply, which
    validates it and updates the model), so that its arithmetic has one source."""
    checks, body_mass, com_B, inertia = mass
    for i in range(checks.bodies.size):
        # A MassPropertiesMsg slot: [time, mass, c_B (3), I_B (9)].
        p, b = _floats_at(checks.sources[i], 14), checks.bodies[i]
        same = p[1] == body_mass[b]
        for k in range(3):
            same = same and p[2 + k] == com_B[b, k]
        for k in range(9):
            same = same and p[5 + k] == inertia[b, k // 3, k % 3]
        if not same:
            checks.status[0] = stage
            return True
    return False


@jit_inline
def _mass_slots(checks: tuple, restore: bool) -> None:
    """The mass inputs' message slots saved into ``checks.saved``, or restored
    from it: an interval stopped by a mass change hands the Python path the
    messages as they were at its start (the dynamics-task program of a later
    stage may have written them), which the Python path then reads first."""
    for i in range(checks.bodies.size):
        p = _floats_at(checks.sources[i], 14)
        for k in range(14):
            if restore:
                p[k] = checks.saved[i, k]
            else:
                checks.saved[i, k] = p[k]


@jit_inline
def _kinematics_part(kin: tuple, t: float) -> None:
    """The kinematics of an evaluation: with ``galilean`` the shift to the co-moving
    origin, the state into mjData, :func:`forward_kinematics` and the frame and joint
    messages; ``kin`` = (galilean, shift, m, d, qpos, qvel, xpos, xmat, cvel,
    subtree_com, frame_body, frame_root, frame_pos_F_B, frame_dcm_BF, publish).
    :func:`_evaluate_stage` composes it with :func:`_dynamics_part` at each stage."""
    galilean, shift, m, d, qpos, qvel, xpos, xmat, cvel, com, body, root, pos, dcm, pub = kin
    if galilean:
        q, v, free_pos, free_vel, q_shifted, v_shifted, origin, origin_v = shift
        shift_to_origin(q, v, free_pos, free_vel, q_shifted, v_shifted, origin, origin_v)
        copy_into(qpos, q_shifted)
        copy_into(qvel, v_shifted)
    else:
        copy_into(qpos, shift.q)
        copy_into(qvel, shift.v)
    forward_kinematics(m, d, xpos, xmat, cvel, com, body, root, pos, dcm, pub.r_N, pub.dcm_NF,
                       pub.v_N, pub.omega_F)
    publish_kinematics_of(pub, t)


@jit_inline
def _forces_part(loads: tuple, dyn: tuple) -> None:
    """:func:`scene_dynamics` ``(loads, *dyn)``: the loads assembled
    (``assemble_loads``), then :func:`forward_dynamics` under them."""
    assemble_loads(*loads)
    forward_dynamics(dyn[0], dyn[1], loads.tau, loads.frame_wrench, dyn[2], dyn[3], dyn[4],
                     dyn[5], dyn[6], dyn[7], dyn[8])


@jit_inline
def _dynamics_part(program: tuple, loads: tuple, dyn: tuple, cons: tuple, mass: tuple,
                   v: np.ndarray, ydot: np.ndarray, t: float) -> float:
    """The dynamics-task program (``program``: run_program's arguments with n),
    :func:`scene_dynamics` ``(loads, *dyn)``, then the joint locks and stops in
    contact (``cons`` = (active, the rows of ``mbsim.compiled.scene_kernels.constraint_rows``,
    its buffers, a (rows, nv) work array for M^-1 rows, the force arguments of
    ``mbsim.compiled.scene_kernels.solve_constraints``), as ``JointConstraints.apply``),
    then ydot = [v, qacc]; returns the non-finite checksum (NaN, doing nothing
    more, when the program changed a mass input: :func:`_mass_changed`)."""
    g = program
    run_program(g[0], g[1], g[2], g[3], g[4], g[5], 0, g[6], t)
    if _mass_changed(mass, MASS_CHANGED_AFTER):
        return math.nan
    _forces_part(loads, dyn)
    m, d, qacc = dyn[0], dyn[1], dyn[8]
    active, rows, bufs, minv, tail = cons
    if active:
        n = constraint_rows(rows.lock_v, rows.presc_v, rows.presc_starts, rows.lim_v,
                            rows.contact, tail.arena, bufs.dofs, bufs.target, bufs.sign,
                            bufs.unit)
        if n:
            _solve(m, d, minv.ctypes, bufs.unit.ctypes, n)
        # (n = 0 zeroes the constraint forces; minv is not read then.)
        solve_constraints(minv, bufs.unit, n, bufs.dofs, bufs.target, bufs.sign, qacc,
                          tail.force, tail.arena, tail.joint_v, tail.force_starts,
                          tail.force_times, t)
    return finish_scene_derivative(v, qacc, ydot)


@structref.register
class SceneBundleType(types.StructRef):
    """Numba type of :class:`SceneBundle`."""

    def preprocess_fields(self, fields: tuple) -> tuple:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class SceneBundle(structref.StructRefProxy):
    """The ~90 arrays of a fixed-step interval, passed as one object.

    Why: numba unboxes every array argument of a call (~0.08 us each, ~9 us
    for a scene's tuples); a structref is unboxed once (~0.3 us). The fields
    are borrowed views (:mod:`mbsim.compiled.borrow`) of the scene's,
    backend's and integrator's arrays, which the proxy's ``keep_alive``
    holds, so the bundle sees their values; rebuild it when any of them is
    reallocated.
    Fields: kin (as :func:`scene_kinematics`), program, loads, dyn, cons (as
    :func:`_dynamics_part`), v, ydot, state, rk (as :func:`propagate_rk`), com (as
    :func:`publish_bundle`), mass (as :func:`_mass_changed`).
    """


structref.define_boxing(SceneBundleType, SceneBundle)


@jit
def _new_scene_bundle(typ: types.TypeRef, kin: tuple, program: tuple, loads: tuple,
                      dyn: tuple, v: np.ndarray, ydot: np.ndarray, state: np.ndarray,
                      rk: RkArrays, com: tuple, cons: tuple, mass: tuple) -> SceneBundle:
    b = structref.new(typ)
    # The program's arrays stay owned: run_program then compiles once, for these
    # and for the tasks' programs that Python and run_ticks pass (seven arrays:
    # their reference counts cost ~30 ns a stage).
    b.kin, b.program, b.loads, b.dyn = borrowed(kin), program, borrowed(loads), borrowed(dyn)
    b.v, b.ydot, b.state, b.rk = borrowed(v), borrowed(ydot), borrowed(state), rk
    b.com = borrowed(com)
    b.cons, b.mass = borrowed(cons), borrowed(mass)
    return b


_BUNDLE_FIELDS = ("kin", "program", "loads", "dyn", "v", "ydot", "state", "rk", "com", "cons",
                  "mass")


def scene_bundle(*values: object) -> SceneBundle:
    """A :class:`SceneBundle` of the values of its fields, in their order."""
    typ = SceneBundleType(fields=[(n, typeof(v) if n == "program" else borrowed_type(typeof(v)))
                                  for n, v in zip(_BUNDLE_FIELDS, values, strict=True)])
    bundle = _new_scene_bundle(typ, *values)
    bundle.keep_alive = values  # its arrays are borrowed (mbsim.compiled.borrow)
    return bundle


@jit
def propagate_bundle(b: SceneBundle, y: np.ndarray, t0: float, h: float, n_steps: int,
                     current: bool) -> int:
    """:func:`propagate_rk` with its arguments from the bundle ``b`` (``current``
    from Python: typed bool, as in run_ticks, one compilation for both)."""
    return propagate_rk(y, t0, h, n_steps, b.rk, b.state, b.kin, b.program, b.loads, b.dyn,
                        b.cons, b.mass, b.v, b.ydot, current)


@jit
def publish_bundle(b: SceneBundle, t: float) -> None:
    """A tick's outputs but the mass matrix: :func:`scene_kinematics` ``(*b.kin, t)``,
    then the system CoM into the CenterOfMassStateMsg slot ``com[-1]`` (8,)
    ([time, mass, r_CN_N, v_CN_N]) with ``b.com`` = (body_mass, xipos, cvel,
    subtree_com, body_root, r_C, v_C (3,) work, origin, origin_v (3,), total
    mass (1,), slot); see :func:`system_com`. Nothing when a mass input
    changed (:func:`_mass_changed`)."""
    if not _mass_changed(b.mass, MASS_CHANGED_BEFORE):
        _publish_part(b.kin, b.com, t)


@jit_inline
def _publish_part(kin: tuple, com: tuple, t: float) -> None:
    _kinematics_part(kin, t)
    body_mass, xipos, cvel, subtree_com, root, r_C, v_C, origin, origin_v, total, slot = com
    system_com(body_mass, xipos, cvel, subtree_com, root, r_C, v_C)
    write_com_slot(r_C, v_C, origin, origin_v, total, slot, t)


@jit
def derivative_bundle(b: SceneBundle, t: float) -> float:
    """One whole scene evaluation at the state the ``b.kin`` views hold: the
    kinematics, the dynamics-task program, the dynamics and constraints
    (:func:`_dynamics_part`); returns the non-finite checksum (NaN when a mass
    input changed: :func:`_mass_changed`)."""
    if _mass_changed(b.mass, MASS_CHANGED_BEFORE):
        return math.nan
    _kinematics_part(b.kin, t)
    return _dynamics_part(b.program, b.loads, b.dyn, b.cons, b.mass, b.v, b.ydot, t)


@jit
def before_models_bundle(b: SceneBundle, t: float) -> None:
    """The kinematics part of :func:`derivative_bundle` (Python models run next);
    nothing when a mass input changed (after_models_bundle then says so)."""
    if not _mass_changed(b.mass, MASS_CHANGED_BEFORE):
        _kinematics_part(b.kin, t)


@jit
def after_models_bundle(b: SceneBundle, t: float) -> float:
    """The dynamics part of :func:`derivative_bundle`; returns the checksum (NaN
    when before_models_bundle or the Python models found a mass input changed)."""
    if b.mass[0].status[0]:
        return math.nan
    return _dynamics_part(b.program, b.loads, b.dyn, b.cons, b.mass, b.v, b.ydot, t)


@jit
def propagate_rk(y: np.ndarray, t0: float, h: float, n_steps: int, rk: RkArrays,
                 state: np.ndarray, kin: tuple, program: tuple, loads: tuple, dyn: tuple,
                 cons: tuple, mass: tuple, v: np.ndarray, ydot: np.ndarray,
                 current: bool) -> int:
    """``n_steps`` explicit Runge-Kutta steps of size ``h`` from ``(t0, y)``, in
    place: ``mbsim.compiled.scene_kernels.rk_steps`` with the method's arrays
    ``rk``, each evaluation :func:`_evaluate_stage`'s at ``state`` (the scene's state
    vector, which ``kin`` views). With ``current``, the kinematics at ``(t0,
    y)`` were published already (a tick's outputs) and the first evaluation
    reuses them. Returns -1, or the number of evaluations done when one was
    non-finite (its state left in ``state``): the caller diagnoses it; or when
    one found a mass input changed (``mass``: :func:`_mass_changed`, which sets
    its status; the inputs' messages restored to their values at ``t0``): the
    caller takes the steps in Python from ``(t0, y)`` as they were.
    """
    checks = mass[0]
    if checks.bodies.size:
        _mass_slots(checks, False)
    # The stages are taken in the scene's state itself.
    done = rk_steps(_evaluate_stage, (kin, program, loads, dyn, cons, mass, v, ydot), y, t0, h,
                    n_steps, rk, rk.K, state, current)
    if done >= 0 and checks.status[0]:
        _mass_slots(checks, True)
    return done


@jit_inline
def _evaluate_stage(ctx: tuple, state: np.ndarray, t: float, k_out: np.ndarray,
                    current: bool) -> float:
    """A Runge-Kutta stage's evaluation for ``mbsim.compiled.scene_kernels.rk_steps``:
    :func:`derivative_bundle` at the stage state, in the scene's ``state``, into
    ``k_out``; with ``current`` its kinematics were published already (a tick's)."""
    kin, program, loads, dyn, cons, mass, v, ydot = ctx
    if _mass_changed(mass, MASS_CHANGED_BEFORE):
        return math.nan
    if not current:
        _kinematics_part(kin, t)
    checksum = _dynamics_part(program, loads, dyn, cons, mass, v, ydot, t)
    copy_into(k_out, ydot)
    return checksum


@jit
def run_ticks(b: SceneBundle, y: np.ndarray, max_step: float, M: np.ndarray,
              M_slot: np.ndarray, scene_ns: int, until_ns: int, periods: np.ndarray,
              ticks: np.ndarray, firsts: np.ndarray, stops: np.ndarray, tasks: tuple) -> tuple:
    """``mbsim.simulation.Simulation.run`` for one scene and fully compiled tasks.

    Tick by tick up to ``until_ns`` (integer ns), exactly as the Python loop
    does: the next tick t = min(tick_ns(ticks, periods)) (``periods`` (k,) in
    s); the scene propagated from
    ``scene_ns`` to t in equal fixed steps of at most ``max_step`` (s; <= 0:
    one) (``mbsim.integrators.Integrator.propagate``, with ``y`` (ny,) its
    work copy of the state ``b.state``), its outputs published (kinematics,
    CoM, the mass matrix ``M`` (nv, nv) with its message slot ``M_slot``) and
    its dynamics-task program run; then each task k due at t, in order:
    ``run_program(*tasks, firsts[k], stops[k], t)``, ``ticks[k] += 1``.

    Returns (status, scene_ns, evaluations, steps): status 0 when done;
    MASS_CHANGED_AT_TICK or _IN_INTERVAL when a mass input changed (``b.mass``,
    see :func:`_mass_changed`): the scene is left at the tick ``scene_ns``,
    for the Python path to go on from; else a non-finite evaluation stopped
    it after ``status`` evaluations of the interval ending at the next tick
    (its state left in ``b.state``).
    """
    # Every field read once: reading a structref's tuple field reference-counts
    # each of its arrays, ~2 us a tick if done per call.
    kin, p, loads, dyn, cons, com = b.kin, b.program, b.loads, b.dyn, b.cons, b.com
    rk, state, v, ydot, mass = b.rk, b.state, b.v, b.ydot, b.mass
    checks = mass[0]
    checks_mass = checks.bodies.size > 0
    s = rk.B.size
    m, d = kin[2], kin[3]
    n_eval, n_steps = 0, 0
    # Between ticks only the tasks' programs run: they write messages, never the
    # scene's state, so the kinematics published at a tick are those of the
    # next interval's first evaluation. Not so before the first interval: the
    # state may have been set, or a stage evaluated, since the last tick.
    # (False, as a comparison: typed bool, not the literal False, which would
    # compile propagate_rk a second time, ~6 s.)
    current = scene_ns < 0
    while True:
        t_ns = next_tick_ns(ticks, periods)
        if t_ns > until_ns:
            return 0, scene_ns, n_eval, n_steps
        t = t_ns / 1000000000
        if t_ns != scene_ns:
            t0 = scene_ns / 1000000000
            interval = t - t0
            n = fixed_substeps(interval, max_step)
            if checks_mass:
                if _mass_changed(mass, MASS_CHANGED_BEFORE):
                    return MASS_CHANGED_AT_TICK, scene_ns, n_eval, n_steps
                copy_into(checks.y_start, state)
            copy_into(y, state)
            done = propagate_rk(y, t0, interval / n, n, rk, state, kin, p, loads, dyn, cons,
                                mass, v, ydot, current)
            if done >= 0:
                if checks.status[0]:  # (its evaluations are not counted: Python redoes them)
                    copy_into(state, checks.y_start)
                    return MASS_CHANGED_IN_INTERVAL, scene_ns, n_eval, n_steps
                return done, scene_ns, n_eval + done, n_steps
            n_eval += n * s
            n_steps += n
            copy_into(state, y)
            scene_ns = t_ns
            _publish_part(kin, com, t)
            current = True
            _full_m(m, d, M.ctypes)
            M_slot[0] = t
            run_program(p[0], p[1], p[2], p[3], p[4], p[5], 0, p[6], t)
        run_due_tasks(tasks, firsts, stops, ticks, periods, t_ns, t)
