r"""Solar radiation pressure on cannonballs and flat-plate facets, with eclipses.

One :class:`SolarRadiationPressure` model serves any number of target frames
with array operations (one gather per field, one scatter per output field,
no Python loop over targets or facets per evaluation). A target is a frame
(a body's centre-of-mass frame or a site, e.g. on an articulated solar
panel); on it the model can place a cannonball and any number of flat
facets whose normals are fixed in the frame's axes, so the facets follow the
panel as it deploys or tracks the Sun.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mbsim.effects.ephemeris import SECONDS_PER_DAY, sun_position
from mbsim.effects.gravity_models import (
    AU,
    R_EARTH,
    _cross_rows,
    _in_unit_interval,
    _nonnegative,
    _positive,
    _real,
    _rotate_N_to_B,
    _unit_vector3,
    _vector3,
)
from mbsim.errors import ConfigurationError
from mbsim.messages import (
    ForceAtSiteMsg,
    FrameStateMsg,
    InMsg,
    MessageGroup,
    TorqueAtSiteMsg,
    wiring_version,
)
from mbsim.model import Model

__all__ = ["SolarRadiationPressure", "SOLAR_PRESSURE_1AU", "in_cylindrical_shadow"]

#: Solar radiation pressure on an absorbing surface facing the Sun at 1 AU (N/m^2),
#: the solar constant 1367 W/m^2 divided by the speed of light.
SOLAR_PRESSURE_1AU = 4.56e-6


class SolarRadiationPressure(Model):
    r"""Solar radiation pressure on cannonballs and flat facets of many target frames.

    Per target frame B, with :math:`\hat{\mathbf s}` the unit vector from B's
    origin to the Sun and :math:`d` that distance, the pressure is

    .. math:: P = \nu\, P_{1AU}\, (\mathrm{AU}/d)^2

    with :math:`\nu \in \{0, 1\}` the cylindrical-shadow factor: B is in
    shadow (:math:`\nu = 0`) when it is behind the occulting body of radius
    :math:`R_o` (centre O), i.e. :math:`\mathbf d_{O}\cdot\hat{\mathbf u} < 0`
    and :math:`|\mathbf d_O - (\mathbf d_O\cdot\hat{\mathbf u})\hat{\mathbf u}| < R_o`,
    where :math:`\mathbf d_O` is B relative to O and :math:`\hat{\mathbf u}`
    the direction from O to the Sun (no penumbra).

    Cannonball (area A, coefficient :math:`C_r`, 1 absorbing .. 2 specular):

    .. math:: \mathbf F = -P\, C_r A\, \hat{\mathbf s}

    Flat facet (area A, outward unit normal :math:`\hat{\mathbf n}` fixed in
    B's axes, specular and diffuse reflectivities :math:`\rho_s, \rho_d`,
    absorptivity :math:`1 - \rho_s - \rho_d`), illuminated when
    :math:`\cos\theta = \hat{\mathbf n}\cdot\hat{\mathbf s} > 0`, else zero
    (a facet is one-sided: model the back of a panel as a second facet):

    .. math:: \mathbf F = -P A \cos\theta\,\big[(1 - \rho_s)\hat{\mathbf s}
              + 2(\rho_s\cos\theta + \rho_d/3)\hat{\mathbf n}\big]

    Forces are computed in the target frame's axes
    (:math:`\hat{\mathbf s}_B = [BN]\hat{\mathbf s}_N`) and summed per target.
    Centre-of-pressure simplification: every force is applied at the target
    frame's origin; a facet whose centroid :math:`\mathbf c_B` is offset from
    that origin adds the couple :math:`\mathbf c_B \times \mathbf F` to the
    target's torque output (exactly the moment of the force at the centroid);
    self-shadowing between facets is not modelled.

    Sun position, first that applies:

    1. ``sun_state_in_msg`` linked: its ``r_BN_N`` is the Sun's position in N
       (e.g. from a high-precision ephemeris model);
    2. ``epoch_jd`` given: the analytic ephemeris
       :func:`~mbsim.effects.ephemeris.sun_position` at
       ``epoch_jd + t / 86400`` (TT), relative to the Earth, which is taken as
       the occulting body (at the occulter position, N's origin by default);
    3. ``sun_position_N``: a constant position in N (m).

    Inputs:
        ``state_in_msgs[i]`` (FrameStateMsg): target frame state (r_BN_N, sigma_BN used).
        ``sun_state_in_msg`` (FrameStateMsg, optional): Sun position, see above.
        ``occulter_state_in_msg`` (FrameStateMsg, optional): position of the
            occulting body's centre in N; unlinked, N's origin.
    Outputs:
        ``force_out_msgs[i]`` (ForceAtSiteMsg): total SRP force on target i (N), its axes.
        ``torque_out_msgs[i]`` (TorqueAtSiteMsg): couple from offset facets (N m), its axes.

    Args:
        name: Model name.
        sun_position_N: Constant Sun position in N (m); exclusive with ``epoch_jd``.
        epoch_jd: Julian date (TT, days) of simulation time 0, to use the analytic ephemeris.
        eclipse: Whether to apply the cylindrical shadow.
        occulting_radius: Radius of the occulting body (m), > 0; Earth's by default.
        pressure_1au: Radiation pressure at 1 AU (N/m^2), >= 0.

    Example::

        srp = SolarRadiationPressure(epoch_jd=2460389.63)
        i = srp.add_target(panel.get_site("panel_center").state_out_msg)
        srp.add_facet(i, area=4.0, normal_B=(0, 0, 1), specular=0.05, diffuse=0.15)
        srp.add_facet(i, area=4.0, normal_B=(0, 0, -1), specular=0.1, diffuse=0.3)
        act = scene.add_force_torque_actuator("srp_panel", panel.get_site("panel_center"))
        act.force_in_msg.subscribe_to(srp.force_out_msgs[i])
        act.torque_in_msg.subscribe_to(srp.torque_out_msgs[i])
    """

    def __init__(self, name: str | None = None, *, sun_position_N: Any = None,
                 epoch_jd: float | None = None, eclipse: bool = True,
                 occulting_radius: float = R_EARTH,
                 pressure_1au: float = SOLAR_PRESSURE_1AU) -> None:
        super().__init__(name)
        if sun_position_N is not None and epoch_jd is not None:
            raise ConfigurationError(
                "give either sun_position_N (a constant Sun position) or epoch_jd (the "
                "analytic ephemeris), not both")
        self.sun_position_N = None if sun_position_N is None else _vector3(
            "sun_position_N", sun_position_N)
        self.epoch_jd = None if epoch_jd is None else _real("epoch_jd", epoch_jd)
        self.eclipse = bool(eclipse)
        self.occulting_radius = _positive("occulting_radius", occulting_radius)
        self.pressure_1au = _nonnegative("pressure_1au", pressure_1au)
        self.sun_state_in_msg = InMsg(FrameStateMsg, self, "sun_state_in_msg", optional=True)
        self.occulter_state_in_msg = InMsg(FrameStateMsg, self, "occulter_state_in_msg",
                                           optional=True)
        self.state_in_msgs: list[InMsg] = []
        self.force_out_msgs: list[ForceAtSiteMsg] = []
        self.torque_out_msgs: list[TorqueAtSiteMsg] = []
        self._cr_area = np.zeros(0)  # sum of C_r A of the cannonballs per target (m^2)
        # Facet table, one row per facet.
        self._f_target = np.zeros(0, dtype=int)
        self._f_area = np.zeros(0)
        self._f_normal = np.zeros((0, 3))
        self._f_spec = np.zeros(0)
        self._f_diff = np.zeros(0)
        self._f_centroid = np.zeros((0, 3))
        self._version = -1

    # -- configuration -------------------------------------------------------------
    def add_target(self, state_msg: FrameStateMsg | None = None, name: str | None = None) -> int:
        """Add a target frame; returns its index i. Add shapes with add_cannonball/add_facet.

        Args:
            state_msg: If given, ``state_in_msgs[i]`` is subscribed to it.
            name: Label of the target in message names (default ``target{i}``).
        """
        i = len(self.state_in_msgs)
        label = name or f"target{i}"
        inp = InMsg(FrameStateMsg, self, f"state_in_msgs[{i}]")
        if state_msg is not None:
            inp.subscribe_to(state_msg)
        self.state_in_msgs.append(inp)
        force = ForceAtSiteMsg(f"{self.name}.force_out_msgs[{i}] ({label})")
        torque = TorqueAtSiteMsg(f"{self.name}.torque_out_msgs[{i}] ({label})")
        force.write(None, 0.0)
        torque.write(None, 0.0)
        self.force_out_msgs.append(force)
        self.torque_out_msgs.append(torque)
        self._cr_area = np.append(self._cr_area, 0.0)
        self._version = -1
        return i

    def _target(self, target: int) -> int:
        if not isinstance(target, (int, np.integer)) or not 0 <= target < len(self.state_in_msgs):
            raise ConfigurationError(
                f"{self.name}: target must be an index returned by add_target "
                f"(0..{len(self.state_in_msgs) - 1}), got {target!r}")
        return int(target)

    def add_cannonball(self, target: int, area: float, cr: float) -> None:
        """Add a cannonball of cross-section ``area`` (m^2, >= 0) and ``cr`` (>= 0) to a target."""
        i = self._target(target)
        self._cr_area[i] += _nonnegative("area", area) * _nonnegative("cr", cr)
        self._version = -1

    def add_facet(self, target: int, area: float, normal_B: Any, specular: float = 0.0,
                  diffuse: float = 0.0, centroid_B: Any = (0.0, 0.0, 0.0)) -> int:
        """Add a one-sided flat facet to a target; returns the facet's index.

        Args:
            target: Index from :meth:`add_target`.
            area: Facet area (m^2), >= 0.
            normal_B: Outward normal in the target frame's axes (normalised here).
            specular: Specular reflectivity rho_s in [0, 1].
            diffuse: Diffuse reflectivity rho_d in [0, 1]; rho_s + rho_d <= 1
                (the rest is absorbed).
            centroid_B: Facet centroid relative to the target frame's origin,
                in its axes (m); sets the couple in ``torque_out_msgs``.
        """
        i = self._target(target)
        area = _nonnegative("area", area)
        normal = _unit_vector3("normal_B", normal_B)
        rs = _in_unit_interval("specular", specular)
        rd = _in_unit_interval("diffuse", diffuse)
        if rs + rd > 1.0 + 1e-12:
            raise ConfigurationError(
                f"specular + diffuse must be <= 1 (the rest is absorbed), got {rs} + {rd}")
        centroid = _vector3("centroid_B", centroid_B)
        self._f_target = np.append(self._f_target, i)
        self._f_area = np.append(self._f_area, area)
        self._f_normal = np.vstack([self._f_normal, normal])
        self._f_spec = np.append(self._f_spec, rs)
        self._f_diff = np.append(self._f_diff, rd)
        self._f_centroid = np.vstack([self._f_centroid, centroid])
        self._version = -1
        return len(self._f_area) - 1

    # -- evaluation --------------------------------------------------------------
    def _rebind(self) -> None:
        """Resolve gather/scatter plans and facet sums (after wiring or geometry changes)."""
        for inp in self.state_in_msgs:
            inp.require_written()
        self._r = MessageGroup("r_BN_N", self.state_in_msgs)
        self._sigma = MessageGroup("sigma_BN", self.state_in_msgs)
        self._force = MessageGroup("force_S", self.force_out_msgs)
        self._torque = MessageGroup("torque_S", self.torque_out_msgs)
        n = len(self.state_in_msgs)
        self._n = n
        self._has_offsets = bool(np.any(self._f_centroid != 0.0))
        self._zero_torque = np.zeros((n, 3))
        self._version = wiring_version()

    def reset(self, t: float) -> None:
        if (not self.sun_state_in_msg.is_linked() and self.epoch_jd is None
                and self.sun_position_N is None):
            raise ConfigurationError(
                f"{self.name}: no Sun position: link sun_state_in_msg, or give epoch_jd "
                "(analytic ephemeris) or sun_position_N (constant) at construction")
        for force_out in self.force_out_msgs:
            force_out.payload.force_S[...] = 0.0
            force_out.stamp(t)
        for torque_out in self.torque_out_msgs:
            torque_out.payload.torque_S[...] = 0.0
            torque_out.stamp(t)
        self._version = -1

    def _sun_and_occulter(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Sun position and occulter position in N (m) at time t (s)."""
        occ = self.occulter_state_in_msg.read().r_BN_N
        if self.sun_state_in_msg.is_linked():
            return self.sun_state_in_msg.read().r_BN_N, occ
        if self.epoch_jd is not None:
            return occ + sun_position(self.epoch_jd + t / SECONDS_PER_DAY), occ
        if self.sun_position_N is None:
            raise ConfigurationError(
                f"{self.name}: no Sun position (sun_state_in_msg was unlinked)")
        return self.sun_position_N, occ

    def update(self, t: float) -> None:
        if not self.state_in_msgs:
            return
        if self._version != wiring_version():
            self._rebind()
        r = self._r.gather()
        r_sun, r_occ = self._sun_and_occulter(t)
        u = r_sun - r  # target -> Sun (n, 3)
        d2 = np.einsum("ij,ij->i", u, u)
        dist = np.sqrt(d2)
        s_hat_N = u / dist[:, None]
        p = self.pressure_1au * (AU * AU) / d2
        if self.eclipse:
            p = np.where(in_cylindrical_shadow(r, r_sun, r_occ, self.occulting_radius), 0.0, p)
        s_hat = _rotate_N_to_B(self._sigma.gather(), s_hat_N)  # target axes
        force = (-p * self._cr_area)[:, None] * s_hat
        torque = self._zero_torque
        if len(self._f_area):
            s_f = s_hat[self._f_target]
            n_f = self._f_normal
            cos = np.maximum(np.einsum("ij,ij->i", n_f, s_f), 0.0)
            scale = -p[self._f_target] * self._f_area * cos
            f_f = ((scale * (1.0 - self._f_spec))[:, None] * s_f
                   + (scale * 2.0 * (self._f_spec * cos + self._f_diff / 3.0))[:, None] * n_f)
            force = force + self._sum_per_target(f_f)
            if self._has_offsets:
                torque = self._sum_per_target(_cross_rows(self._f_centroid, f_f))
        self._force.scatter(force, t)
        self._torque.scatter(torque, t)

    def _sum_per_target(self, per_facet: np.ndarray) -> np.ndarray:
        """Sum (m, 3) facet rows into (n, 3) target rows: O(m), no loop in Python."""
        idx, n = self._f_target, self._n
        return np.stack([np.bincount(idx, per_facet[:, k], n) for k in range(3)], axis=1)

    def __repr__(self) -> str:
        return (f"<SolarRadiationPressure {self.name!r} targets={len(self.state_in_msgs)} "
                f"facets={len(self._f_area)}>")


def in_cylindrical_shadow(r_N: np.ndarray, r_sun_N: np.ndarray, r_occ_N: np.ndarray,
                          radius: float) -> np.ndarray:
    """Whether each point r_N (n, 3) (m, N) is in the cylindrical shadow of an
    occulting sphere of ``radius`` (m) at r_occ_N (3,), lit by the Sun at
    r_sun_N (3,): behind the occulter and within ``radius`` of the Sun line. (n,) bool."""
    axis = r_sun_N - r_occ_N
    axis = axis / math.sqrt(float(axis @ axis))
    rel = r_N - r_occ_N
    along = rel @ axis
    perp2 = np.einsum("ij,ij->i", rel, rel) - along * along
    return np.asarray((along < 0.0) & (perp2 < radius**2))
