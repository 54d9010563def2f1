"""Trajectory profiles and interpolator models against closed forms.

Numerical-derivative tolerances: inside one phase a profile is a polynomial
of degree <= 2 (trapezoid) or 3 (cubic), for which the central difference
(f(t+h) - f(t-h)) / 2h is exact for degree 2 and off by f''' h^2 / 6 for the
cubic; the rest is rounding, 2 eps |f| / (2h). Points closer than h to a
phase boundary are skipped (the acceleration jumps there).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, interp1d

from mbsim import Simulation
from mbsim.fsw import (
    ArrayMsg,
    CubicProfile,
    TableInterpolator,
    TrapezoidalProfile,
    generate_profiles,
)

EPS = np.finfo(float).eps

# The paper's panel deployment: pi -> 0 at 0.05 deg/s, 1e-4 deg/s^2.
V_MAX, A_MAX = np.deg2rad(0.05), np.deg2rad(1e-4)


def test_trapezoid_reaches_target_exactly_at_computed_time():
    p = TrapezoidalProfile(np.pi, 0.0, V_MAX, A_MAX, t_start=5400.0)
    assert not p.triangular
    assert p.t_end == 5400.0 + np.pi / V_MAX + V_MAX / A_MAX
    assert p.duration == pytest.approx(4100.0, rel=1e-12)  # 3600 s coast-equivalent + 500 s
    for t in (p.t_end, np.array([p.t_end])):
        assert np.all(p.position(t) == 0.0)
        assert np.all(p.velocity(t) == 0.0)
        assert np.all(p.acceleration(t) == 0.0)
    # Held before and after, exactly.
    assert p.position(5399.999) == np.pi and p.velocity(5399.999) == 0.0
    late = np.array([p.t_end + 1e-9, p.t_end + 1e4])
    np.testing.assert_array_equal(p.position(late), 0.0)
    np.testing.assert_array_equal(p.velocity(late), 0.0)
    # The plateau is at -v_max (moving down), and continuity at the end.
    assert p.velocity(5400.0 + 2000.0) == -V_MAX
    assert p.position(p.t_end - 1e-6) == pytest.approx(0.0, abs=1e-15)


def test_triangular_profile():
    d, v, a = 0.1, 1.0, 2.0  # v^2 / a = 0.5 > d: v_max is never reached
    p = TrapezoidalProfile(0.3, 0.3 + d, v, a, t_start=1.0)
    assert p.triangular
    t_half = np.sqrt(p.distance / a)  # distance = |0.4 - 0.3|, 0.1 up to rounding
    assert p.duration == 2 * t_half
    assert p.v_peak == pytest.approx(np.sqrt(a * d), rel=1e-15)
    assert p.velocity(1.0 + t_half) == pytest.approx(np.sqrt(a * d), rel=1e-14)
    assert p.position(1.0 + t_half) == pytest.approx(0.3 + d / 2, abs=1e-15)
    assert p.position(p.t_end) == 0.3 + d and p.velocity(p.t_end) == 0.0


def test_zero_distance_profile_holds():
    p = TrapezoidalProfile(1.0, 1.0, 1.0, 1.0, t_start=2.0)
    assert p.duration == 0.0
    np.testing.assert_array_equal(p.position(np.array([0.0, 2.0, 5.0])), 1.0)
    np.testing.assert_array_equal(p.velocity(np.array([0.0, 2.0, 5.0])), 0.0)


def phase_safe_times(p, boundaries, h, n, rng):
    t = rng.uniform(p.t_start - 100 * h, p.t_end + 100 * h, n)
    keep = np.all(np.abs(t[:, None] - np.asarray(boundaries)[None, :]) > 2 * h, axis=1)
    return t[keep]


@pytest.mark.parametrize("final", [0.0, 2 * np.pi])
def test_trapezoid_velocity_is_derivative_of_position(final):
    rng = np.random.default_rng(3)
    p = TrapezoidalProfile(np.pi, final, V_MAX, A_MAX, t_start=10.0)
    h = 1e-2
    t = phase_safe_times(p, [p.t_start, p._t1, p._t2, p.t_end], h, 4000, rng)
    dp = (p.position(t + h) - p.position(t - h)) / (2 * h)
    dv = (p.velocity(t + h) - p.velocity(t - h)) / (2 * h)
    # Rounding: 2 eps * 2 pi / (2 h) ~ 1e-13 rad/s; velocities ~ 1e-3 rad/s.
    np.testing.assert_allclose(dp, p.velocity(t), rtol=0, atol=1e-11)
    np.testing.assert_allclose(dv, p.acceleration(t), rtol=0, atol=1e-13)


def test_scalar_and_array_paths_agree():
    rng = np.random.default_rng(4)
    for p in (TrapezoidalProfile(np.pi, 0.0, V_MAX, A_MAX, t_start=3.0),
              TrapezoidalProfile(-1.0, -0.9, 1.0, 2.0), CubicProfile(0.5, -2.0, 7.0, 1.0)):
        t = np.concatenate([rng.uniform(p.t_start - 1, p.t_end + 1, 500),
                            [p.t_start, p.t_end]])
        for k in (0, 1, 2):
            np.testing.assert_array_equal(p.evaluate(t, k), [p.evaluate(x, k) for x in t])


@pytest.mark.parametrize("profile", [
    TrapezoidalProfile(np.pi, 0.0, V_MAX, A_MAX, t_start=3.0),  # trapezoid, moving down
    TrapezoidalProfile(0.3, 0.4, 1.0, 2.0, t_start=1.0),  # triangle
])
def test_trapezoid_rate_integrates_to_the_distance(profile):
    """integral of x' over the motion = final - initial, and of x'' = 0. Per phase
    the rate is linear (the acceleration constant), so the midpoint rule is exact:
    only rounding remains, ~1e-16 relative per phase."""
    p = profile
    edges = np.array([p.t_start, p._t1, p._t2, p.t_end])
    widths, mids = np.diff(edges), (edges[:-1] + edges[1:]) / 2
    area = np.sum(widths * p.velocity(mids))
    assert area == pytest.approx(p.final - p.initial, rel=1e-13)
    assert np.sum(widths * p.acceleration(mids)) == pytest.approx(0.0, abs=1e-15 * p.v_peak)


def test_cubic_rate_integrates_to_the_distance():
    """The rate is quadratic in t: Simpson's rule over [t_start, t_end] is exact."""
    p = CubicProfile(0.5, -2.0, 7.0, 1.0)
    rates = p.velocity(np.array([p.t_start, p.t_start + p.duration / 2, p.t_end]))
    area = p.duration / 6 * (rates[0] + 4 * rates[1] + rates[2])
    assert area == pytest.approx(p.final - p.initial, rel=1e-15)


def test_cubic_profile():
    x0, x1, T, ts = 0.5, -2.0, 7.0, 1.0
    p = CubicProfile(x0, x1, T, ts)
    assert p.t_end == ts + T
    assert p.position(p.t_end) == x1 and p.velocity(p.t_end) == 0.0
    assert p.position(ts) == x0 and p.velocity(ts) == 0.0
    assert p.position(ts + T / 2) == pytest.approx((x0 + x1) / 2, abs=1e-15)
    # Peak rate 3 d / (2 T) at the midpoint.
    assert p.velocity(ts + T / 2) == pytest.approx(1.5 * (x1 - x0) / T, rel=1e-15)
    h = 1e-4
    t = np.linspace(ts + 2 * h, p.t_end - 2 * h, 1000)
    dp = (p.position(t + h) - p.position(t - h)) / (2 * h)
    # Truncation x''' h^2 / 6 = 12 |d| / T^3 h^2 / 6 ~ 1.5e-10; rounding 2 eps 2 / 2h ~ 4e-12.
    np.testing.assert_allclose(dp, p.velocity(t), rtol=0, atol=1e-9)
    dv = (p.velocity(t + h) - p.velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(dv, p.acceleration(t), rtol=0, atol=1e-9)


def test_generate_profiles_and_interpolators_in_a_task():
    pos, vel = generate_profiles(np.pi, 0.0, V_MAX, A_MAX, time_offset=100.0)
    profile = pos.profile
    assert vel.profile is profile and profile.t_start == 100.0
    rec_p, rec_v = pos.interpolated_out_msg.recorder(), vel.interpolated_out_msg.recorder()
    sim = Simulation(progress=False)
    sim.add_task("ref", 50.0)
    sim.add_model_to_task("ref", pos)
    sim.add_model_to_task("ref", vel)
    sim.add_model_to_task("ref", rec_p)
    sim.add_model_to_task("ref", rec_v)
    sim.run(profile.t_end + 100.0)
    t = rec_p.times
    np.testing.assert_array_equal(rec_p.state, profile.position(t))
    np.testing.assert_array_equal(rec_v.state, profile.velocity(t))
    assert rec_p.state[-1] == 0.0 and rec_v.state[-1] == 0.0


def test_table_interpolator_kinds():
    times = np.array([0.0, 1.0, 2.5, 4.0])
    values = np.array([1.0, -1.0, 2.0, 0.5])
    t = np.linspace(-1.0, 5.0, 601)
    inside = np.clip(t, 0.0, 4.0)
    expected = {
        "previous": interp1d(times, values, kind="previous")(inside),
        "linear": np.interp(t, times, values),
        "spline": CubicSpline(times, values)(inside),
    }
    for kind, ref in expected.items():
        table = TableInterpolator(times, values, kind=kind)
        # interp1d and np.interp use other (equivalent) formulas: rounding ~1e-16.
        np.testing.assert_allclose(table.evaluate(t), ref, rtol=0, atol=1e-14)
        np.testing.assert_allclose([table._scalar_value(x) for x in t], ref, rtol=0, atol=1e-14)
        table.reset(0.0)
        for x in (0.0, 2.5, 4.0, 9.0):  # exact at the table times, ends held
            table.update(x)
            assert float(table.interpolated_out_msg.read().state) == pytest.approx(
                values[min(np.searchsorted(times, x), 3)], abs=1e-15)


def test_table_interpolator_vector_values():
    times = np.array([0.0, 2.0])
    values = np.array([[0.0, 10.0, -1.0], [1.0, 20.0, 1.0]])
    table = TableInterpolator(times, values, kind="linear")
    assert isinstance(table.interpolated_out_msg, ArrayMsg.of(3))
    table.reset(0.0)
    table.update(0.5)
    np.testing.assert_allclose(table.interpolated_out_msg.read().values, [0.25, 12.5, -0.5],
                               rtol=0, atol=1e-15)
    np.testing.assert_array_equal(table.evaluate([-1.0, 3.0]), values)
