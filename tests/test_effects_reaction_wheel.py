"""ReactionWheel: friction spin-down, speed limit and imbalance jitter, both backends."""

import math

import numpy as np
import pytest

from mbsim import RK4, Scene, Simulation
from mbsim.effects import ReactionWheel
from mbsim.errors import ConfigurationError
from mbsim.messages import SingleActuatorMsg

BACKENDS = ["mujoco", "pinocchio"]
I_BUS = (100.0, 100.0, 80.0)  # kg m^2, about the common centre of mass
J_S, J_T = 0.04, 0.02  # kg m^2: wheel spin and transverse inertia
M_BUS, M_WHEEL = 50.0, 2.0  # kg
VEHICLE = f"""<mujoco><worldbody><body name="bus"><freejoint/>
<inertial pos="0 0 0" mass="{M_BUS}" diaginertia="{I_BUS[0]} {I_BUS[1]} {I_BUS[2]}"/>
<body name="wheel"><joint name="spin" type="hinge" axis="0 0 1"/>
<inertial pos="0 0 0" mass="{M_WHEEL}" diaginertia="{J_T} {J_T} {J_S}"/></body>
</body></worldbody></mujoco>"""
# The hinge torque accelerates the wheel (J_S) and, reacted, the bus (I_BUS[2])
# about the common axis: the relative speed sees the two in series.
J_EFF = 1.0 / (1.0 / J_S + 1.0 / I_BUS[2])


def wheel_run(backend, step, duration, omega0, command=0.0, **wheel_args):
    scene = Scene.from_xml_string(VEHICLE, backend=backend, integrator=RK4())
    joint = scene.get_body("wheel").get_scalar_joint("spin")
    joint.set_velocity(omega0)
    wheel = ReactionWheel(joint, **wheel_args)
    cmd = SingleActuatorMsg("cmd")
    cmd.write(time=0.0, input=command)
    wheel.motor_torque_cmd_in_msg.subscribe_to(cmd)
    scene.add_model_to_dynamics_task(wheel)
    speed = joint.state_dot_out_msg.recorder()
    bus = scene.get_body("bus").get_center_of_mass().state_out_msg.recorder()
    sim = Simulation(progress=False)
    sim.add_task("dynamics", step)
    sim.add_model_to_task("dynamics", scene)
    sim.add_model_to_task("dynamics", speed, priority=-1)
    sim.add_model_to_task("dynamics", bus, priority=-1)
    sim.run(duration)
    return speed.times, speed.state, bus


@pytest.mark.parametrize("backend", BACKENDS)
def test_spin_down_under_friction_is_the_closed_form(backend):
    c_c, c_v, omega0 = 0.002, 1e-5, 200.0
    t, omega, _ = wheel_run(backend, 1.0, 1500.0, omega0, coulomb_friction=c_c,
                            viscous_friction=c_v)
    ratio = c_c / c_v
    expected = (omega0 + ratio) * np.exp(-c_v * t / J_EFF) - ratio
    assert omega[-1] < 0.7 * omega0  # a real spin-down, well away from zero
    # RK4 at 1 s on a rate of c_v / J = 2.5e-4 1/s: truncation ~1e-16 per step;
    # what is left is the rounding of 1500 steps (4e-15 measured).
    np.testing.assert_allclose(omega, expected, rtol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_stopped_wheel_stays_stopped(backend):
    # Below omega_0 the friction is linear (time constant J omega_0 / c_c = 8 s,
    # resolved by the 1 s step): the wheel stops without reversing.
    c_c, omega0 = 0.002, 2.0
    t, omega, _ = wheel_run(backend, 1.0, 120.0, omega0, coulomb_friction=c_c,
                            friction_linear_below=0.4)
    assert omega.min() >= 0.0
    assert omega[-1] < 1e-3
    stop = omega0 * J_EFF / c_c  # 40 s of constant Coulomb deceleration down to 0
    k = np.searchsorted(t, stop - 10.0)
    assert omega[k] > 0.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_motor_stops_at_the_speed_limit(backend):
    u, omega_max, step = 0.01, 50.0, 0.5
    t, omega, _ = wheel_run(backend, step, 300.0, 0.0, command=0.05, u_max=u,
                            omega_max=omega_max)
    rate = u / J_EFF
    below = t < omega_max / rate - step
    np.testing.assert_allclose(omega[below], rate * t[below], rtol=1e-9)  # saturated at u_max
    assert omega.max() <= omega_max + rate * step  # at most one step past the limit
    assert omega[-1] >= omega_max - 1e-9


def circling_amplitude(t, x, omega):
    """Amplitude of the part of x(t) turning at omega: least squares on
    a + b t + c cos(omega t) + d sin(omega t) (the offset set by the initial
    condition drifts slowly, as the bus nutates)."""
    basis = np.column_stack([np.ones_like(t), t, np.cos(omega * t), np.sin(omega * t)])
    coef = np.linalg.lstsq(basis, x, rcond=None)[0]
    return math.hypot(coef[2], coef[3])


@pytest.mark.parametrize("backend", BACKENDS)
def test_imbalance_jitter_shakes_the_bus(backend):
    # A force U_s Omega^2 and a torque U_d Omega^2 turning with the wheel at Omega.
    # The bus's velocity circles with radius U_s Omega / M. Its transverse rate
    # w = w_x + i w_y obeys I_t dw/dt - i h w = U_d Omega^2 e^(i Omega t) (Euler's
    # equations with the wheel's momentum h = J_S Omega along the spin axis), so
    # it circles with radius U_d Omega / (I_t - J_S).
    U_s, U_d, omega0 = 1e-4, 2e-5, 100.0
    period = 2 * math.pi / omega0
    _, _, bus = wheel_run(backend, period / 64, 4 * period, omega0, static_imbalance=U_s,
                          dynamic_imbalance=U_d)
    t = bus.times
    # rtol 1e-5: RK4 at 64 steps per turn errs by (2 pi / 64)^4 / 120 ~ 1e-6, the
    # fit's neglected curvature of the drifting offset by less (3.5e-7 measured).
    np.testing.assert_allclose(circling_amplitude(t, bus.v_BN_N[:, 0], omega0),
                               U_s * omega0 / (M_BUS + M_WHEEL), rtol=1e-5)
    for k in (0, 1):
        np.testing.assert_allclose(circling_amplitude(t, bus.omega_BN_B[:, k], omega0),
                                   U_d * omega0 / (I_BUS[0] + J_T - J_S), rtol=1e-5)


def test_bad_parameters_are_named():
    scene = Scene.from_xml_string(VEHICLE)
    joint = scene.get_body("wheel").get_scalar_joint("spin")
    for kwargs, name in [({"coulomb_friction": -1.0}, "coulomb_friction"),
                         ({"viscous_friction": math.nan}, "viscous_friction"),
                         ({"omega_max": 0.0}, "omega_max"), ({"u_max": -1.0}, "u_max"),
                         ({"friction_linear_below": 0.0}, "friction_linear_below"),
                         ({"static_imbalance": -1e-4}, "static_imbalance"),
                         ({"imbalance_direction_W": [0.0, 0.0, 1.0]}, "imbalance_direction_W")]:
        with pytest.raises(ConfigurationError, match=name):
            ReactionWheel(joint, **kwargs)
    with pytest.raises(ConfigurationError, match="hinge"):
        ReactionWheel(scene.get_body("bus"))
