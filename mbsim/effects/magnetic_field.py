r"""Earth's magnetic field as a tilted dipole (the first-degree IGRF terms).

The potential's degree-1 Gauss coefficients g10, g11, h11 (T) define the dipole
vector :math:`\mathbf g = (g_{11}, h_{11}, g_{10})` in the Earth-fixed frame E;
at a point r from the Earth's centre (m)

.. math:: \mathbf B = \Big(\frac{R}{r}\Big)^3 \big(3(\mathbf g\cdot\hat{\mathbf r})\,
          \hat{\mathbf r} - \mathbf g\big)

with R the reference radius (6371.2 km). E turns about N's z axis:
:math:`\mathbf g_N = R_z(\theta_0 + \omega t)\,\mathbf g_E` (the Greenwich angle
theta_0 at t = 0, the rotation rate omega). The defaults are IGRF-13 at epoch
2020.0 (g10 = -29404.8 nT, g11 = -1450.9 nT, h11 = 4652.5 nT): |g| at the
magnetic equator at R (|g| = 29.8 uT), the dipole 9.4 deg from the spin axis. Higher
degrees (about 10 % of the field at low orbit) are not modelled.
"""

from __future__ import annotations

import numpy as np

from mbsim.compiled.interpreter import OP_DIPOLE_FIELD
from mbsim.compiled.planner import CompiledUpdate, OwnUpdate, PythonOnly
from mbsim.compiled.scene_kernels import dipole_fields
from mbsim.effects.gravity_models import OMEGA_EARTH, _nonnegative, _positive, _real
from mbsim.messages import Field, FrameStateMsg, InMsg, Message
from mbsim.model import Model

__all__ = ["TiltedDipoleField", "MagneticFieldMsg", "IGRF_2020_DIPOLE", "R_IGRF"]

#: IGRF-13 degree-1 Gauss coefficients at epoch 2020.0 (g10, g11, h11), T.
IGRF_2020_DIPOLE = (-29404.8e-9, -1450.9e-9, 4652.5e-9)
#: The IGRF reference radius (m).
R_IGRF = 6371.2e3


class MagneticFieldMsg(Message):
    """The magnetic field at a point."""

    fields = (Field("B_N", (3,), "T", "N", "magnetic field in inertial components"),)


class TiltedDipoleField(Model):
    """Tilted-dipole field at many targets (module docstring for the model).

    Per target i (``add_target``): input ``state_in_msgs[i]`` (FrameStateMsg, its
    ``r_BN_N`` relative to the Earth's centre at N's origin), output
    ``field_out_msgs[i]`` (MagneticFieldMsg). Run it in the task of its readers
    (flight software; the scene's dynamics task for torque rods).

    Args:
        g10, g11, h11: Degree-1 Gauss coefficients (T).
        radius: Reference radius R (m), > 0.
        omega: Rotation rate of E about N's z axis (rad/s), >= 0.
        theta0: Angle of E's x axis from N's at t = 0 (rad).
        name: Model name.
    """

    def __init__(self, g10: float = IGRF_2020_DIPOLE[0], g11: float = IGRF_2020_DIPOLE[1],
                 h11: float = IGRF_2020_DIPOLE[2], *, radius: float = R_IGRF,
                 omega: float = OMEGA_EARTH, theta0: float = 0.0,
                 name: str | None = None) -> None:
        super().__init__(name)
        self.g_E = np.array([_real("g11", g11), _real("h11", h11), _real("g10", g10)])
        self.radius = _positive("radius", radius)
        self.omega = _nonnegative("omega", omega)
        self.theta0 = _real("theta0", theta0)
        self.state_in_msgs: list[InMsg] = []
        self.field_out_msgs: list[MagneticFieldMsg] = []
        self._own = OwnUpdate(self)  # update runs the kernel, OP_DIPOLE_FIELD

    def add_target(self, state_msg: FrameStateMsg, name: str | None = None) -> int:
        """Evaluate the field at a frame; returns its index i."""
        i = len(self.state_in_msgs)
        inp = InMsg(FrameStateMsg, self, f"state_in_msgs[{i}]")
        inp.subscribe_to(state_msg)
        self.state_in_msgs.append(inp)
        self.field_out_msgs.append(MagneticFieldMsg(
            f"{self.name}.field_out_msgs[{i}] ({name or f'target{i}'})"))
        return i

    def kernel_params(self) -> np.ndarray:
        """``[g_E (3), R, omega, theta0]``: the parameters of its compiled evaluation
        (:func:`mbsim.compiled.scene_kernels.dipole_field`)."""
        return np.array([*self.g_E, self.radius, self.omega, self.theta0])

    def field_N(self, t: float, r_N: np.ndarray) -> np.ndarray:
        """B (T), (n, 3), at points r_N (m), (n, 3), from the Earth's centre, at t (s)."""
        r = np.ascontiguousarray(np.asarray(r_N, dtype=float).reshape(-1, 3))
        out = np.empty(r.shape)
        dipole_fields(self.kernel_params(), float(t), r, out)
        return out

    def reset(self, t: float) -> None:
        self._own.invalidate()

    def update(self, t: float) -> None:
        self._own(t)

    def compiled_update(self) -> CompiledUpdate | PythonOnly:
        if not self.field_out_msgs:
            return PythonOnly("it has no targets")
        cu = CompiledUpdate(OP_DIPOLE_FIELD, self).int(len(self.field_out_msgs))
        for inp in self.state_in_msgs:
            cu.field(inp, "r_BN_N")
        for msg in self.field_out_msgs:
            cu.field(msg, "B_N")
        for msg in self.field_out_msgs:
            cu.stamp(msg)
        return cu.floats(self.kernel_params())
