"""Compliant contact (mbsim.effects.contact, .contact_law, .contact_geometry)."""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mbsim.vehicles
from mbsim import RK4, Scene, Simulation
from mbsim.effects import CompliantContact
from mbsim.effects.contact_law import damping_for_restitution, restitution
from mbsim.errors import (
    ConfigurationError,
    ContactOverlapWarning,
    ContactStiffnessWarning,
    SlowPathWarning,
    UnknownNameError,
    UnsupportedFeatureError,
)
from mbsim.messages import InertialForceAtSiteMsg

BACKENDS = ("mujoco", "pinocchio")
G = 9.81  # m/s^2, the weight force of the tests on a plane

BALL = """<mujoco><worldbody><geom name="floor" type="plane" size="0 0 1"/>
<body name="ball" pos="0 0 0.2"><freejoint/><geom name="ball" type="sphere" size="0.1"
 mass="2"/></body></worldbody></mujoco>"""

BOX = """<mujoco><worldbody><geom name="floor" type="plane" size="0 0 1"/>
<body name="box" pos="0 0 0.1"><freejoint/><geom name="box" type="box" size="0.1 0.1 0.1"
 mass="1"/></body></worldbody></mujoco>"""


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """The warnings every contact run gives (Python path, stiffness note), and the
    deliberate overlaps of the filtering test, asserted elsewhere, kept out of the others."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SlowPathWarning)
        warnings.simplefilter("ignore", ContactStiffnessWarning)
        warnings.simplefilter("ignore", ContactOverlapWarning)
        yield


def _scene(xml: str, backend: str, max_step: float, **law) -> tuple[Scene, CompliantContact]:
    scene = Scene.from_xml_string(xml, backend, integrator=RK4(max_step=max_step))
    contact = CompliantContact(scene, **law)
    scene.add_model_to_dynamics_task(contact)
    return scene, contact


def _weight(scene: Scene, body: str, g: float = G) -> None:
    """A constant weight m g (-z) at the body's CoM: a uniform field's gravity."""
    b = scene.get_body(body)
    weight = InertialForceAtSiteMsg()
    weight.write(None, 0.0, force_N=[0.0, 0.0, -b.mass_properties_out_msg.payload.mass * g])
    scene.add_inertial_force_actuator(f"weight_{body}", b.get_center_of_mass()
                                      ).force_in_msg.subscribe_to(weight)


def _sim(scene: Scene, period: float) -> Simulation:
    sim = Simulation(progress=False)
    sim.add_task("ticks", period)
    sim.add_model_to_task("ticks", scene)
    return sim


# -- the law -------------------------------------------------------------------------

@pytest.mark.parametrize("p", [1.0, 1.5])
@pytest.mark.parametrize("x", [0.05, 0.5, 2.0])
def test_restitution_closed_form_matches_the_ode(p: float, x: float) -> None:
    """m delta'' = -k delta^p (1 + d delta'), integrated to separation (an
    independent check of the relation d v0 (1 + e) = ln((1 + d v0)/(1 - e d v0)))."""
    m, k, v0 = 3.0, 2.0e3, 1.5
    d = x / v0

    def rhs(t, y):
        return [y[1], -k * max(y[0], 0.0) ** p * (1.0 + d * y[1]) / m]

    def leave(t, y):
        return y[0]
    leave.terminal, leave.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 10.0), [0.0, v0], events=leave, rtol=1e-12, atol=1e-14,
                    method="DOP853")
    e_ode = -sol.y_events[0][0][1] / v0
    assert restitution(d, v0) == pytest.approx(e_ode, rel=1e-8)
    assert damping_for_restitution(e_ode, v0) == pytest.approx(d, rel=1e-6)


def test_restitution_limits() -> None:
    assert restitution(0.0, 2.0) == 1.0
    x = 1e-4  # e = 1 - 2x/3 + O(x^2)
    assert restitution(x, 1.0) == pytest.approx(1.0 - 2.0 * x / 3.0, abs=1e-8)


@pytest.mark.parametrize("law, name", [
    ({"stiffness": -1.0}, "stiffness"), ({"stiffness": math.inf}, "stiffness"),
    ({"damping": -0.1}, "damping"), ({"friction": math.nan}, "friction"),
    ({"slip_velocity": 0.0}, "slip_velocity"), ({"exponent": 0.5}, "exponent"),
])
def test_bad_parameters_are_refused_by_name(law, name) -> None:
    scene = Scene.from_xml_string(BALL)
    with pytest.raises(ConfigurationError, match=name):
        CompliantContact(scene, **law)
    contact = CompliantContact(Scene.from_xml_string(BALL))
    with pytest.raises(ConfigurationError, match=rf"\('ball', 'floor'\).*{name}"):
        contact.set_pair_parameters("ball", "floor", **law)
    with pytest.raises(UnknownNameError, match="floor"):
        contact.set_pair_parameters("ball", "flor")


# -- physics on both backends -----------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
def test_sphere_rebounds_with_the_laws_restitution(backend: str) -> None:
    """A sphere meets a plane at v0 (no gravity, no friction) and leaves at e(d v0) v0."""
    v0, d = 1.0, 0.5
    scene, contact = _scene(BALL, backend, 1e-4, stiffness=1e4, damping=d, friction=0.0)
    ball = scene.get_body("ball")
    ball.set_position([0.0, 0.0, 0.1 + 0.005])
    ball.set_velocity([0.0, 0.0, -v0])
    sim = _sim(scene, 0.01)
    with _quiet():
        sim.run(until=0.08)  # touch at 5 ms, contact lasts ~ pi / sqrt(k/m) = 44 ms
    state = ball.get_origin().state_out_msg.payload
    assert len(contact.points.depth) == 0 and state.r_BN_N[2] > 0.1
    assert state.v_BN_N[2] / v0 == pytest.approx(restitution(d, v0), rel=1e-3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_block_sliding_on_a_plane_decelerates_at_mu_g(backend: str) -> None:
    k, mu = 1.0e4, 0.3
    scene, contact = _scene(BOX, backend, 5e-4, stiffness=k, damping=40.0, friction=mu,
                            slip_velocity=1e-5)
    _weight(scene, "box")
    box = scene.get_body("box")
    box.set_position([0.0, 0.0, 0.1 - G / (4 * k)])  # at its static depth
    box.set_velocity([1.0, 0.0, 0.0])
    sim = _sim(scene, 0.05)
    v = box.get_origin().state_out_msg.payload.v_BN_N
    with _quiet():
        sim.run(until=0.15)  # the pitch transient of the friction torque decays
        v1 = float(v[0])
        sim.run(until=0.3)  # still sliding: it stops at 1 / (mu g) = 0.34 s
        v2 = float(v[0])
    assert (v2 - v1) / 0.15 == pytest.approx(-mu * G, rel=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_box_resting_on_a_plane_carries_its_weight(backend: str) -> None:
    k = 1.0e4
    scene, contact = _scene(BOX, backend, 5e-4, stiffness=k, damping=40.0, friction=0.5,
                            slip_velocity=1e-2)
    _weight(scene, "box")
    sim = _sim(scene, 0.1)
    with _quiet():
        sim.run(until=0.5)
    points = contact.points
    assert len(points.depth) == 4  # its corners
    assert contact.stiffness_limited_step > 5e-4  # the step resolves the contact
    assert points.normal_force.sum() == pytest.approx(1.0 * G, rel=1e-6)
    np.testing.assert_allclose(points.depth, G / (4 * k), rtol=1e-6)


TWO_BODIES = """<mujoco><worldbody>
<body name="a" pos="0 0 0"><freejoint/><geom name="a" type="box" size="0.2 0.1 0.15"
 mass="3"/></body>
<body name="b" pos="0.5 0.08 0.05"><freejoint/><geom name="b" type="capsule"
 size="0.05 0.1" euler="0.3 0.2 0" mass="1.5"/></body></worldbody></mujoco>"""


def _two_body_run(backend: str) -> tuple[Scene, list[np.ndarray]]:
    """b hits a off-centre and spinning, with friction; the states at the ticks."""
    scene, _ = _scene(TWO_BODIES, backend, 2e-4, stiffness=2e4, damping=0.3, friction=0.4,
                      slip_velocity=1e-3)
    scene.get_body("b").set_velocity([-1.0, 0.0, 0.0])
    scene.get_body("b").set_attitude_rate([1.0, -2.0, 3.0])
    scene.get_body("a").set_attitude_rate([0.0, 0.5, 0.0])
    sim = _sim(scene, 0.02)
    states = []
    with _quiet():
        for i in range(1, 21):
            sim.run(until=0.02 * i)
            states.append(scene.y.copy())
    return scene, states


def test_free_two_body_collision_conserves_momentum() -> None:
    scene, _ = _scene(TWO_BODIES, "mujoco", 2e-4, stiffness=2e4, damping=0.3, friction=0.4)
    scene.get_body("b").set_velocity([-1.0, 0.0, 0.0])
    scene.get_body("b").set_attitude_rate([1.0, -2.0, 3.0])
    scene.get_body("a").set_attitude_rate([0.0, 0.5, 0.0])
    sim = _sim(scene, 0.02)
    com = scene.com_state_out_msg.payload
    contact = scene.dynamics_models[0]
    with _quiet():
        sim.initialize()
        p0 = com.mass * com.v_CN_N.copy()
        sim.run(until=0.4)  # they touch at about 0.25 s
    assert len(contact.points.depth) == 0  # apart again
    a = scene.get_body("a").get_origin().state_out_msg.payload.v_BN_N
    assert np.linalg.norm(a) > 0.1  # a was hit
    np.testing.assert_allclose(com.mass * com.v_CN_N, p0, rtol=0, atol=1e-10 * np.linalg.norm(p0))


def test_backends_agree() -> None:
    (mj, y_mj), (pin, y_pin) = _two_body_run("mujoco"), _two_body_run("pinocchio")
    assert mj.state_names() == pin.state_names()
    for a, b in zip(y_mj, y_pin):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


# -- filtering --------------------------------------------------------------------------

FILTERS = """<mujoco>
<worldbody>
  <geom name="floor" type="plane" size="0 0 1"/>
  <body name="post" pos="0 0 0.05"><geom name="post" type="box" size="0.1 0.1 0.1"/></body>
  <body name="base" pos="1 0 0.05"><freejoint/>
    <geom name="base1" type="box" size="0.1 0.1 0.1"/>
    <geom name="base2" type="sphere" size="0.1" pos="0.05 0 0"/>
    <body name="arm" pos="0.1 0 0"><joint type="hinge" axis="0 0 1"/>
      <geom name="arm" type="capsule" size="0.04 0.1" euler="0 90 0" pos="0.05 0 0"/>
      <body name="hand" pos="0.15 0 0"><joint type="hinge" axis="0 1 0"/>
        <geom name="hand" type="sphere" size="0.08"/>
        <body name="finger" pos="0 0 0"><geom name="finger" type="sphere" size="0.05"
          pos="-0.1 0 0"/></body>
      </body>
    </body>
    <geom name="ghost" type="sphere" size="0.3" contype="0" conaffinity="0"/>
  </body>
  <body name="rock" pos="1.3 0 0.05"><freejoint/><geom name="rock" type="sphere" size="0.08"/>
  </body>
  <body name="pebble" pos="0.1 0 0.1"><freejoint/><geom name="pebble" type="sphere"
    size="0.03"/></body>
</worldbody>
<contact><exclude body1="rock" body2="hand"/></contact>
</mujoco>"""


def _pairs(names1, names2) -> set[frozenset[str]]:
    return {frozenset(p) for p in zip(names1, names2)}


@pytest.mark.parametrize("filterparent", [True, False])
def test_filtering_is_mujocos(filterparent: bool) -> None:
    """The pairs in contact are those MuJoCo's own mj_collision finds on the vehicle
    (parent-child and welded bodies, a body's own geoms, contype/conaffinity,
    <exclude>, static geoms among themselves), and the expected ones."""
    xml = FILTERS if filterparent else FILTERS.replace(
        "<worldbody>", '<option><flag filterparent="disable"/></option><worldbody>', 1)
    scene = Scene.from_xml_string(xml)
    contact = CompliantContact(scene)
    scene.add_model_to_dynamics_task(contact)
    with _quiet():
        _sim(scene, 0.1).initialize()
    found = _pairs(contact.points.geom1, contact.points.geom2)
    m = scene.vehicle.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(m.ngeom)]
    mj = _pairs(*zip(*[(names[g1], names[g2]) for (g1, g2), dist
                       in zip(d.contact.geom, d.contact.dist) if dist < 0]))
    assert found == mj
    # Never: a body's own geoms (base1-base2), a welded body (finger-hand), the
    # ghost (contype 0), static geoms (post-floor), the <exclude> (hand-rock). The
    # finger, welded to the hand, touches the base (its grandparent) but, as part
    # of the hand, not the arm (its parent), unless filterparent is disabled.
    expected = {frozenset(p) for p in [("floor", "base1"), ("floor", "base2"),
                                       ("floor", "hand"), ("floor", "rock"),
                                       ("post", "pebble"), ("arm", "rock"),
                                       ("finger", "base1"), ("finger", "base2")]}
    if not filterparent:
        expected |= {frozenset(p) for p in [("arm", "base1"), ("arm", "base2"),
                                            ("arm", "hand"), ("arm", "finger")]}
    assert found == expected
    for g1, g2, reason in [("base1", "base2", "on one body"), ("hand", "finger", "welded together"),
                           ("post", "floor", "both are static"), ("ghost", "floor", "contype"),
                           ("hand", "rock", "<exclude>")]:
        with pytest.raises(ConfigurationError, match=f"{g1!r} and {g2!r} never touch.*{reason}"):
            contact.set_pair_parameters(g1, g2, stiffness=1.0)
    contact.set_pair_parameters("hand", "base1", stiffness=1.0)  # they may touch


# -- stiffness reporting -----------------------------------------------------------------

def test_stiffness_limited_step_is_reported_and_warned_of() -> None:
    k, m = 1.0e4, 2.0
    scene, contact = _scene(BALL, "mujoco", 0.05, stiffness=k, damping=0.0, friction=0.0)
    ball = scene.get_body("ball")
    ball.set_position([0.0, 0.0, 0.1 - 0.001])  # resting in contact: k_l = k, m_eff = m
    sim = _sim(scene, 0.1)
    assert contact.stiffness_limited_step == math.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SlowPathWarning)
        with pytest.warns(ContactStiffnessWarning, match=r"0\.0283 s.*max_step = 0\.05 s"):
            sim.initialize()
    assert contact.stiffness_limited_step == pytest.approx(2.0 / math.sqrt(k / m), rel=1e-12)
    assert "[python] contact: contact detection is MuJoCo's mj_collision" in sim.describe()


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_sliding_sphere_rolls_at_five_sevenths_of_its_speed(backend: str) -> None:
    """Friction at the contact point spins a sliding sphere up until it rolls;
    angular momentum about the contact point is conserved whatever the friction
    law, so it rolls at v0 / (1 + I / (m a^2)) (5/7 v0 for a = R), with a = R -
    delta / 2 the arm to MuJoCo's contact point, midway in the overlap of depth
    delta = m g / k. The torque about the origin the contact applies is what
    turns it."""
    k, m, R, v0 = 1.0e4, 2.0, 0.1, 1.0
    scene, contact = _scene(BALL, backend, 2e-4, stiffness=k, damping=40.0, friction=0.5,
                            slip_velocity=1e-2)
    _weight(scene, "ball")
    ball = scene.get_body("ball")
    depth = m * G / k
    ball.set_position([0.0, 0.0, R - depth])
    ball.set_velocity([v0, 0.0, 0.0])
    sim = _sim(scene, 0.1)
    with _quiet():
        sim.run(until=0.5)  # rolling from 0.5 v0 * 2 / 7 / (mu g) = 0.06 s on
    assert contact.stiffness_limited_step > 4 * 2e-4  # friction's limit, 1.2 ms, resolved
    state = ball.get_origin().state_out_msg.payload
    a = R - depth / 2.0
    v = v0 / (1.0 + 0.4 * R**2 / a**2)
    assert state.v_BN_N[0] == pytest.approx(v, rel=1e-6)
    assert state.omega_BN_B[1] * a == pytest.approx(v, rel=1e-6)  # rolling: no slip


MESH = """<mujoco><asset><mesh name="cube" vertex="-.1 -.1 -.1  .1 -.1 -.1  -.1 .1 -.1
  .1 .1 -.1  -.1 -.1 .1  .1 -.1 .1  -.1 .1 .1  .1 .1 .1"/>
  <hfield name="bumps" nrow="3" ncol="3" size="1 1 0.1 0.1"/></asset>
<worldbody><geom name="floor" type="plane" size="0 0 1"/>
<body name="m" pos="0 0 0.099" euler="0.1 0.2 0"><freejoint/><geom name="mesh" type="mesh"
  mesh="cube" mass="1"/></body>
<body name="b" pos="1 0 0.099" euler="0.1 0.2 0"><freejoint/><geom name="box" type="box"
  size=".1 .1 .1" mass="1"/></body></worldbody></mujoco>"""


def test_a_mesh_touches_as_the_primitive_it_draws_and_a_height_field_is_refused() -> None:
    """A cube mesh and a box of the same size and pose on a plane: the same four
    corner contacts (to MuJoCo's float32 mesh vertices)."""
    scene = Scene.from_xml_string(MESH)
    contact = CompliantContact(scene)
    scene.add_model_to_dynamics_task(contact)
    with _quiet():
        _sim(scene, 0.1).initialize()
    p = contact.points
    mesh = np.array([g == "mesh" for g in p.geom2])
    assert mesh.sum() == 4 and (~mesh).sum() == 4
    np.testing.assert_allclose(np.sort(p.normal_force[mesh]), np.sort(p.normal_force[~mesh]),
                               rtol=1e-5)
    bumpy = Scene.from_xml_string(MESH.replace(
        '<geom name="floor" type="plane" size="0 0 1"/>',
        '<body name="ground"><freejoint/><geom name="bumps" type="hfield" hfield="bumps"/>'
        '</body>'))
    with pytest.raises(UnsupportedFeatureError, match="'bumps' is a hfield"):
        CompliantContact(bumpy)


def test_geoms_deep_in_each_other_at_the_start_are_warned_of() -> None:
    """The reaction-wheel vehicle's wheels overlap (siblings: MuJoCo would collide
    them too); a box resting at its static depth is no news."""
    scene = Scene.from_file(Path(mbsim.vehicles.__file__).parent / "reaction_wheels.xml")
    scene.add_model_to_dynamics_task(CompliantContact(scene))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SlowPathWarning)
        warnings.simplefilter("ignore", ContactStiffnessWarning)
        with pytest.warns(ContactOverlapWarning, match=r"\(body 'rw1'\).*\(body 'rw2'\) "
                          r"overlap by 0\.11 m at the start.*<exclude body1=\"rw1\""):
            _sim(scene, 0.1).initialize()
        scene, _ = _scene(BOX, "mujoco", 1e-3)
        scene.get_body("box").set_position([0.0, 0.0, 0.099])
        warnings.simplefilter("error", ContactOverlapWarning)
        _sim(scene, 0.1).initialize()
