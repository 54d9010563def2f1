"""Integrators on analytic problems: orders, tolerances, manifold states."""

import math

import numpy as np
import pytest

from mbsim import (
    DOP853,
    RK4,
    RKF45,
    ConfigurationError,
    DynamicObject,
    IntegrationError,
    Model,
    NonFiniteError,
    Simulation,
)
from mbsim.integrators import Manifold


class Growth(Model):
    """dx/dt = t x, x(0) = 1: x(t) = exp(t^2 / 2)."""

    def __init__(self):
        super().__init__("growth")
        self.x = self.register_state("x", (), 1.0)

    def update(self, t):
        self.x.derivative[...] = t * self.x.value


class Oscillator(Model):
    """x'' = -w^2 x, x(0) = 1, x'(0) = 0: x = cos(w t)."""

    def __init__(self, w=2.0):
        super().__init__("oscillator")
        self.w = w
        self.s = self.register_state("s", 2, [1.0, 0.0])

    def update(self, t):
        x, xd = self.s.value
        self.s.derivative[:] = (xd, -self.w**2 * x)


def run(model, integrator, period, until):
    sim = Simulation()
    sim.add_task("dyn", period)
    obj = DynamicObject("obj", integrator)
    obj.add_model_to_dynamics_task(model)
    sim.add_model_to_task("dyn", obj)
    sim.run(until)
    return obj


def test_model_owned_state_rk4_growth():
    model = Growth()
    run(model, RK4(), 0.01, 1.0)
    assert abs(float(model.x.value) / math.exp(0.5) - 1) < 1e-6


def test_rk4_error_ratio_on_halving_is_16():
    errors = []
    for dt in (0.1, 0.05):
        model = Oscillator()
        run(model, RK4(), dt, 10.0)
        errors.append(abs(model.s.value[0] - math.cos(20.0)))
    assert 14.0 <= errors[0] / errors[1] <= 18.0


def test_max_step_subdivides_fixed_step_intervals():
    a, b = Oscillator(), Oscillator()
    run(a, RK4(), 0.05, 10.0)
    integ = RK4(max_step=0.05)
    run(b, integ, 0.5, 10.0)
    assert integ.n_steps == 200
    assert abs(a.s.value[0] - b.s.value[0]) < 1e-12


@pytest.mark.parametrize("cls", [RKF45, DOP853])
@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_adaptive_meets_requested_tolerance(cls, rtol):
    model = Oscillator()
    run(model, cls(rtol=rtol, atol=rtol), 1.0, 10.0)
    err = abs(model.s.value[0] - math.cos(20.0))
    # Local error control: the global error over ~3 periods stays within a small
    # multiple of the tolerance (20x covers error accumulation over the steps).
    assert err < 20 * rtol


@pytest.mark.parametrize("cls", [RKF45, DOP853])
def test_adaptive_needs_fewer_evaluations_than_rk4_at_equal_error(cls):
    model = Oscillator()
    adaptive = cls(rtol=1e-9, atol=1e-9)
    run(model, adaptive, 1.0, 10.0)
    err_adaptive = abs(model.s.value[0] - math.cos(20.0))
    # The coarsest RK4 step that is at least as accurate.
    for n in (100, 200, 400, 800, 1600, 3200, 6400):
        model = Oscillator()
        rk4 = RK4()
        run(model, rk4, 10.0 / n, 10.0)
        if abs(model.s.value[0] - math.cos(20.0)) <= err_adaptive:
            break
    assert adaptive.n_evaluations < rk4.n_evaluations


def test_per_component_tolerances_are_honoured():
    class TwoScales(Model):
        # A large fast-growing component next to a tiny slow one.
        def __init__(self):
            super().__init__("two")
            self.s = self.register_state("s", 2, [7.5e3, 1e-3])

        def update(self, t):
            self.s.derivative[:] = (7.5e3 * math.cos(t), -1e-3 * self.s.value[1])

    model = TwoScales()
    run(model, RKF45(rtol=1e-10, atol=np.array([1e-6, 1e-14])), 1.0, 5.0)
    assert abs(model.s.value[1] - 1e-3 * math.exp(-5e-3)) < 1e-13


def test_unmeetable_tolerance_stops_with_the_worst_component():
    class Stiff(Model):
        # Explicit methods need h < ~3e-6 s for stability here; min_step forbids it.
        def __init__(self):
            super().__init__("stiff")
            self.x = self.register_state("x", (), 0.0)

        def update(self, t):
            self.x.derivative[...] = -1e6 * (self.x.value - math.cos(t))

    with pytest.raises(IntegrationError, match=r"stiff\.x"):
        run(Stiff(), RKF45(rtol=1e-8, atol=1e-8, min_step=1e-4), 1.0, 1.0)


def test_non_finite_derivative_stops_naming_model_and_time():
    class Singular(Model):
        def __init__(self):
            super().__init__("singular")
            self.x = self.register_state("x", (), 1.0)

        def update(self, t):
            with np.errstate(divide="ignore"):
                self.x.derivative[...] = np.float64(1.0) / (1.0 - t) ** 2

    with pytest.raises(NonFiniteError, match=r"t = 1 s.*'singular'.*singular\.x"):
        run(Singular(), RK4(), 1.0, 1.0)


def test_bad_tolerances_are_rejected():
    with pytest.raises(ConfigurationError, match="rtol"):
        RKF45(rtol=-1.0)
    with pytest.raises(ConfigurationError, match="max_step"):
        RK4(max_step=0.0)


def test_a_fixed_step_method_refuses_what_it_would_ignore():
    """RK4(0.01) once set rtol (ignored by a fixed-step method), not the step."""
    with pytest.raises(TypeError):
        RK4(0.01)
    with pytest.raises(ConfigurationError, match="RK4 is a fixed-step method: rtol, min_step"):
        RK4(rtol=1e-3, min_step=1e-3)
    assert RK4(max_step=0.01).max_step == 0.01


def test_inconsistent_manifold_names_the_indices():
    with pytest.raises(ConfigurationError, match=r"0\.\.6 exactly once \(missing \[6\], "
                                                 r"repeated \[2\]\)"):
        Manifold.of(7, 6, [0, 1, 2], [0, 1, 2], [2], [3])
    with pytest.raises(ConfigurationError, match="2 eu_y for 3 eu_t"):
        Manifold.of(3, 3, [0, 1], [0, 1, 2], [], [])


def test_max_step_substeps_do_not_grow_from_float_intervals():
    integ = RK4(max_step=0.01)
    run(Oscillator(), integ, 0.1, 66.0)
    assert integ.n_steps == 6600  # 10 substeps in each of 660 intervals


def test_manifold_step_matches_mujoco_integrate_pos():
    """The compiled y ⊕ h dy of a scene's state equals MuJoCo's mj_integratePos
    (free joint, ball joint, hinge, slide) to round-off."""
    import mujoco

    from mbsim import Scene

    xml = """<mujoco><worldbody><body name="a"><freejoint/><geom size="0.1"/>
      <body name="b" pos="0.3 0 0"><joint type="ball"/><geom size="0.1"/>
        <body name="c" pos="0.3 0 0"><joint type="hinge" axis="0 1 0"/><geom size="0.1"/>
          <body name="d" pos="0.3 0 0"><joint type="slide" axis="1 0 0"/><geom size="0.1"/>
    </body></body></body></body></worldbody></mujoco>"""
    scene = Scene.from_xml_string(xml)
    sim = Simulation(progress=False)
    sim.add_task("t", 1.0)
    sim.add_model_to_task("t", scene)
    sim.initialize()
    rng = np.random.default_rng(7)
    m = scene.vehicle.mj_model
    for _ in range(20):
        q = rng.normal(size=m.nq)
        mujoco.mj_normalizeQuat(m, q)
        y = np.concatenate([q, rng.normal(size=m.nv)])
        dy = rng.normal(size=2 * m.nv)
        h = float(rng.uniform(0.01, 0.5))
        out = np.empty_like(y)
        scene.manifold.step(y, dy, h, out)
        expected = q.copy()
        mujoco.mj_integratePos(m, expected, dy[: m.nv], h)
        np.testing.assert_allclose(out[: m.nq], expected, rtol=0, atol=1e-14)
        np.testing.assert_allclose(out[m.nq :], y[m.nq :] + h * dy[m.nv :], rtol=0, atol=1e-14)


def test_help_of_a_method_documents_the_method():
    import pydoc

    from mbsim import DOP853

    text = pydoc.render_doc(DOP853, renderer=pydoc.plaintext)
    assert "Dormand-Prince 8(5,3)" in text
    assert "An array object represents" not in text  # numpy's ndarray docstring
