"""User events: located to 1 ns on fixed-step and adaptive integrators; terminal events."""

import math

import numpy as np
import pytest

from mbsim import DOP853, RK4, DynamicObject, Model, Scene, Simulation
from mbsim.errors import ConfigurationError, NonFiniteError
from mbsim.messages import ForceAtSiteMsg

FREE = """<mujoco><worldbody><body name="b"><freejoint/>
<inertial pos="0 0 0" mass="4" diaginertia="1 1 1"/></body></worldbody></mujoco>"""
X0, V0, A, X_E = -3.0, 0.2, 0.5, 1.0  # m, m/s, m/s^2, m


def pushed(backend, step, integrator=None):
    """A body under a constant force: x(t) = X0 + V0 t + A t^2 / 2."""
    scene = Scene.from_xml_string(FREE, backend=backend, integrator=integrator or RK4())
    body = scene.get_body("b")
    body.set_position([X0, 0.0, 0.0])
    body.set_velocity([V0, 0.0, 0.0])
    com = body.get_center_of_mass()
    act = scene.add_force_actuator("push", com)
    force = ForceAtSiteMsg("force")
    force.write(time=0.0, force_S=[4.0 * A, 0.0, 0.0])
    act.force_in_msg.subscribe_to(force)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", step)
    sim.add_model_to_task("dynamics", scene)
    return sim, scene, com.state_out_msg


# x reaches X_E at the positive root of X0 - X_E + V0 t + A t^2 / 2 = 0.
T_CROSS = (-V0 + math.sqrt(V0**2 - 2 * A * (X0 - X_E))) / A


# A recorder of every write of a kinematics output runs the scene in Python: expected.
@pytest.mark.filterwarnings("ignore::mbsim.errors.SlowPathWarning")
@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
@pytest.mark.parametrize("integrator", [None, DOP853(rtol=1e-12, atol=1e-12)],
                         ids=["RK4", "DOP853"])
def test_terminal_event_stops_the_run_at_the_crossing(backend, integrator):
    # RK4 and DOP853 integrate a constant acceleration exactly, so the numerical
    # crossing is the analytic one (to round-off): the event must land on the
    # first nanosecond after it.
    sim, scene, state = pushed(backend, 0.7, integrator)
    event = sim.add_event("reach", lambda t: state.payload.r_BN_N[0] - X_E, direction=1,
                          terminal=True)
    ticks = state.recorder()
    sim.add_model_to_task("dynamics", ticks, priority=-1)
    writes = state.recorder()  # in no task: every accepted write
    sim.run(100.0)
    assert len(event.times) == 1
    assert 0.0 <= event.times[0] - T_CROSS <= 1.01e-9
    assert sim.time == event.times[0] == scene.time
    assert state.payload.r_BN_N[0] == pytest.approx(X_E, abs=1e-8)
    # Recorders: the ticks before the event, and every accepted write up to it.
    assert ticks.times[-1] == pytest.approx(math.floor(T_CROSS / 0.7) * 0.7, abs=1e-9)
    assert writes.times[-1] == event.times[0]
    assert np.all(np.diff(writes.times) > 0)
    assert writes.r_BN_N[-1, 0] == pytest.approx(X_E, abs=1e-8)
    # The run goes on from the event, to the same ticks as without it.
    sim.run(7.0)
    assert sim.time == pytest.approx(7.0, abs=1e-12)
    t = 7.0
    assert state.payload.r_BN_N[0] == pytest.approx(X0 + V0 * t + A * t * t / 2, rel=1e-12)


class Oscillator(Model):
    """x'' = -omega^2 x, x(0) = 1, x'(0) = 0: x = cos(omega t)."""

    def __init__(self, omega):
        super().__init__("oscillator")
        self.omega = omega
        self.x = self.register_state("x", 2, initial=[1.0, 0.0])

    def update(self, t):
        x, v = self.x.value
        self.x.derivative[:] = [v, -self.omega**2 * x]


@pytest.mark.parametrize("integrator", [DOP853(rtol=1e-13, atol=1e-14), RK4(max_step=0.002)],
                         ids=["DOP853", "RK4"])
def test_crossings_of_an_oscillator(integrator):
    # Crossings of x = 0 at (k + 1/2) pi / omega: falling for even k, rising for odd.
    # DOP853 at rtol 1e-13 follows the cosine to ~1e-13; RK4 at 0.002 s to 1e-11
    # in phase over the 20 s (omega^5 h^4 t / 120).
    omega = 1.3
    osc = Oscillator(omega)
    obj = DynamicObject("osc", integrator)
    obj.add_model_to_dynamics_task(osc)
    sim = Simulation(progress=False)
    sim.add_task("tick", 0.25)
    sim.add_model_to_task("tick", obj)
    falling = sim.add_event("falling", lambda t: osc.x.value[0], direction=-1)
    both = sim.add_event("both", lambda t: osc.x.value[0])
    sim.run(20.0)
    roots = (np.arange(8) + 0.5) * math.pi / omega  # the crossings before 20 s
    np.testing.assert_allclose(both.times, roots, atol=2e-9, rtol=0)
    np.testing.assert_allclose(falling.times, roots[::2], atol=2e-9, rtol=0)
    assert sim.time == 20.0  # non-terminal: the run reaches its end
    assert osc.x.value[0] == pytest.approx(math.cos(omega * 20.0), abs=1e-8)
    assert "events are checked at every tick" in sim.describe()


def test_bad_events_are_named():
    sim, _, state = pushed("mujoco", 1.0)
    for kwargs, word in [({"direction": 2}, "direction"), ({"terminal": "yes"}, "terminal")]:
        with pytest.raises(ConfigurationError, match=word):
            sim.add_event("e", lambda t: 0.0, **kwargs)
    with pytest.raises(ConfigurationError, match="callable"):
        sim.add_event("e", 3.0)
    sim.add_event("nan", lambda t: math.nan)
    with pytest.raises(ConfigurationError, match="exists"):
        sim.add_event("nan", lambda t: 0.0)
    with pytest.raises(NonFiniteError, match="event 'nan'"):
        sim.run(1.0)
