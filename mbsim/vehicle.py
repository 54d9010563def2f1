"""Vehicle descriptions: MJCF files compiled by MuJoCo, read once into numpy tables.

MuJoCo's XML compiler is the one parser of vehicle files in mbsim. It resolves
defaults, ``<compiler angle>``, frame orientations (``euler``, ``axisangle``,
``xyaxes``, ...) and infers masses and inertias from geoms and densities. Every
backend, including the Pinocchio one, is built from the compiled model, so all
of them see the same tree and the same inertias.

:func:`load_mjcf` compiles a file or string; :class:`VehicleDescription` holds
the compiled model and the tables mbsim's effect models need (joints, sites,
actuators, equalities), in compiled units (radians, metres, kg).
"""

from __future__ import annotations

import difflib
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mbsim.errors import VehicleFileError, VehicleFileNotFoundError, unknown_name

__all__ = [
    "compile_spec",
    "load_mjcf",
    "load_vehicle",
    "VehicleDescription",
    "BodyTable",
    "JointTable",
    "SiteTable",
    "ActuatorTable",
    "EqualityTable",
    "JointLayout",
    "joint_layout",
    "explicit_gravity",
]

_JOINT_TYPES = {
    int(mujoco.mjtJoint.mjJNT_FREE): "free",
    int(mujoco.mjtJoint.mjJNT_BALL): "ball",
    int(mujoco.mjtJoint.mjJNT_HINGE): "hinge",
    int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
}
_TRANSMISSIONS = {
    int(mujoco.mjtTrn.mjTRN_JOINT): "joint",
    int(mujoco.mjtTrn.mjTRN_JOINTINPARENT): "jointinparent",
    int(mujoco.mjtTrn.mjTRN_SITE): "site",
    int(mujoco.mjtTrn.mjTRN_BODY): "body",
    int(mujoco.mjtTrn.mjTRN_TENDON): "tendon",
    int(mujoco.mjtTrn.mjTRN_SLIDERCRANK): "slidercrank",
}
_EQUALITIES = {
    int(mujoco.mjtEq.mjEQ_CONNECT): "connect",
    int(mujoco.mjtEq.mjEQ_WELD): "weld",
    int(mujoco.mjtEq.mjEQ_JOINT): "joint",
    int(mujoco.mjtEq.mjEQ_TENDON): "tendon",
}


def load_mjcf(source: str | os.PathLike, *, is_string: bool = False) -> mujoco.MjModel:
    """Compile an MJCF vehicle description with MuJoCo.

    ``source`` is a file path, or the XML text itself (str or UTF-8 bytes) when
    ``is_string`` is true. Raises VehicleFileNotFoundError (a VehicleFileError
    and a FileNotFoundError) for a missing file and VehicleFileError (carrying
    MuJoCo's message, which names the element and line) for empty or invalid XML.
    No body is compiled as 'simple', so backends can change mass properties.
    """
    if is_string:
        origin = "<string>"
        if isinstance(source, (bytes, bytearray)):
            try:
                source = bytes(source).decode("utf-8")
            except UnicodeDecodeError as exc:
                raise VehicleFileError(f"{origin}: the XML text is not UTF-8 ({exc})") from None
        if not isinstance(source, str):
            raise VehicleFileError(
                f"{origin}: expected the XML text as a str, got {type(source).__name__}")
        if not source.strip():
            raise VehicleFileError(f"{origin}: the XML text is empty")
    else:
        if not isinstance(source, (str, os.PathLike)):
            raise VehicleFileError(
                f"expected a vehicle file path (str or os.PathLike), got {type(source).__name__}")
        origin = os.fspath(source)
        if not Path(origin).is_file():
            what = "is a directory, not a file" if Path(origin).is_dir() else "not found"
            raise VehicleFileNotFoundError(f"vehicle file {what}: {origin!r}")
    try:
        if is_string:
            spec = mujoco.MjSpec.from_string(str(source))
        else:
            spec = mujoco.MjSpec.from_file(origin)
        return compile_spec(spec)
    except ValueError as exc:
        raise VehicleFileError(f"{origin}: {str(exc).strip()}") from None


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile an MJCF spec as mbsim needs it: no body is 'simple'.

    MuJoCo's 'simple' bodies get a diagonal, fixed-sparsity mass-matrix block
    that no runtime change of their CoM or inertia axes can enter. Raises
    MuJoCo's ValueError for an invalid model.
    """
    for body in spec.bodies:
        body.simple = 0
    return spec.compile()


# Compiled quantities mbsim and its backends use, by the kind of element they belong to.
# MuJoCo accepts 'nan' and 'inf' in attributes (with a warning on stdout); a vehicle
# carrying them would only fail later, as a non-finite derivative, far from the cause.
_FINITE_CHECKS = (
    (mujoco.mjtObj.mjOBJ_BODY, "body", ("body_pos", "body_quat", "body_ipos", "body_iquat",
                                        "body_mass", "body_inertia")),
    (mujoco.mjtObj.mjOBJ_JOINT, "joint", ("jnt_pos", "jnt_axis", "jnt_range", "jnt_stiffness")),
    (mujoco.mjtObj.mjOBJ_SITE, "site", ("site_pos", "site_quat")),
    (mujoco.mjtObj.mjOBJ_ACTUATOR, "actuator", ("actuator_gear", "actuator_ctrlrange")),
)


def _check_finite(m: mujoco.MjModel, source: str) -> None:
    """Raise VehicleFileError naming the first element with a NaN or infinite number."""
    for obj, kind, attrs in _FINITE_CHECKS:
        for attr in attrs:
            values = np.asarray(getattr(m, attr))
            if values.size == 0:
                continue
            bad = np.flatnonzero(~np.all(np.isfinite(values.reshape(len(values), -1)), axis=1))
            if len(bad):
                i = int(bad[0])
                name = mujoco.mj_id2name(m, obj, i) or f"#{i}"
                raise VehicleFileError(
                    f"{source}: {kind} {name!r} has a non-finite {attr.split('_', 1)[1]} "
                    f"{values[i].tolist()}; check the file's numbers (nan, inf, overflow)")
    for attr, what in (("dof_damping", "damping"), ("dof_armature", "armature"),
                       ("qpos0", "reference configuration (joint ref)")):
        values = np.asarray(getattr(m, attr))
        if not np.all(np.isfinite(values)):
            raise VehicleFileError(f"{source}: non-finite joint {what} {values.tolist()}; "
                                   "check the file's numbers (nan, inf, overflow)")


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.flags.writeable = False
    return a


def _names(m: mujoco.MjModel, obj: mujoco.mjtObj, n: int) -> tuple[str, ...]:
    return tuple(mujoco.mj_id2name(m, obj, i) or "" for i in range(n))


def _plain_motors(m: mujoco.MjModel) -> np.ndarray:
    """(nu,) bool: the actuators that are a plain ``<motor>`` (force = gear * ctrl)."""
    return ((m.actuator_dyntype == mujoco.mjtDyn.mjDYN_NONE)
            & (m.actuator_gaintype == mujoco.mjtGain.mjGAIN_FIXED)
            & (m.actuator_gainprm[:, 0] == 1.0)
            & (m.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE))


@dataclass(frozen=True, eq=False)
class BodyTable:
    """Bodies, indexed by MuJoCo body id (0 is the world body). nb = nbody."""

    names: tuple[str, ...]
    parent: np.ndarray  #: (nb,) int, parent body id (world's parent is itself, 0)
    root: np.ndarray  #: (nb,) int, id of the child of the world that heads the body's tree
    pos: np.ndarray  #: (nb, 3) origin in the parent frame at qpos0
    quat: np.ndarray  #: (nb, 4) w, x, y, z rotating body vectors into the parent frame
    mass: np.ndarray  #: (nb,) kg
    com: np.ndarray  #: (nb, 3) centre of mass in the body frame (MuJoCo body_ipos)
    inertia: np.ndarray  #: (nb, 3, 3) inertia about the CoM in body axes, kg m^2
    joints: tuple[tuple[int, ...], ...]  #: joint ids of each body, in kinematic order


@dataclass(frozen=True, eq=False)
class JointTable:
    """Joints, indexed by MuJoCo joint id. Vectors are in the body frame."""

    names: tuple[str, ...]
    type: tuple[str, ...]  #: 'free' | 'ball' | 'hinge' | 'slide'
    body: np.ndarray  #: (nj,) int
    qpos_adr: np.ndarray  #: (nj,) int, first index in q
    dof_adr: np.ndarray  #: (nj,) int, first index in v
    axis: np.ndarray  #: (nj, 3) unit axis of hinges and slides
    anchor: np.ndarray  #: (nj, 3) point the joint rotates about
    limited: np.ndarray  #: (nj,) bool
    range: np.ndarray  #: (nj, 2) rad or m (hinge, slide); max angle in rad (ball)
    damping: np.ndarray  #: (nj,) N m s/rad or N s/m, per dof of the joint
    armature: np.ndarray  #: (nj,) kg m^2 or kg, added to the mass matrix diagonal
    stiffness: np.ndarray  #: (nj,) N m/rad or N/m
    springref: np.ndarray  #: (nj,) spring rest position (hinge, slide; 0 otherwise)


@dataclass(frozen=True, eq=False)
class SiteTable:
    """Sites, indexed by MuJoCo site id."""

    names: tuple[str, ...]
    body: np.ndarray  #: (ns,) int
    pos: np.ndarray  #: (ns, 3) in the body frame
    quat: np.ndarray  #: (ns, 4) w, x, y, z rotating site vectors into the body frame


@dataclass(frozen=True, eq=False)
class ActuatorTable:
    """Actuators, indexed by MuJoCo actuator id (applied by mbsim, not the backend)."""

    names: tuple[str, ...]
    transmission: tuple[str, ...]  #: 'joint' | 'site' (others: 'tendon', 'body', ...)
    target: np.ndarray  #: (na,) int, joint id or site id
    refsite: np.ndarray  #: (na,) int, reference site of site transmissions, -1 if none
    gear: np.ndarray  #: (na, 6) joint: gear[0]; site: [force, torque] in the site frame
    ctrl_limited: np.ndarray  #: (na,) bool
    ctrl_range: np.ndarray  #: (na, 2)
    #: (na,) bool, a plain ``<motor>``: force = gear * ctrl, no activation
    #: dynamics, no bias (the only kind mbsim applies)
    motor: np.ndarray


@dataclass(frozen=True, eq=False)
class EqualityTable:
    """Equality constraints, indexed by MuJoCo equality id (applied by mbsim)."""

    names: tuple[str, ...]
    type: tuple[str, ...]  #: 'connect' | 'weld' | 'joint' | 'tendon' | other MuJoCo types
    obj1: np.ndarray  #: (ne,) int, body/site/joint id per type
    obj2: np.ndarray  #: (ne,) int, 0 (world) for connect/weld to the world, -1 for one-joint locks
    active: np.ndarray  #: (ne,) bool, initial activation
    data: np.ndarray  #: (ne, mjNEQDATA) MuJoCo's eq_data


@dataclass(frozen=True, eq=False)
class VehicleDescription:
    """A compiled vehicle and its tables.

    Build it with :meth:`from_model` or :func:`load_vehicle`.
    """

    mj_model: mujoco.MjModel  #: the compiled model; backends copy it before editing
    source: str  #: file path, or '<string>'
    bodies: BodyTable
    joints: JointTable
    sites: SiteTable
    actuators: ActuatorTable
    equalities: EqualityTable
    option_gravity: np.ndarray  #: (3,) the file's <option gravity>, m/s^2
    qpos0: np.ndarray  #: (nq,) reference configuration (hinge/slide 'ref', body poses)
    #: The MJCF text of a vehicle composed in memory (mbsim.composition); '' when
    #: ``source`` is the one file (or string) it was compiled from.
    composed_mjcf: str = ""

    @property
    def nq(self) -> int:
        return int(self.mj_model.nq)

    @property
    def nv(self) -> int:
        return int(self.mj_model.nv)

    @property
    def nbody(self) -> int:
        return int(self.mj_model.nbody)

    @classmethod
    def from_model(cls, m: mujoco.MjModel, source: str = "<model>") -> VehicleDescription:
        """Read the tables of a compiled model; VehicleFileError if a number is not finite."""
        _check_finite(m, source)
        obj = mujoco.mjtObj
        rot = np.empty(9)
        inertia = np.empty((m.nbody, 3, 3))
        for b in range(m.nbody):
            mujoco.mju_quat2Mat(rot, m.body_iquat[b])
            r = rot.reshape(3, 3)
            inertia[b] = (r * m.body_inertia[b]) @ r.T
        jtypes = tuple(_JOINT_TYPES[int(t)] for t in m.jnt_type)
        scalar = np.array([t in ("hinge", "slide") for t in jtypes])
        springref = np.where(scalar, m.qpos_spring[m.jnt_qposadr], 0.0)
        bodies = BodyTable(
            names=_names(m, obj.mjOBJ_BODY, m.nbody),
            parent=_frozen(m.body_parentid),
            root=_frozen(m.body_rootid),
            pos=_frozen(m.body_pos),
            quat=_frozen(m.body_quat),
            mass=_frozen(m.body_mass),
            com=_frozen(m.body_ipos),
            inertia=_frozen(inertia),
            joints=tuple(
                tuple(range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]))
                for b in range(m.nbody)
            ),
        )
        joints = JointTable(
            names=_names(m, obj.mjOBJ_JOINT, m.njnt),
            type=jtypes,
            body=_frozen(m.jnt_bodyid),
            qpos_adr=_frozen(m.jnt_qposadr),
            dof_adr=_frozen(m.jnt_dofadr),
            axis=_frozen(m.jnt_axis),
            anchor=_frozen(m.jnt_pos),
            limited=_frozen(m.jnt_limited.astype(bool)),
            range=_frozen(m.jnt_range),
            damping=_frozen(m.dof_damping[m.jnt_dofadr]),
            armature=_frozen(m.dof_armature[m.jnt_dofadr]),
            stiffness=_frozen(m.jnt_stiffness),
            springref=_frozen(springref),
        )
        sites = SiteTable(
            names=_names(m, obj.mjOBJ_SITE, m.nsite),
            body=_frozen(m.site_bodyid),
            pos=_frozen(m.site_pos),
            quat=_frozen(m.site_quat),
        )
        site_trn = m.actuator_trntype == mujoco.mjtTrn.mjTRN_SITE
        actuators = ActuatorTable(
            names=_names(m, obj.mjOBJ_ACTUATOR, m.nu),
            transmission=tuple(_TRANSMISSIONS.get(int(t), f"mjtTrn({t})")
                               for t in m.actuator_trntype),
            target=_frozen(m.actuator_trnid[:, 0]),
            refsite=_frozen(np.where(site_trn, m.actuator_trnid[:, 1], -1)),
            gear=_frozen(m.actuator_gear),
            ctrl_limited=_frozen(m.actuator_ctrllimited.astype(bool)),
            ctrl_range=_frozen(m.actuator_ctrlrange),
            motor=_frozen(_plain_motors(m)),
        )
        equalities = EqualityTable(
            names=_names(m, obj.mjOBJ_EQUALITY, m.neq),
            type=tuple(_EQUALITIES.get(int(t), f"mjtEq({t})") for t in m.eq_type),
            obj1=_frozen(m.eq_obj1id),
            obj2=_frozen(m.eq_obj2id),
            active=_frozen(m.eq_active0.astype(bool)),
            data=_frozen(m.eq_data),
        )
        return cls(
            mj_model=m,
            source=source,
            bodies=bodies,
            joints=joints,
            sites=sites,
            actuators=actuators,
            equalities=equalities,
            option_gravity=_frozen(m.opt.gravity),
            qpos0=_frozen(m.qpos0),
        )

    def _table(self, kind: str) -> tuple[str, ...]:
        tables: dict[str, BodyTable | JointTable | SiteTable | ActuatorTable | EqualityTable] = {
            "body": self.bodies,
            "joint": self.joints,
            "site": self.sites,
            "actuator": self.actuators,
            "equality": self.equalities,
        }
        if kind not in tables:
            raise ValueError(f"unknown kind {kind!r}; use one of {', '.join(tables)}")
        return tables[kind].names

    def names_close_to(self, kind: str, name: str) -> list[str]:
        """Existing names of ``kind`` close to ``name``.

        ``kind`` is 'body', 'joint', 'site', 'actuator' or 'equality'.
        """
        return difflib.get_close_matches(name, [n for n in self._table(kind) if n], n=5, cutoff=0.4)

    def index(self, kind: str, name: str) -> int:
        """The id of the ``kind`` called ``name``; UnknownNameError lists close names."""
        names = self._table(kind)
        try:
            return names.index(name)
        except ValueError:
            raise unknown_name(kind, name, [n for n in names if n]) from None


def load_vehicle(source: str | os.PathLike, *, is_string: bool = False) -> VehicleDescription:
    """Compile an MJCF description (see :func:`load_mjcf`) and read its tables."""
    m = load_mjcf(source, is_string=is_string)
    return VehicleDescription.from_model(m, "<string>" if is_string else str(source))


def explicit_gravity(source: str | os.PathLike, is_string: bool) -> np.ndarray | None:
    """The ``<option gravity>`` written in the file, or None when it is not written.

    MuJoCo's compiled model cannot tell an explicit gravity from its default
    (0, 0, -9.81), and a spacecraft file that never mentions gravity should not
    warn; hence this look at the text itself.
    """
    try:
        text = source if is_string else open(source, encoding="utf-8", errors="replace").read()
    except OSError:
        return None
    for match in re.finditer(r"<option\b[^>]*>", str(text)):
        g = re.search(r"\bgravity\s*=\s*[\"']([^\"']*)[\"']", match.group(0))
        if g:
            try:
                return np.array([float(x) for x in g.group(1).split()])
            except ValueError:
                return None
    return None


@dataclass(frozen=True, eq=False)
class JointLayout:
    """What the scene reads from the joint table, in state indices.

    The state is MuJoCo's ``[qpos (nq) | qvel (nv)]``, its tangent ``[qvel-like
    (nv) | qacc-like (nv)]``: free and ball joints carry a quaternion in qpos
    and a body-frame angular velocity in qvel.
    """

    names_q: tuple[str, ...]  #: (nq,) name of each configuration component
    names_dq: tuple[str, ...]  #: (nv,) name of each configuration tangent component
    names_v: tuple[str, ...]  #: (nv,) name of each velocity component
    damping: np.ndarray  #: (nv,) passive damping per dof
    stiff_q: np.ndarray  #: (k,) int, qpos index of each stiff hinge or slide
    stiff_v: np.ndarray  #: (k,) int, its dof
    stiff_k: np.ndarray  #: (k,) its stiffness
    stiff_ref: np.ndarray  #: (k,) its spring rest position
    free_pos: np.ndarray  #: (f, 3) int, qpos indices of each free joint's translation
    free_vel: np.ndarray  #: (f, 3) int, its dofs
    #: Every moving tree hangs on a free joint and no equality ties it to the
    #: world body: the scene may shift the state to a co-moving origin.
    galilean: bool
    lim_q: np.ndarray  #: (l,) int, qpos index of each limited hinge and slide
    lim_v: np.ndarray  #: (l,) int, its dof
    lim_lo: np.ndarray  #: (l,) lower end of its range (as MuJoCo compiled it)
    lim_hi: np.ndarray  #: (l,) upper end
    #: The manifold of [q | v] (mbsim.integrators.Manifold.of): Euclidean state
    #: and tangent indices, first quaternion index and first rate dof of each
    #: free and ball joint.
    eu_y: tuple[int, ...]
    eu_t: tuple[int, ...]
    rot_q: tuple[int, ...]
    rot_v: tuple[int, ...]


def _state_names(vehicle: VehicleDescription) -> tuple[tuple[str, ...], ...]:
    """Names of the configuration (nq,), its tangent (nv,) and the velocity (nv,)
    components: a free joint by its body (``bus.r_x``, ``bus.quat_w``,
    ``bus.theta_x`` (rotation tangent), ``bus.v_x``, ``bus.omega_x``), a ball
    joint by its name (``j.quat_w``, ``j.theta_x``, ``j.omega_x``), a hinge or
    slide by its name (``j.q``, ``j.q_dot``)."""
    j, bodies = vehicle.joints, vehicle.bodies
    names_q, names_dq, names_v = [""] * vehicle.nq, [""] * vehicle.nv, [""] * vehicle.nv
    for i, kind in enumerate(j.type):
        name = j.names[i] or f"joint{i}"
        qa, da = int(j.qpos_adr[i]), int(j.dof_adr[i])
        if kind == "free":
            b = int(j.body[i])
            name = bodies.names[b] or j.names[i] or f"body{b}"
            for k, c in enumerate("xyz"):
                names_q[qa + k] = names_dq[da + k] = f"{name}.r_{c}"
                names_v[da + k] = f"{name}.v_{c}"
            da, qa = da + 3, qa + 3
        if kind in ("free", "ball"):
            for k, c in enumerate("xyz"):
                names_dq[da + k], names_v[da + k] = f"{name}.theta_{c}", f"{name}.omega_{c}"
            for k, c in enumerate("wxyz"):
                names_q[qa + k] = f"{name}.quat_{c}"
        else:
            names_q[qa] = names_dq[da] = f"{name}.q"
            names_v[da] = f"{name}.q_dot"
    return tuple(names_q), tuple(names_dq), tuple(names_v)


def _manifold(vehicle: VehicleDescription) -> tuple[tuple[int, ...], ...]:
    """(eu_y, eu_t, rot_q, rot_v) of the state [q | v] (see JointLayout)."""
    j, nq, nv = vehicle.joints, vehicle.nq, vehicle.nv
    eu_y, eu_t, rot_q, rot_v = [], [], [], []
    for i, kind in enumerate(j.type):
        qa, da = int(j.qpos_adr[i]), int(j.dof_adr[i])
        if kind == "free":
            eu_y += [qa, qa + 1, qa + 2]
            eu_t += [da, da + 1, da + 2]
            rot_q.append(qa + 3)
            rot_v.append(da + 3)
        elif kind == "ball":
            rot_q.append(qa)
            rot_v.append(da)
        else:
            eu_y.append(qa)
            eu_t.append(da)
    return (tuple(eu_y + list(range(nq, nq + nv))), tuple(eu_t + list(range(nv, 2 * nv))),
            tuple(rot_q), tuple(rot_v))


def _equality_bodies(m: mujoco.MjModel, eq_id: int) -> tuple[int, int]:
    """The two bodies a weld or connect ``eq_id`` ties (0: the world)."""
    objs = (int(m.eq_obj1id[eq_id]), int(m.eq_obj2id[eq_id]))
    if int(m.eq_objtype[eq_id]) == mujoco.mjtObj.mjOBJ_SITE:
        return int(m.site_bodyid[objs[0]]), int(m.site_bodyid[objs[1]])
    return objs


def joint_layout(vehicle: VehicleDescription) -> JointLayout:
    """The :class:`JointLayout` of ``vehicle``; warns (naming the file) about
    joint properties mbsim does not apply: stiffness and ranges of free and
    ball joints."""
    j = vehicle.joints
    damping = np.zeros(vehicle.nv)
    stiff_q, stiff_v, stiff_k, stiff_ref = [], [], [], []
    for i, kind in enumerate(j.type):
        da = int(j.dof_adr[i])
        damping[da : da + {"free": 6, "ball": 3}.get(kind, 1)] = j.damping[i]
        if kind in ("hinge", "slide") and j.stiffness[i] != 0:
            stiff_q.append(int(j.qpos_adr[i]))
            stiff_v.append(da)
            stiff_k.append(j.stiffness[i])
            stiff_ref.append(j.springref[i])
    if any(j.stiffness[i] != 0 for i, k in enumerate(j.type) if k in ("free", "ball")):
        warnings.warn(f"{vehicle.source}: stiffness on free or ball joints is not applied",
                      stacklevel=3)
    free = [i for i, k in enumerate(j.type) if k == "free"]
    roots = {int(vehicle.bodies.root[j.body[i]]) for i in range(len(j.type))}
    free_roots = {int(j.body[i]) for i in free}
    eqs = vehicle.equalities
    m = vehicle.mj_model
    to_world = any(0 in _equality_bodies(m, i) for i, kind in enumerate(eqs.type)
                   if kind in ("weld", "connect"))
    limited = [i for i, k in enumerate(j.type) if k in ("hinge", "slide") and j.limited[i]]
    if any(j.limited[i] for i, k in enumerate(j.type) if k == "ball"):
        warnings.warn(f"{vehicle.source}: ball joint ranges are not enforced", stacklevel=3)
    names_q, names_dq, names_v = _state_names(vehicle)
    eu_y, eu_t, rot_q, rot_v = _manifold(vehicle)
    return JointLayout(
        names_q=names_q,
        names_dq=names_dq,
        names_v=names_v,
        damping=damping,
        stiff_q=np.array(stiff_q, dtype=int),
        stiff_v=np.array(stiff_v, dtype=int),
        stiff_k=np.array(stiff_k),
        stiff_ref=np.array(stiff_ref),
        free_pos=np.array([[j.qpos_adr[i] + k for k in range(3)] for i in free],
                          dtype=int).reshape(-1, 3),
        free_vel=np.array([[j.dof_adr[i] + k for k in range(3)] for i in free],
                          dtype=int).reshape(-1, 3),
        galilean=bool(free) and roots <= free_roots and not to_world,
        lim_q=np.array([j.qpos_adr[i] for i in limited], dtype=int),
        lim_v=np.array([j.dof_adr[i] for i in limited], dtype=int),
        lim_lo=np.array([j.range[i][0] for i in limited]),
        lim_hi=np.array([j.range[i][1] for i in limited]),
        eu_y=eu_y,
        eu_t=eu_t,
        rot_q=rot_q,
        rot_v=rot_v,
    )
