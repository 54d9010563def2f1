"""Collision detection for :class:`~mbsim.effects.contact.CompliantContact`: the
vehicle's geoms in a private, collision-only MuJoCo model.

The vehicle's tree is flattened: every moving body that owns a colliding geom
becomes a free body of the private model, whose pose is set from the body
origin's frame message (r_BN_N, sigma_BN), and the geoms of static bodies
(the world body and bodies welded to it: a plane, a large sphere for an
asteroid's surface) are placed in the private world at their poses in the
reference configuration. ``mj_collision`` then finds the contacts. Because the
flattening loses the tree, MuJoCo's default filtering of the vehicle file is
reproduced explicitly as ``<exclude>`` pairs: two bodies never collide when
they are welded together (no joint between them), or when one is the other's
parent, neither being welded to the world (unless the file disables
``filterparent``); the file's own ``<exclude>`` and ``<pair>`` elements are
kept, and each geom keeps its ``contype``/``conaffinity`` bitmasks. The
private model has no margins: a contact is reported only where geoms overlap.

MuJoCo's soft-contact attributes (``solref``, ``solimp``, ``friction``,
``condim``, ``margin``, ``gap``, ``priority``) belong to MuJoCo's constraint
solver, which mbsim does not run: the contact law takes its parameters from
:class:`~mbsim.effects.contact.CompliantContact` instead.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from mbsim.errors import UnsupportedFeatureError
from mbsim.vehicle import VehicleDescription

__all__ = ["CollisionWorld", "geom_name"]

_G = mujoco.mjtGeom
_PRIMITIVES = (_G.mjGEOM_PLANE, _G.mjGEOM_SPHERE, _G.mjGEOM_CAPSULE, _G.mjGEOM_ELLIPSOID,
               _G.mjGEOM_CYLINDER, _G.mjGEOM_BOX)


def geom_name(m: mujoco.MjModel, g: int) -> str:
    """The name of geom ``g`` (id), or ``#id`` when it has none."""
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"


def _colliding(m: mujoco.MjModel) -> np.ndarray:
    """(ngeom,) bool: geoms that can collide with something (a bitmask set, or a <pair>)."""
    can = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
    can[m.pair_geom1] = True
    can[m.pair_geom2] = True
    return can


def _parent_filtered(m: mujoco.MjModel, b1: int, b2: int) -> bool:
    """Whether MuJoCo's default body filter excludes the bodies b1, b2 (ids)."""
    w1, w2 = int(m.body_weldid[b1]), int(m.body_weldid[b2])
    if w1 == w2:
        return True
    if m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT:
        return False
    p1 = int(m.body_weldid[m.body_parentid[w1]])
    p2 = int(m.body_weldid[m.body_parentid[w2]])
    return w1 != 0 and w2 != 0 and (w1 == p2 or w2 == p1)


class CollisionWorld:
    """The private collision model of a vehicle.

    Args:
        vehicle: The compiled vehicle (``scene.vehicle``).

    Attributes:
        bodies: The vehicle's ids of the moving bodies with colliding geoms, in
            the order of their poses in :meth:`collide` (their slots).
        geom_of: (n,) the vehicle's geom id of each geom of the private model.
        slot_of: (n,) the slot of each geom's body (-1: a static geom).
    """

    def __init__(self, vehicle: VehicleDescription) -> None:
        m = vehicle.mj_model
        self.source = vehicle.source
        colliding = np.flatnonzero(_colliding(m))
        for g in colliding:
            if int(m.geom_type[g]) not in (*_PRIMITIVES, _G.mjGEOM_MESH):
                raise UnsupportedFeatureError(
                    f"{vehicle.source}: geom {geom_name(m, int(g))!r} is a "
                    f"{_G(int(m.geom_type[g])).name[7:].lower()}; contact supports planes, "
                    "spheres, capsules, ellipsoids, cylinders, boxes and meshes (set "
                    "contype=\"0\" conaffinity=\"0\" on it to leave it out of contact)")
        static = m.body_weldid[m.geom_bodyid[colliding]] == 0
        self.bodies = np.array(sorted({int(m.geom_bodyid[g]) for g in colliding[~static]}),
                               dtype=np.int64)
        slot_of = {int(b): i for i, b in enumerate(self.bodies)}
        spec = mujoco.MjSpec()
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)
        pose = mujoco.MjData(m)
        mujoco.mj_kinematics(m, pose)  # static geoms at their reference poses
        bodies = {int(b): spec.worldbody.add_body(name=f"b{b}") for b in self.bodies}
        for body in bodies.values():
            body.add_freejoint()
        geoms, slots = [], []
        for g in colliding:
            b = int(m.geom_bodyid[g])
            if b in bodies:
                parent, pos, quat = bodies[b], m.geom_pos[g], m.geom_quat[g]
            else:
                quat = np.empty(4)
                mujoco.mju_mat2Quat(quat, pose.geom_xmat[g])
                parent, pos = spec.worldbody, pose.geom_xpos[g]
            self._add_geom(spec, m, int(g), parent, pos, quat)
            geoms.append(int(g))
            slots.append(slot_of.get(b, -1))
        self.geom_of = np.array(geoms, dtype=np.int64)
        self.slot_of = np.array(slots, dtype=np.int64)
        self._filter(spec, m, colliding)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)

    @staticmethod
    def _add_geom(spec: mujoco.MjSpec, m: mujoco.MjModel, g: int, parent: mujoco.MjsBody,
                  pos: np.ndarray, quat: np.ndarray) -> None:
        kind = int(m.geom_type[g])
        extra = {}
        if kind == _G.mjGEOM_MESH:
            i = int(m.geom_dataid[g])
            v0, nv = int(m.mesh_vertadr[i]), int(m.mesh_vertnum[i])
            f0, nf = int(m.mesh_faceadr[i]), int(m.mesh_facenum[i])
            spec.add_mesh(name=f"mesh{g}", uservert=m.mesh_vert[v0:v0 + nv].ravel().tolist(),
                          userface=m.mesh_face[f0:f0 + nf].ravel().tolist())
            extra["meshname"] = f"mesh{g}"
        parent.add_geom(name=f"g{g}", type=_G(kind), size=m.geom_size[g].copy(), pos=pos.copy(),
                        quat=quat.copy(), contype=int(m.geom_contype[g]),
                        conaffinity=int(m.geom_conaffinity[g]), margin=0.0, gap=0.0, **extra)

    def _filter(self, spec: mujoco.MjSpec, m: mujoco.MjModel, colliding: np.ndarray) -> None:
        """MuJoCo's filtering of the vehicle, as exclusions and pairs of the private model."""
        moving = [int(b) for b in self.bodies]
        excluded = {(f"b{b1}", f"b{b2}") for i, b1 in enumerate(moving) for b2 in moving[i + 1:]
                    if _parent_filtered(m, b1, b2)}
        name = {b: f"b{b}" for b in moving}
        name.update((int(b), "world") for b in np.flatnonzero(m.body_weldid == 0))
        for sig in m.exclude_signature:
            b1, b2 = int(sig) >> 16, int(sig) & 0xFFFF
            if b1 in name and b2 in name and name[b1] != name[b2]:
                excluded.add((name[b1], name[b2]))
        for n1, n2 in sorted(excluded):
            spec.add_exclude(bodyname1=n1, bodyname2=n2)
        for g1, g2 in zip(m.pair_geom1, m.pair_geom2):
            spec.add_pair(geomname1=f"g{g1}", geomname2=f"g{g2}", margin=0.0, gap=0.0)

    def why_not_colliding(self, g1: int, g2: int) -> str | None:
        """Why the vehicle's geoms g1 and g2 (ids) can never touch, or None if they can."""
        private = {int(g): i for i, g in enumerate(self.geom_of)}
        if g1 not in private or g2 not in private:
            return ("one has contype = conaffinity = 0 and is in no <pair>" if g1 != g2
                    else "a geom does not collide with itself")
        i, j = private[g1], private[g2]
        m = self.model
        if any({int(a), int(b)} == {i, j} for a, b in zip(m.pair_geom1, m.pair_geom2)):
            return None
        bi, bj = int(m.geom_bodyid[i]), int(m.geom_bodyid[j])
        if bi == bj:
            return "both are static" if bi == 0 else "they are on one body"
        if ((bi << 16) + bj) in m.exclude_signature or ((bj << 16) + bi) in m.exclude_signature:
            return ("their bodies are welded together, parent and child, or excluded by an "
                    "<exclude> of the file")
        if not (m.geom_contype[i] & m.geom_conaffinity[j]
                or m.geom_contype[j] & m.geom_conaffinity[i]):
            return "their contype/conaffinity bitmasks do not match, and no <pair> names them"
        return None

    def collide(self) -> tuple[np.ndarray, Any]:
        """Find the contacts at the poses in ``data.qpos`` (set by
        ``contact_kernels.pose_bodies``).

        Returns:
            ``(R_NB, contacts)``: the bodies' [NB] (nb, 3, 3), and MuJoCo's
            contact list (``geom``, ``pos`` m, ``frame``, ``dist`` m; overlap
            where dist < 0), both views into the private data.
        """
        d = self.data
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        return d.xmat[1:].reshape(-1, 3, 3), d.contact
