"""Solar radiation pressure: cannonball, flat facets, shadow (mbsim.effects.srp)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mbsim.attitude import mrp_to_dcm
from mbsim.effects.ephemeris import sun_position
from mbsim.effects.gravity_models import AU, R_EARTH
from mbsim.effects.srp import SOLAR_PRESSURE_1AU as P0
from mbsim.effects.srp import SolarRadiationPressure
from mbsim.errors import ConfigurationError
from mbsim.messages import FrameStateMsg

SUN = np.array([AU, 0.0, 0.0])  # Sun along +x of N, 1 AU from the Earth at N's origin


def _state(r, sigma=(0.0, 0.0, 0.0)) -> FrameStateMsg:
    msg = FrameStateMsg()
    msg.write(None, 0.0, r_BN_N=r, v_BN_N=(0, 0, 0), sigma_BN=sigma, omega_BN_B=(0, 0, 0))
    return msg


def _run(srp: SolarRadiationPressure, t: float = 0.0) -> None:
    srp.reset(0.0)
    srp.update(t)


def test_cannonball_at_one_au() -> None:
    """|F| = P A Cr exactly 1 AU from the Sun, pointing away from it."""
    r = np.array([0.0, 7000e3, 0.0])
    srp = SolarRadiationPressure(sun_position_N=r + SUN)  # target-Sun distance exactly 1 AU
    i = srp.add_target(_state(r))
    srp.add_cannonball(i, area=2.5, cr=1.3)
    _run(srp)
    np.testing.assert_allclose(srp.force_out_msgs[i].payload.force_S, [-P0 * 2.5 * 1.3, 0, 0],
                               rtol=1e-14, atol=1e-22)
    np.testing.assert_array_equal(srp.torque_out_msgs[i].payload.torque_S, 0.0)


def test_inverse_square_scaling_and_frame_axes() -> None:
    sigma = np.array([0.1, 0.4, -0.2])
    srp = SolarRadiationPressure(sun_position_N=SUN)
    i = srp.add_target(_state(SUN * 0.5, sigma))  # 0.5 AU from the Sun
    srp.add_cannonball(i, 1.0, 1.0)
    _run(srp)
    f_N = np.array([-4.0 * P0, 0.0, 0.0])
    np.testing.assert_allclose(srp.force_out_msgs[i].payload.force_S, mrp_to_dcm(sigma) @ f_N,
                               rtol=1e-13)


@pytest.mark.parametrize("r, lit", [
    ((-7000e3, 0.0, 0.0), False),          # behind the Earth, on the axis
    ((-7000e3, 0.0, 6300e3), False),       # behind, inside the cylinder
    ((-7000e3, 0.0, 6500e3), True),        # behind, outside the cylinder
    ((7000e3, 0.0, 0.0), True),            # day side
    ((0.0, 7000e3, 0.0), True),            # terminator, off the cylinder
])
def test_cylindrical_shadow(r, lit: bool) -> None:
    srp = SolarRadiationPressure(sun_position_N=SUN)
    i = srp.add_target(_state(r))
    srp.add_cannonball(i, 1.0, 1.5)
    srp.add_facet(i, 1.0, (1.0, 0.0, 0.0), specular=0.3, diffuse=0.2)
    _run(srp)
    f = srp.force_out_msgs[i].payload.force_S
    if lit:
        assert np.linalg.norm(f) > 1e-6
    else:
        np.testing.assert_array_equal(f, 0.0)


def test_shadow_can_be_switched_off_and_follows_the_occulter() -> None:
    srp = SolarRadiationPressure(sun_position_N=SUN, eclipse=False)
    srp.add_cannonball(srp.add_target(_state((-7000e3, 0, 0))), 1.0, 1.0)
    _run(srp)
    assert np.linalg.norm(srp.force_out_msgs[0].payload.force_S) > 0
    # Occulter moved away: the same point is lit; moved behind it: in its shadow.
    srp = SolarRadiationPressure(sun_position_N=SUN)
    srp.add_cannonball(srp.add_target(_state((-7000e3, 0, 0))), 1.0, 1.0)
    srp.occulter_state_in_msg.subscribe_to(_state((0.0, 1e8, 0.0)))
    _run(srp)
    assert np.linalg.norm(srp.force_out_msgs[0].payload.force_S) > 0
    srp.occulter_state_in_msg.subscribe_to(_state((0.0, 0.0, 0.0)))
    srp.update(0.0)
    np.testing.assert_array_equal(srp.force_out_msgs[0].payload.force_S, 0.0)


@pytest.mark.parametrize("spec, diff", [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.3, 0.5)])
def test_flat_plate_normal_incidence(spec: float, diff: float) -> None:
    """Normal incidence: F = -P A (1 + rho_s + 2 rho_d / 3) n, for a plate on a rotated frame."""
    sigma = np.array([-0.3, 0.2, 0.5])
    dcm_BN = mrp_to_dcm(sigma)
    n_B = dcm_BN @ np.array([1.0, 0.0, 0.0])  # the normal, in frame axes, faces the Sun (+x of N)
    srp = SolarRadiationPressure(sun_position_N=SUN)
    i = srp.add_target(_state((0.0, 0.0, 0.0), sigma))
    srp.add_facet(i, 4.0, n_B, specular=spec, diffuse=diff)
    _run(srp)
    expected = -P0 * 4.0 * (1.0 + spec + 2.0 * diff / 3.0) * n_B
    np.testing.assert_allclose(srp.force_out_msgs[i].payload.force_S, expected, rtol=1e-13)


def test_flat_plate_oblique_back_side_and_torque() -> None:
    """Oblique incidence against the formula; the back side is dark; offset centroid -> c x F."""
    theta = math.radians(35.0)
    n = np.array([math.cos(theta), math.sin(theta), 0.0])
    s = np.array([1.0, 0.0, 0.0])
    rs, rd, area = 0.25, 0.35, 3.0
    c = np.array([0.5, -1.0, 2.0])
    srp = SolarRadiationPressure(sun_position_N=SUN)
    i = srp.add_target(_state((0.0, 0.0, 0.0)))
    srp.add_facet(i, area, n, specular=rs, diffuse=rd, centroid_B=c)
    srp.add_facet(i, area, -n, specular=rs, diffuse=rd, centroid_B=c)  # dark back side
    _run(srp)
    cos = math.cos(theta)
    f = -P0 * area * cos * ((1 - rs) * s + 2 * (rs * cos + rd / 3) * n)
    np.testing.assert_allclose(srp.force_out_msgs[i].payload.force_S, f, rtol=1e-13)
    np.testing.assert_allclose(srp.torque_out_msgs[i].payload.torque_S, np.cross(c, f),
                               rtol=1e-13)


def test_facets_on_many_targets_sum_per_target() -> None:
    srp = SolarRadiationPressure(sun_position_N=SUN)
    a = srp.add_target(_state((0.0, 0.0, 0.0)))
    b = srp.add_target(_state((0.0, 0.0, 0.0), (0.0, 0.0, math.tan(math.pi / 4))))  # yaw 180
    srp.add_facet(a, 1.0, (1, 0, 0))
    srp.add_facet(b, 1.0, (-1, 0, 0))  # faces +x of N after the yaw
    srp.add_facet(b, 2.0, (1, 0, 0))   # faces away: dark
    srp.add_cannonball(b, 1.0, 2.0)
    _run(srp)
    np.testing.assert_allclose(srp.force_out_msgs[a].payload.force_S, [-P0, 0, 0], rtol=1e-13)
    # In b's axes (x_B = -x_N) the Sun is along -x, forces along +x: plate P0 + cannonball 2 P0.
    np.testing.assert_allclose(srp.force_out_msgs[b].payload.force_S, [3 * P0, 0, 0],
                               rtol=1e-12, atol=1e-20)


def test_sun_from_ephemeris_and_from_a_message() -> None:
    jd0 = 2460389.5
    t = 3600.0 * 7
    r = np.array([0.0, 0.0, 7000e3])  # over the pole: lit all year
    srp = SolarRadiationPressure(epoch_jd=jd0)
    srp.add_cannonball(srp.add_target(_state(r)), 1.0, 1.0)
    _run(srp, t)
    u = sun_position(jd0 + t / 86400.0) - r
    expected = -P0 * (AU / np.linalg.norm(u)) ** 2 * u / np.linalg.norm(u)
    np.testing.assert_allclose(srp.force_out_msgs[0].payload.force_S, expected, rtol=1e-13)
    # The message input takes precedence.
    srp.sun_state_in_msg.subscribe_to(_state(SUN + r))
    srp.update(t)
    np.testing.assert_allclose(srp.force_out_msgs[0].payload.force_S, [-P0, 0, 0],
                               rtol=1e-13, atol=1e-20)


def test_sun_source_required_and_exclusive() -> None:
    srp = SolarRadiationPressure()
    with pytest.raises(ConfigurationError, match="Sun position"):
        srp.reset(0.0)
    with pytest.raises(ConfigurationError, match="not both"):
        SolarRadiationPressure(sun_position_N=SUN, epoch_jd=2451545.0)


@pytest.mark.parametrize("call, name", [
    (lambda s, i: s.add_cannonball(i, -1.0, 1.0), "area"),
    (lambda s, i: s.add_cannonball(i, 1.0, -0.1), "cr"),
    (lambda s, i: s.add_facet(i, -1.0, (0, 0, 1)), "area"),
    (lambda s, i: s.add_facet(i, 1.0, (0, 0, 0)), "normal_B"),
    (lambda s, i: s.add_facet(i, 1.0, (0, 0, 1), specular=1.2), "specular"),
    (lambda s, i: s.add_facet(i, 1.0, (0, 0, 1), diffuse=-0.1), "diffuse"),
    (lambda s, i: s.add_facet(i, 1.0, (0, 0, 1), specular=0.6, diffuse=0.6),
     "specular \\+ diffuse"),
    (lambda s, i: s.add_facet(i, 1.0, (0, 0, 1), centroid_B=(0, math.nan, 0)), "centroid_B"),
    (lambda s, i: s.add_facet(7, 1.0, (0, 0, 1)), "target"),
])
def test_bad_shape_parameters(call, name) -> None:
    srp = SolarRadiationPressure(sun_position_N=SUN)
    i = srp.add_target()
    with pytest.raises(ValueError, match=name):
        call(srp, i)


@pytest.mark.parametrize("kwargs, name", [
    ({"occulting_radius": 0.0}, "occulting_radius"), ({"pressure_1au": -1.0}, "pressure_1au"),
    ({"sun_position_N": (1.0, 2.0)}, "sun_position_N"), ({"epoch_jd": math.nan}, "epoch_jd"),
])
def test_bad_model_parameters(kwargs, name) -> None:
    with pytest.raises(ValueError, match=name):
        SolarRadiationPressure(**kwargs)


def test_r_earth_default_occulter() -> None:
    assert SolarRadiationPressure(sun_position_N=SUN).occulting_radius == R_EARTH
