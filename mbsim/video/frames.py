"""FrameRenderer: frames of a recording, through MuJoCo's offscreen renderer.

Each frame sets the recorded configuration into an ``MjData`` of the vehicle's
model (``mj_kinematics``), so a MuJoCo run and a Pinocchio run of the same
vehicle render alike. The model is a copy of the vehicle file's, lit at render
time (a brighter headlight and a key light from the camera's upper left; the
file's own lights are kept), never edited on disk.

Render space. OpenGL works in float32, which at orbital distances (1e7 m) is
metres coarse; every free body is therefore drawn relative to a render origin:
the followed body's origin (camera ``"follow"``) or a point fixed in N (camera
``"inertial"``).

Cameras (both keep their orientation fixed in N, looking along ``azimuth`` and
``elevation``, degrees, MuJoCo's free-camera angles):

- ``"follow"``: looks at the followed body (the first free body, or ``hub``),
  moving with it; the body is seen to rotate.
- ``"inertial"``: fixed in N, looking at the middle of the recorded path, far
  enough to see all of it (an orbit shrinks the vehicle to a dot, as it should).

Both stand far enough away to frame the vehicle at every recorded time.

Overlays (``overlays`` selects): ``"body_axes"`` the followed body's x, y, z axes
(red, green, blue); ``"hinge_axes"`` every hinge and slide axis (yellow), at its
anchor; ``"loads"`` every recorded force (magenta, ending at its point: it pushes
there) and torque (violet, centred on its point), lengths proportional to the
value (the largest recorded one of each kind reaches 0.45 vehicle radii), none
when the value is 0; ``"directions"`` the
recorded directions (Earth blue, Sun yellow-orange), from the first free body;
``"text"`` the simulation time and the recording's texts, top left.
"""

from __future__ import annotations

import copy
from collections.abc import Collection
from types import TracebackType

import mujoco
import numpy as np

from mbsim.attitude import quat_to_dcm
from mbsim.errors import ConfigurationError
from mbsim.vehicle import load_mjcf
from mbsim.video.gl import open_gl_context
from mbsim.video.recording import Recording, Sample

__all__ = ["FrameRenderer", "OVERLAYS", "CAMERAS", "FORCE_RGBA"]

OVERLAYS = ("body_axes", "hinge_axes", "loads", "directions", "text")
CAMERAS = ("follow", "inertial")
FORCE_RGBA = (1.0, 0.0, 1.0, 1.0)  #: the colour of force arrows (magenta)
_TORQUE_RGBA = (0.55, 0.3, 1.0, 1.0)
_AXIS_RGBA = ((1.0, 0.15, 0.15, 1.0), (0.15, 1.0, 0.15, 1.0), (0.25, 0.4, 1.0, 1.0))
_HINGE_RGBA = (1.0, 0.9, 0.0, 1.0)
_DIRECTION_RGBA = {"Earth": (0.3, 0.6, 1.0, 1.0), "Sun": (1.0, 0.7, 0.1, 1.0)}
_OTHER_DIRECTION_RGBA = (0.8, 0.8, 0.8, 1.0)
# Overlay sizes, in vehicle radii.
_HINGE_LENGTH, _LOAD_LENGTH, _DIRECTION_LENGTH = 0.25, 0.45, 1.4
_AXIS_LENGTH = 1.4  # body axes, in radii of the followed body's own geoms
_WIDTH = 0.018
# MuJoCo 4 draws an mjGEOM_ARROW over about half the length mjv_connector gives it
# (measured on 4.1: 0.46 of it at 1 m, 0.47 at 3 m, the shaft's width exact); the
# connector is given the doubled length, so that an arrow ends where it should.
_ARROW_DRAWN = 0.5
# How many recorded times the camera's framing looks at (evenly spaced).
_FRAMING_SAMPLES = 200


class FrameRenderer:
    """Renders a :class:`~mbsim.video.Recording` at any time, as RGB frames.

    Use as a context manager (or call :meth:`close`): the OpenGL context is freed
    then, not at interpreter exit. ``vehicle_radius`` (m) is the radius of the
    sphere about the vehicle's centre that holds it at every recorded time; the
    overlays' lengths are fractions of it.

    Args:
        recording: What to replay.
        width, height: Frame size (pixels).
        camera: ``"follow"`` or ``"inertial"`` (see the module).
        hub: The body the follow camera and the body axes follow; None: the first
            free body.
        overlays: Which overlays to draw (names of :data:`OVERLAYS`).
        azimuth, elevation: The camera's viewing direction (deg).
        model: The vehicle's compiled model; None: compiled from ``recording.vehicle``.
    """

    def __init__(self, recording: Recording, *, width: int = 640, height: int = 480,
                 camera: str = "follow", hub: str | None = None,
                 overlays: Collection[str] = OVERLAYS, azimuth: float = 135.0,
                 elevation: float = -25.0, model: mujoco.MjModel | None = None) -> None:
        if camera not in CAMERAS:
            raise ConfigurationError(f"video: camera {camera!r} is not one of {CAMERAS}")
        unknown = [o for o in overlays if o not in OVERLAYS]
        if unknown:
            raise ConfigurationError(f"video: overlays {unknown} are not among {OVERLAYS}")
        if width < 16 or height < 16:
            raise ConfigurationError(f"video: frames must be at least 16 x 16 pixels, got "
                                     f"{width} x {height}")
        self.recording = recording
        self.width, self.height = int(width), int(height)
        self.overlays = frozenset(overlays)
        self.model = self._model(recording, model)
        m = self.model
        if m.nq != recording.q.shape[1]:
            raise ConfigurationError(
                f"video: the recording has {recording.q.shape[1]} configuration components, "
                f"the vehicle model {m.nq}; render it with the vehicle file it was recorded with")
        self.data = mujoco.MjData(m)
        self._mode = camera
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self._free_pos = [int(m.jnt_qposadr[j]) for j in free]
        self._first_free = int(m.jnt_bodyid[free[0]]) if free else None
        if recording.directions and self._first_free is None:
            raise ConfigurationError("video: the recording has directions, drawn from the "
                                     "first free body, and the vehicle model has none")
        self._hub = self._hub_body(hub)
        scalar = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        self._scalar_joints = [j for j in range(m.njnt) if int(m.jnt_type[j]) in scalar]
        self._load_bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ld.body)
                             for ld in recording.loads]
        missing = [ld.body for ld, b in zip(recording.loads, self._load_bodies) if b < 0]
        if missing:
            raise ConfigurationError(f"video: loads act on bodies {missing} that the vehicle "
                                     "model lacks; render with the vehicle file recorded")
        self._load_dcm = [quat_to_dcm(ld.quat_FB) for ld in recording.loads]
        self._load_scale = {kind: _scale(recording, kind) for kind in ("force", "torque")}
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = azimuth, elevation
        self._frame_camera()
        self._context = open_gl_context(self.width, self.height)
        try:
            self._scene = mujoco.MjvScene(m, maxgeom=m.ngeom + m.nsite + 16 + m.njnt
                                          + len(recording.loads) + 2 * len(recording.directions))
            self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # 2x the cost on llvmpipe
            self._option = mujoco.MjvOption()
            self._mjr = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        except BaseException:
            self.close()
            raise
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)

    # -- setup ----------------------------------------------------------------------
    def _model(self, recording: Recording, model: mujoco.MjModel | None) -> mujoco.MjModel:
        if model is None:
            if not recording.vehicle:
                raise ConfigurationError(
                    "video: the recording names no vehicle file (the vehicle was given as a "
                    "string); pass the compiled model, or the file with --vehicle")
            model = load_mjcf(recording.vehicle)
        m = copy.deepcopy(model)
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, self.width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, self.height)
        # The default headlight (ambient 0.1, diffuse 0.4) leaves faces not lit by the
        # file's lights nearly black; the key light added per frame does the shading.
        m.vis.headlight.ambient[:] = 0.3
        m.vis.headlight.diffuse[:] = 0.35
        m.vis.headlight.specular[:] = 0.1
        # Round geoms and arrows with 16 slices (MuJoCo's default 28): on a software
        # renderer the overlay arrows then cost half as much, and still look round.
        m.vis.quality.numslices = min(int(m.vis.quality.numslices), 16)
        m.vis.quality.numstacks = min(int(m.vis.quality.numstacks), 8)
        return m

    def _hub_body(self, hub: str | None) -> int:
        m = self.model
        if hub is not None:
            body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, hub)
            if body < 0:
                raise ConfigurationError(f"video: the vehicle has no body {hub!r} to follow")
            return int(body)
        if self._first_free is not None:
            return self._first_free
        if self._mode == "follow":
            raise ConfigurationError("video: the follow camera follows the first free body "
                                     "and the vehicle has none; name a body (hub=) or use "
                                     "camera='inertial'")
        return 0

    def _frame_camera(self) -> None:
        """Look-at offset, origin and distance that frame the vehicle at all times."""
        rec = self.recording
        times = rec.t[np.unique(np.linspace(0, len(rec.t) - 1, _FRAMING_SAMPLES).astype(int))]
        m, d = self.model, self.data
        hubs, low, high, points = [], [], [], []
        r = m.geom_rbound[:, None]
        hub_geoms = m.geom_bodyid == self._hub
        hub_size = 0.0
        for t in times:
            self._pose(rec.sample(float(t)).q, np.zeros(3))
            hub = d.xpos[self._hub].copy()
            hubs.append(hub)
            low.append((d.geom_xpos - r).min(axis=0) - hub)
            high.append((d.geom_xpos + r).max(axis=0) - hub)
            points.append(d.geom_xpos - hub)
            if hub_geoms.any():
                reach = np.linalg.norm(d.geom_xpos[hub_geoms] - hub, axis=1) + r[hub_geoms, 0]
                hub_size = max(hub_size, float(reach.max()))
        hubs_a = np.array(hubs)
        self._offset = 0.5 * (np.min(low, axis=0) + np.max(high, axis=0))  # from the hub, N
        # The vehicle's radius (m) about that centre, over all times: it sizes the overlays.
        reach = np.linalg.norm(np.array(points) - self._offset, axis=2) + r[:, 0]
        self.vehicle_radius = max(float(reach.max()), 1e-3)  # m
        self._axis_length = _AXIS_LENGTH * max(hub_size, 0.2 * self.vehicle_radius)
        radius = self.vehicle_radius
        if self._mode == "inertial":
            path_lo, path_hi = hubs_a.min(axis=0), hubs_a.max(axis=0)
            self._fixed_origin = 0.5 * (path_lo + path_hi) + self._offset
            radius += 0.5 * float(np.linalg.norm(path_hi - path_lo))
        # Arrows reach out of the vehicle.
        if self.recording.directions:
            radius = max(radius, (_DIRECTION_LENGTH + 0.1) * self.vehicle_radius)
        if self.recording.loads:
            radius += 0.5 * _LOAD_LENGTH * self.vehicle_radius
        fovy = np.radians(self.model.vis.global_.fovy)
        self.camera.distance = 1.05 * radius / np.sin(fovy / 2)
        self.model.vis.map.znear = 0.01
        self.model.stat.extent = self.camera.distance

    def _pose(self, q: np.ndarray, origin: np.ndarray) -> None:
        """Set the configuration ``q`` with every free body moved by ``-origin`` (m)."""
        d = self.data
        d.qpos[:] = q
        for adr in self._free_pos:
            d.qpos[adr : adr + 3] -= origin
        mujoco.mj_kinematics(self.model, d)

    # -- frames ---------------------------------------------------------------------
    def render(self, time: float) -> np.ndarray:
        """The frame at ``time`` (s): (height, width, 3) uint8, a new array."""
        sample = self.recording.sample(time)
        self._update(sample)
        mujoco.mjr_render(self._rect, self._scene, self._mjr)
        if "text" in self.overlays:
            self._text(sample)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._mjr)
        return np.flipud(self._pixels).copy()  # OpenGL's rows run bottom-up

    def segment(self, time: float) -> np.ndarray:
        """The body seen at each pixel at ``time`` (s): (height, width) int body ids,
        -1 where no body is (background, overlays)."""
        self._update(self.recording.sample(time))
        flags = self._scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        try:
            mujoco.mjr_render(self._rect, self._scene, self._mjr)
            mujoco.mjr_readPixels(self._pixels, None, self._rect, self._mjr)
        finally:
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 0
        p = np.flipud(self._pixels).astype(np.int64)
        segid = p[..., 0] + (p[..., 1] << 8) + (p[..., 2] << 16)  # 0: background
        body = np.full(self._scene.ngeom + 1, -1, dtype=np.int64)
        for k in range(self._scene.ngeom):
            g = self._scene.geoms[k]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.segid >= 0:
                body[g.segid + 1] = self.model.geom_bodyid[g.objid]
        return body[np.clip(segid, 0, self._scene.ngeom)]

    def _update(self, sample: Sample) -> None:
        if self._context is None:
            raise ConfigurationError("video: this FrameRenderer was closed; make a new one")
        self._context.make_current()  # another renderer's context may be current
        q = sample.q
        if self._mode == "follow":
            self._pose(q, np.zeros(3))
            origin = self.data.xpos[self._hub].copy()
        else:
            origin = self._fixed_origin
        self._pose(q, origin)
        self.camera.lookat[:] = (self.data.xpos[self._hub] + self._offset
                                 if self._mode == "follow" else np.zeros(3))
        scn = self._scene
        mujoco.mjv_updateScene(self.model, self.data, self._option, None, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, scn)
        self._key_light()
        self._draw_overlays(sample)

    def _key_light(self) -> None:
        """A directional light from the camera's upper left (added after the file's)."""
        scn = self._scene
        if scn.nlight >= len(scn.lights):
            return  # the file's lights fill the scene's slots: they light it
        cam = scn.camera[0]
        forward, up = np.array(cam.forward), np.array(cam.up)
        left = np.cross(up, forward)
        direction = forward - 0.6 * up - 0.5 * left
        light = scn.lights[scn.nlight]
        light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        light.dir[:] = direction / np.linalg.norm(direction)
        light.diffuse[:] = 0.55
        light.ambient[:] = 0.0
        light.specular[:] = 0.25
        light.headlight = 0
        light.castshadow = 0
        scn.nlight += 1

    def _draw_overlays(self, sample: Sample) -> None:
        d, R = self.data, self.vehicle_radius
        hub, hub_dcm = d.xpos[self._hub], d.xmat[self._hub].reshape(3, 3)
        if "body_axes" in self.overlays:
            for k in range(3):
                self._arrow(hub, hub + self._axis_length * hub_dcm[:, k], _AXIS_RGBA[k], "")
        if "hinge_axes" in self.overlays:
            for j in self._scalar_joints:
                axis = _HINGE_LENGTH * R * d.xaxis[j]
                self._arrow(d.xanchor[j] - 0.4 * axis, d.xanchor[j] + 0.6 * axis, _HINGE_RGBA,
                            "", width=0.6)
        if "loads" in self.overlays:
            for ld, body, dcm, value in zip(self.recording.loads, self._load_bodies,
                                            self._load_dcm, sample.loads):
                if not np.any(value):
                    continue
                dcm_NB = d.xmat[body].reshape(3, 3)
                at = d.xpos[body] + dcm_NB @ ld.pos_F_B
                vector = value if ld.world_axes else dcm_NB @ dcm @ value
                arrow = self._load_scale[ld.kind] * R * vector
                if ld.kind == "force":  # pushing on its point: the arrow ends there
                    self._arrow(at - arrow, at, FORCE_RGBA, ld.name)
                else:
                    self._arrow(at - 0.5 * arrow, at + 0.5 * arrow, _TORQUE_RGBA, ld.name)
        if "directions" in self.overlays:
            origin = d.xpos[self._first_free]
            for name, u in sample.directions.items():
                rgba = _DIRECTION_RGBA.get(name, _OTHER_DIRECTION_RGBA)
                tip = origin + _DIRECTION_LENGTH * R * u
                self._arrow(origin, tip, rgba, "")
                self._label(tip, name)  # at the tip: the origin is crowded

    def _arrow(self, start: np.ndarray, end: np.ndarray, rgba: tuple[float, ...], label: str,
               width: float = 1.0) -> None:
        scn = self._scene
        if scn.ngeom >= scn.maxgeom:
            raise ConfigurationError("video: the scene has no room for more overlay geoms")
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                            np.zeros(9), np.asarray(rgba, dtype=np.float32))
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW,
                             width * _WIDTH * self.vehicle_radius, start,
                             start + (end - start) / _ARROW_DRAWN)
        g.emission = 0.6  # overlays read as flat colours whatever the light
        g.label = label
        scn.ngeom += 1

    def _label(self, at: np.ndarray, text: str) -> None:
        """A label at ``at`` (an invisible point carries it: MuJoCo labels geoms)."""
        scn = self._scene
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, 1e-9), at,
                            np.eye(3).ravel(), np.zeros(4, dtype=np.float32))
        g.label = text
        scn.ngeom += 1

    def _text(self, sample: Sample) -> None:
        lines = [f"t = {sample.t:.1f} s"]
        for label, (_, unit) in self.recording.texts.items():
            lines.append(f"{label}: {sample.texts[label]:.4g} {unit}".rstrip())
        mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                           self._rect, "\n".join(lines), "", self._mjr)

    # -- lifetime -------------------------------------------------------------------
    def close(self) -> None:
        """Free the OpenGL context (idempotent)."""
        context = getattr(self, "_context", None)
        if context is not None:
            if getattr(self, "_mjr", None) is not None:
                context.make_current()  # MuJoCo's GPU objects go with their context
                self._mjr.free()
                self._mjr = None
            context.free()
            self._context = None

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _scale(recording: Recording, kind: str) -> float:
    """Arrow length per unit of load (vehicle radii per N or N m): the largest recorded
    value of ``kind`` reaches the full length."""
    largest = max((float(np.linalg.norm(ld.values, axis=1).max()) for ld in recording.loads
                   if ld.kind == kind and len(ld.values)), default=0.0)
    return _LOAD_LENGTH / largest if largest > 0 else 0.0
