"""Cross-validation of the backends on one vehicle, and a readable model summary.

``validate_model`` builds the MuJoCo and the Pinocchio backend from the same
file and compares them on random states. The comparison is meaningful because
the inputs are scaled to the model: generalized forces are ``M_ii * N(0, 1)``
per dof and frame wrenches ``m_body * N(0, 1)`` (forces) and
``trace(I_body) * N(0, 1)`` (torques), so every acceleration is of order one
whatever the masses (a 21600 kg hub next to 80 kg panels).

Error measures, with ``a`` the Pinocchio result and ``b`` MuJoCo's, per sample,
worst sample reported:

- relative error ``max|a - b| / max(1, max|b|)``: the max-norm error relative
  to the largest entry of the reference vector or matrix; below 1 (SI units)
  it becomes an absolute error, so rounding noise in tiny quantities cannot
  pose as a large relative error. Used for qacc, frame twists
  ``[v_N, omega_F]``, mass matrices, bias forces, the system CoM velocity
  and frame rotation matrices
  (whose entries are at most 1, so this is their absolute error);
- absolute error in metres for frame positions and the system CoM.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from mbsim.backends import get_backend_class
from mbsim.backends.base import MultibodyBackend
from mbsim.vehicle import VehicleDescription, explicit_gravity, load_vehicle

__all__ = ["validate_model", "format_report", "describe_model", "random_state",
           "validate_linearization", "format_linearization_report"]

REL_TOL = 1e-9
LIN_REL_TOL = 1e-7  # linearize's methods (central differences: ~1e-10 at best)
POS_TOL = 1e-12  # m

_RELATIVE = (
    "max_rel_err_qacc",
    "max_rel_err_frame_twist",
    "max_rel_err_frame_rot",
    "max_rel_err_mass_matrix",
    "max_rel_err_bias",
    "max_rel_err_com_vel",
)
_ABSOLUTE = ("max_abs_err_frame_pos", "max_abs_err_com")


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    if a.size == 0:
        return 0.0
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def _abs(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max()) if a.size else 0.0


def _random_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def random_state(vehicle: VehicleDescription,
                 rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random ``(q (nq,), v (nv,))``: hinges and slides uniform inside their
    range when limited (else in [-pi, pi] rad / [-1, 1] m), unit quaternions,
    free bodies within 10 m of the origin, velocities N(0, 1)."""
    q = np.array(vehicle.qpos0)
    joints = vehicle.joints
    for k, jtype in enumerate(joints.type):
        a = joints.qpos_adr[k]
        if jtype == "free":
            q[a : a + 3] = rng.uniform(-10, 10, size=3)
            q[a + 3 : a + 7] = _random_quat(rng)
        elif jtype == "ball":
            q[a : a + 4] = _random_quat(rng)
        elif joints.limited[k]:
            q[a] = rng.uniform(*joints.range[k])
        else:
            q[a] = rng.uniform(-np.pi, np.pi) if jtype == "hinge" else rng.uniform(-1, 1)
    return q, rng.normal(size=vehicle.nv)


def _test_frames(vehicle: VehicleDescription) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All sites and all body CoMs (identity rotation)."""
    nb = vehicle.nbody
    body = np.r_[vehicle.sites.body, np.arange(nb)]
    pos = np.r_[vehicle.sites.pos.reshape(-1, 3), vehicle.bodies.com]
    quat = np.r_[vehicle.sites.quat.reshape(-1, 4), np.tile([1.0, 0, 0, 0], (nb, 1))]
    return body, pos, quat


def _evaluate(backend: MultibodyBackend, q, v, tau, wrench) -> dict[str, Any]:
    backend.set_state(q, v)
    backend.forward_kinematics()
    qacc = backend.forward_dynamics(tau, wrench).copy()
    return {
        "qacc": qacc,
        "pos": backend.frame_r_N.copy(),
        "rot": backend.frame_dcm_NF.copy(),
        "twist": np.c_[backend.frame_v_N, backend.frame_omega_F],
        "M": backend.mass_matrix(),
        "bias": backend.bias_forces().copy(),
        "com": np.array(backend.system_com()),
    }


def validate_model(source: str | os.PathLike, *, samples: int = 20,
                   seed: int = 0) -> dict[str, Any]:
    """Compare the MuJoCo and Pinocchio backends on ``samples`` random states.

    Each sample draws a state (:func:`random_state`), generalized forces and
    wrenches on a random subset of the frames (all sites and body CoMs), see
    the module docstring for scaling and error measures. ``passed`` is true
    when every relative error is <= 1e-9 and every position error <= 1e-12 m.
    """
    vehicle = load_vehicle(source)
    reference = get_backend_class("mujoco")(vehicle)
    other = get_backend_class("pinocchio")(vehicle)
    body, pos, quat = _test_frames(vehicle)
    for backend in (reference, other):
        backend.set_frames(body, pos, quat)
    nf = len(body)
    mass = vehicle.bodies.mass[body]
    inertia_scale = np.trace(vehicle.bodies.inertia[body], axis1=1, axis2=2)
    rng = np.random.default_rng(seed)
    worst = dict.fromkeys(_RELATIVE + _ABSOLUTE, 0.0)
    for _ in range(samples):
        q, v = random_state(vehicle, rng)
        reference.set_state(q, v)
        reference.forward_kinematics()
        tau = np.diag(reference.mass_matrix()) * rng.normal(size=vehicle.nv)
        force = mass[:, None] * rng.normal(size=(nf, 3))  # forces first: the seeded sequence
        torque = inertia_scale[:, None] * rng.normal(size=(nf, 3))
        wrench = np.c_[force, torque]
        wrench[rng.random(nf) < 0.5] = 0.0
        a = _evaluate(other, q, v, tau, wrench)
        b = _evaluate(reference, q, v, tau, wrench)
        errors = {
            "max_rel_err_qacc": _rel(a["qacc"], b["qacc"]),
            "max_rel_err_frame_twist": _rel(a["twist"], b["twist"]),
            "max_rel_err_frame_rot": _rel(a["rot"], b["rot"]),
            "max_rel_err_mass_matrix": _rel(a["M"], b["M"]),
            "max_rel_err_bias": _rel(a["bias"], b["bias"]),
            "max_abs_err_frame_pos": _abs(a["pos"], b["pos"]),
            "max_rel_err_com_vel": _rel(a["com"][1], b["com"][1]),
            "max_abs_err_com": _abs(a["com"][0], b["com"][0]),
        }
        for key, err in errors.items():
            worst[key] = max(worst[key], err)
    passed = (all(worst[k] <= REL_TOL for k in _RELATIVE)
              and all(worst[k] <= POS_TOL for k in _ABSOLUTE))
    return {
        "model": str(source),
        "backends": [reference.name, other.name],
        "samples": samples,
        "seed": seed,
        "nq": vehicle.nq,
        "nv": vehicle.nv,
        "nbody": vehicle.nbody,
        "nframes": nf,
        **worst,
        "rel_tol": REL_TOL,
        "pos_tol_m": POS_TOL,
        "passed": bool(passed),
    }


def format_report(result: dict[str, Any]) -> str:
    """A table of :func:`validate_model`'s result."""
    lines = [
        f"model    {result['model']}",
        f"backends {' vs '.join(result['backends'])}: {result['samples']} random states "
        f"(seed {result['seed']}), "
        f"nq={result['nq']} nv={result['nv']} bodies={result['nbody']} frames={result['nframes']}",
        "",
        f"{'quantity':<26}{'worst error':>13}{'tolerance':>12}  ok",
    ]
    for key in _RELATIVE + _ABSOLUTE:
        tol = result["rel_tol"] if key in _RELATIVE else result["pos_tol_m"]
        label = key.removeprefix("max_").replace("_", " ") + (" [m]" if key in _ABSOLUTE else "")
        ok = "yes" if result[key] <= tol else "NO"
        lines.append(f"{label:<26}{result[key]:>13.3e}{tol:>12.0e}  {ok}")
    lines += ["", "PASSED" if result["passed"] else "FAILED"]
    return "\n".join(lines)


def describe_model(source: str | os.PathLike) -> str:
    """A summary of a vehicle file: bodies, joints, sites, actuators, equalities."""
    v = load_vehicle(source)
    B, J, S, A, E = v.bodies, v.joints, v.sites, v.actuators, v.equalities

    def name(names: tuple[str, ...], i: int) -> str:
        return names[i] or f"#{i}"

    # MuJoCo compiles its default gravity into every file; mbsim applies none.
    gravity = ("gravity: none applied by mbsim (add mbsim.effects.NBodyGravity to the "
               "scene's dynamics task)")
    written = explicit_gravity(source, False)
    if written is not None:
        gravity += (f"; the file's <option gravity=\"{' '.join(f'{x:g}' for x in written)}\"> "
                    "is ignored")
    out = [
        f"{v.source}: nq={v.nq} nv={v.nv}, {v.nbody - 1} bodies, total mass {B.mass.sum():.6g} kg",
        gravity,
        "",
        f"bodies{'':<20}{'parent':<20}{'mass [kg]':>12}  CoM in body frame [m]",
    ]
    for b in range(1, v.nbody):
        com = " ".join(f"{x:9.4f}" for x in B.com[b])
        out.append(f"  {name(B.names, b):<24}{name(B.names, B.parent[b]):<20}"
                   f"{B.mass[b]:>12.6g}  {com}")
    out += ["", f"joints{'':<20}{'type':<7}{'body':<20}axis / range"]
    for k in range(len(J.names)):
        jtype = J.type[k]
        detail = ""
        if jtype in ("hinge", "slide"):
            detail = "axis " + " ".join(f"{x:.4g}" for x in J.axis[k])
            unit = "rad" if jtype == "hinge" else "m"
            if J.limited[k]:
                detail += f", range [{J.range[k, 0]:.6g}, {J.range[k, 1]:.6g}] {unit}"
            else:
                detail += ", unlimited"
        if J.armature[k] or J.damping[k]:
            detail += f", armature {J.armature[k]:.4g}, damping {J.damping[k]:.4g}"
        out.append(f"  {name(J.names, k):<24}{jtype:<7}{name(B.names, J.body[k]):<20}{detail}")
    if S.names:
        out += ["", f"sites{'':<21}{'body':<20}position in body frame [m]"]
        for s in range(len(S.names)):
            pos = " ".join(f"{x:9.4f}" for x in S.pos[s])
            out.append(f"  {name(S.names, s):<24}{name(B.names, S.body[s]):<20}{pos}")
    if A.names:
        out += ["", f"actuators{'':<17}{'on':<28}gear"]
        for a in range(len(A.names)):
            kind = A.transmission[a]
            target = {"joint": J.names, "site": S.names}.get(kind)
            on = f"{kind} {name(target, A.target[a])}" if target else f"{kind} #{A.target[a]}"
            gear = " ".join(f"{x:g}" for x in A.gear[a])
            out.append(f"  {name(A.names, a):<24}{on:<28}{gear}")
    if E.names:
        out += ["", "equalities"]
        for e in range(len(E.names)):
            state = "active" if E.active[e] else "inactive"
            out.append(f"  {name(E.names, e):<24}{E.type[e]:<9}"
                       f"objects {E.obj1[e]}, {E.obj2[e]} ({state})")
    return "\n".join(out)


def _linearization_scene(vehicle_source: str | os.PathLike, backend: str) -> tuple[Any, list]:
    """A scene of the file on ``backend``, initialized, with an actuator on every
    hinge and slide, the file's motors and a force and torque at the first free
    body's CoM, every input read from a message of its own (written later)."""
    from mbsim.messages import ForceAtSiteMsg, SingleActuatorMsg, TorqueAtSiteMsg
    from mbsim.scene import Scene
    from mbsim.simulation import Simulation

    scene = Scene.from_file(vehicle_source, backend=backend)
    v = scene.vehicle
    acts = list(scene.actuators)
    for k, jtype in enumerate(v.joints.type):
        body = scene.get_body(v.bodies.names[v.joints.body[k]])
        if jtype in ("hinge", "slide"):
            joint = body.get_scalar_joint(v.joints.names[k])
            acts.append(scene.add_joint_single_actuator(f"lin_{joint.name}", joint))
    free = [k for k, t in enumerate(v.joints.type) if t == "free"]
    if free:
        body = scene.get_body(v.bodies.names[v.joints.body[free[0]]])
        acts.append(scene.add_force_torque_actuator("lin_wrench", body.get_center_of_mass()))
    for act in acts:
        for inp in act.input_messages():
            msg_type = {"actuator_in_msg": SingleActuatorMsg, "force_in_msg": ForceAtSiteMsg,
                        "torque_in_msg": TorqueAtSiteMsg}[inp.name]
            msg = msg_type(f"{act.name}.{inp.name}.source")
            msg.write(None, 0.0)
            inp.subscribe_to(msg)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 1.0)
    sim.add_model_to_task("dynamics", scene)
    sim.initialize()
    return scene, acts


def validate_linearization(source: str | os.PathLike, *, samples: int = 20,
                           seed: int = 0) -> dict[str, Any]:
    """Compare ``linearize``'s methods on ``samples`` random operating points.

    Each backend's scene of the file (:func:`_linearization_scene`) is
    linearized at the same random states (:func:`random_state`), inputs zero
    (so that the analytic method's loads are exact and the comparison is of
    the multibody derivatives), by ``method="analytic"`` and by ``"fd"``; the
    worst relative error ``max|a - b| / max(1, max|b|)`` of A and of B
    between the methods (on each backend), and between the backends' fd, is
    reported. ``passed`` when all are <= 1e-7.
    """
    vehicle = load_vehicle(source)
    scenes = {be: _linearization_scene(source, be) for be in ("mujoco", "pinocchio")}
    rng = np.random.default_rng(seed)
    keys = ("max_rel_err_A_analytic_mujoco", "max_rel_err_B_analytic_mujoco",
            "max_rel_err_A_analytic_pinocchio", "max_rel_err_B_analytic_pinocchio",
            "max_rel_err_A_fd_backends", "max_rel_err_B_fd_backends")
    worst = dict.fromkeys(keys, 0.0)
    for _ in range(samples):
        q, v = random_state(vehicle, rng)
        plants = {be: {m: scene.linearize(acts, y=np.r_[q, v], method=m)
                       for m in ("fd", "analytic")} for be, (scene, acts) in scenes.items()}
        for be, p in plants.items():
            worst[f"max_rel_err_A_analytic_{be}"] = max(
                worst[f"max_rel_err_A_analytic_{be}"], _rel(p["analytic"].A, p["fd"].A))
            worst[f"max_rel_err_B_analytic_{be}"] = max(
                worst[f"max_rel_err_B_analytic_{be}"], _rel(p["analytic"].B, p["fd"].B))
        a, b = plants["pinocchio"]["fd"], plants["mujoco"]["fd"]
        worst["max_rel_err_A_fd_backends"] = max(worst["max_rel_err_A_fd_backends"],
                                                 _rel(a.A, b.A))
        worst["max_rel_err_B_fd_backends"] = max(worst["max_rel_err_B_fd_backends"],
                                                 _rel(a.B, b.B))
    return {"model": str(source), "samples": samples, "seed": seed, "nv": vehicle.nv,
            "n_inputs": len(plants["mujoco"]["fd"].input_names), **worst,
            "rel_tol": LIN_REL_TOL, "passed": all(worst[k] <= LIN_REL_TOL for k in keys)}


def format_linearization_report(result: dict[str, Any]) -> str:
    """A table of :func:`validate_linearization`'s result."""
    lines = [f"model    {result['model']}",
             f"linearize: analytic vs fd, and fd mujoco vs pinocchio: {result['samples']} random "
             f"states, inputs zero (seed {result['seed']}), nv={result['nv']} "
             f"inputs={result['n_inputs']}", "",
             f"{'quantity':<32}{'worst error':>13}{'tolerance':>12}  ok"]
    for key, err in result.items():
        if key.startswith("max_rel_err_"):
            ok = "yes" if err <= result["rel_tol"] else "NO"
            lines.append(f"{key.removeprefix('max_rel_err_').replace('_', ' '):<32}{err:>13.3e}"
                         f"{result['rel_tol']:>12.0e}  {ok}")
    lines += ["", "PASSED" if result["passed"] else "FAILED"]
    return "\n".join(lines)
