"""Gravity field models against closed forms (mbsim.effects.gravity_models)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import eval_legendre

from mbsim.attitude import mrp_to_dcm
from mbsim.dynamic_object import DynamicObject
from mbsim.effects.gravity_models import (
    J2_EARTH,
    J3_EARTH,
    J4_EARTH,
    MU_EARTH,
    R_EARTH,
    PointMassGravityModel,
    ZonalHarmonicsGravityModel,
    _rotate_N_to_B,
)
from mbsim.integrators import DOP853
from mbsim.model import Model


@pytest.fixture(scope="module")
def points() -> np.ndarray:
    """Field points from 1.05 to 3 Earth radii in all directions, poles included."""
    rng = np.random.default_rng(7)
    d = rng.normal(size=(200, 3))
    d[0], d[1] = (0, 0, 1), (0, 0, -1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * rng.uniform(1.05, 3.0, size=(200, 1)) * R_EARTH


def _fd_gradient(potential, r: np.ndarray, h: float) -> np.ndarray:
    """Central-difference gradient of potential at points r (n, 3)."""
    g = np.zeros_like(r)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        g[:, k] = (potential(r + e) - potential(r - e)) / (2 * h)
    return g


def test_point_mass_closed_form(points: np.ndarray) -> None:
    a = PointMassGravityModel(MU_EARTH).acceleration(points)
    r = np.linalg.norm(points, axis=1)
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), MU_EARTH / r**2, rtol=1e-14)
    np.testing.assert_allclose(np.einsum("ij,ij->i", a, points) / (r * np.linalg.norm(a, axis=1)),
                               -1.0, rtol=1e-14)
    # A single (3,) point is accepted as one row.
    assert PointMassGravityModel().acceleration([R_EARTH, 0, 0]).shape == (1, 3)


@pytest.mark.parametrize("J", [[J2_EARTH], [0.0, J3_EARTH], [0.0, 0.0, J4_EARTH],
                               [J2_EARTH, J3_EARTH, J4_EARTH]])
@pytest.mark.parametrize("pole", [(0, 0, 1), (0.3, -0.5, 0.8)])
def test_zonal_acceleration_is_gradient_of_potential(points: np.ndarray, J, pole) -> None:
    """Each harmonic's closed-form acceleration against central differences of its potential.

    The harmonic parts alone are compared, so the test is relative to each
    harmonic's own size (down to 1e-8 m/s^2 for J4 at 3 radii). The potential
    is an independent evaluation with scipy's Legendre polynomials. h = 10 m:
    truncation ~ (h / r)^2 ~ 2e-12 relative; round-off ~ eps |U_J| / (2 h) ~
    1e-16 * 60 / 20 m^2/s^2 / m against accelerations >= 1e-8 m/s^2, i.e. ~1e-9 relative.
    """
    zonal = ZonalHarmonicsGravityModel(MU_EARTH, R_EARTH, J, pole_N=pole)
    k = np.asarray(pole, float) / np.linalg.norm(pole)

    def disturbing_potential(r: np.ndarray) -> np.ndarray:
        rn = np.linalg.norm(r, axis=1)
        u = r @ k / rn
        return -MU_EARTH / rn * sum(j * (R_EARTH / rn) ** n * eval_legendre(n, u)
                                    for n, j in enumerate(J, start=2))

    a_j = zonal.harmonic_acceleration(points)
    fd = _fd_gradient(disturbing_potential, points, h=10.0)
    scale = np.linalg.norm(a_j, axis=1, keepdims=True)
    assert np.max(np.abs(a_j - fd) / scale) < 1e-8
    # The full field is the point mass plus the harmonic part, and so is its potential.
    np.testing.assert_allclose(zonal.acceleration(points),
                               PointMassGravityModel(MU_EARTH).acceleration(points) + a_j,
                               rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(zonal.harmonic_potential(points), disturbing_potential(points),
                               rtol=1e-12, atol=1e-12)  # near zeros of P_n
    np.testing.assert_allclose(zonal.potential(points),
                               MU_EARTH / np.linalg.norm(points, axis=1)
                               + zonal.harmonic_potential(points), rtol=1e-15)


def test_j2_closed_form_textbook(points: np.ndarray) -> None:
    """J2 against the textbook component form with the pole along z (Vallado eq. 8-30)."""
    a = ZonalHarmonicsGravityModel(MU_EARTH, R_EARTH, [J2_EARTH]).harmonic_acceleration(points)
    x, y, z = points.T
    r = np.linalg.norm(points, axis=1)
    c = -1.5 * J2_EARTH * MU_EARTH * R_EARTH**2 / r**5
    expected = np.stack([c * x * (1 - 5 * z**2 / r**2), c * y * (1 - 5 * z**2 / r**2),
                         c * z * (3 - 5 * z**2 / r**2)], axis=1)
    np.testing.assert_allclose(a, expected, rtol=1e-10, atol=1e-16)


def test_j2_at_the_equator_and_the_pole() -> None:
    """On the equator J2 adds 3/2 J2 (R/r)^2 of mu/r^2, radially; at the pole it
    takes off 3 J2 (R/r)^2, along the pole: the closed forms, to rounding."""
    zonal = ZonalHarmonicsGravityModel(MU_EARTH, R_EARTH, [J2_EARTH])
    r = 7.0e6
    q2 = (R_EARTH / r) ** 2
    g = MU_EARTH / r**2
    a = zonal.acceleration(np.array([[r, 0.0, 0.0], [0.0, 0.0, r], [0.0, 0.0, -r]]))
    np.testing.assert_allclose(a[0], [-g * (1 + 1.5 * J2_EARTH * q2), 0.0, 0.0], rtol=1e-15)
    np.testing.assert_allclose(a[1], [0.0, 0.0, -g * (1 - 3 * J2_EARTH * q2)], rtol=1e-15)
    np.testing.assert_allclose(a[2], -a[1], rtol=1e-15)


def test_zonal_gravity_on_a_scene_is_compiled_and_its_update_is_the_kernel(monkeypatch) -> None:
    """NBodyGravity with one zonal source: one compiled call in the dynamics task,
    the force on every target m a_J2(r) (Vallado eq. 8-30 plus the point mass),
    and the same forces bit for bit when nothing is fused (its update calls the
    same kernel)."""
    from pathlib import Path

    import mbsim.compiled as compiled
    from mbsim import RK4, Scene, Simulation
    from mbsim.effects.gravity import NBodyGravity

    def run(enabled: bool) -> tuple[list[np.ndarray], NBodyGravity]:
        monkeypatch.setattr(compiled, "enabled", enabled)
        sim = Simulation(progress=False)
        sim.add_task("t", 1.0)
        scene = Scene.from_file(Path(compiled.__file__).parents[1] / "vehicles"
                                / "reaction_wheels.xml", integrator=RK4())
        sim.add_model_to_task("t", scene)
        grav = NBodyGravity("g")
        grav.add_gravity_source("earth", ZonalHarmonicsGravityModel(J=[J2_EARTH]),
                                is_central_body=True)
        for name in ("bus", "rw1", "rw2", "rw3"):
            grav.add_gravity_target(name, scene.get_body(name))
        scene.add_model_to_dynamics_task(grav)
        scene.get_body("bus").set_position([5.0e6, -1.0e6, 4.5e6])
        scene.get_body("bus").set_velocity([0.0, 5.5e3, 0.0])
        sim.run(3.0)
        assert (scene._dynamics_sequence.program_args() is not None) == enabled
        return [m.buffer.copy() for m in grav.force_out_msgs] + [scene.y.copy()], grav

    fused, grav = run(True)
    for inp, mass, force in zip(grav.target_state_in_msgs, grav.target_mass_in_msgs,
                                grav.force_out_msgs):
        x, y, z = r = inp.read().r_BN_N
        rn = np.linalg.norm(r)
        c = -1.5 * J2_EARTH * MU_EARTH * R_EARTH**2 / rn**5
        a = -MU_EARTH * r / rn**3 + c * np.array([x * (1 - 5 * z**2 / rn**2),
                                                  y * (1 - 5 * z**2 / rn**2),
                                                  z * (3 - 5 * z**2 / rn**2)])
        np.testing.assert_allclose(force.read().force_N, mass.read().mass * a, rtol=1e-13)
        assert force.time == 3.0
    alone, _ = run(False)
    for a, b in zip(fused, alone, strict=True):
        np.testing.assert_array_equal(a, b)


class _Orbit(Model):
    """A point mass whose position and velocity are model-owned continuous states."""

    def __init__(self, gravity, r0: np.ndarray, v0: np.ndarray) -> None:
        super().__init__("orbit")
        self.gravity = gravity
        self.r = self.register_state("r", 3, r0)
        self.v = self.register_state("v", 3, v0)

    def update(self, t: float) -> None:
        self.r.derivative[...] = self.v.value
        self.v.derivative[...] = self.gravity.acceleration(self.r.value)[0]


def test_j2_nodal_regression_rate() -> None:
    """RAAN drift of a LEO orbit vs the secular rate -3/2 n J2 (R/p)^2 cos i, within 1 %.

    The secular formula is first order in J2 and uses mean elements; the run
    starts from osculating ones, an O(J2) ~ 1e-3 relative difference. The
    short-period RAAN oscillation (~1e-4 rad, period T/2) is removed by fitting
    a line over 10 whole orbits, which leaves well under 1 % of the ~0.06 rad drift.
    """
    a, inc = 7000e3, math.radians(50.0)
    v = math.sqrt(MU_EARTH / a)
    r0 = np.array([a, 0.0, 0.0])  # at the ascending node, RAAN = 0, circular
    v0 = np.array([0.0, v * math.cos(inc), v * math.sin(inc)])
    gravity = ZonalHarmonicsGravityModel(MU_EARTH, R_EARTH, [J2_EARTH])
    orbit = _Orbit(gravity, r0, v0)
    obj = DynamicObject("propagator", DOP853(rtol=1e-11, atol=1e-6))
    obj.add_model_to_dynamics_task(orbit)
    obj.reset(0.0)
    n = math.sqrt(MU_EARTH / a**3)
    period = 2 * math.pi / n
    times = np.linspace(0.0, 10 * period, 1001)
    raan = []
    for t in times:
        obj.propagate_to(round(t * 1e9))
        h = np.cross(orbit.r.value, orbit.v.value)
        raan.append(math.atan2(h[0], -h[1]))
    rate = np.polyfit(times, np.unwrap(raan), 1)[0]
    expected = -1.5 * n * J2_EARTH * (R_EARTH / a) ** 2 * math.cos(inc)
    assert rate == pytest.approx(expected, rel=0.01)


def test_rotate_helper_matches_mrp_to_dcm() -> None:
    rng = np.random.default_rng(3)
    sigma = rng.normal(size=(50, 3)) * 0.7  # both |sigma| < 1 and > 1 (shadow set)
    v = rng.normal(size=(50, 3))
    expected = np.einsum("nij,nj->ni", mrp_to_dcm(sigma), v)
    np.testing.assert_allclose(_rotate_N_to_B(sigma, v), expected, atol=1e-14)


@pytest.mark.parametrize("kwargs, name", [
    ({"mu": -1.0}, "mu"), ({"mu": 0.0}, "mu"), ({"mu": math.nan}, "mu"),
    ({"radius": 0.0}, "radius"), ({"radius": -5.0}, "radius"),
    ({"J": []}, "J"), ({"J": [1e-3, 0, 0, 0]}, "J"), ({"J": [math.nan]}, "J2"),
    ({"pole_N": (0, 0, 0)}, "pole_N"), ({"pole_N": (0, 1)}, "pole_N"),
])
def test_bad_parameters_raise_naming_them(kwargs, name) -> None:
    with pytest.raises(ValueError, match=name):
        ZonalHarmonicsGravityModel(**kwargs)


def test_point_mass_rejects_bad_mu() -> None:
    with pytest.raises(ValueError, match="mu"):
        PointMassGravityModel(-3.0)
