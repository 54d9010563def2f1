"""Fuzzing the vehicle loader with generated MJCF.

A hypothesis strategy draws random kinematic trees (``trees.random_tree_xml``:
branching, hinge, slide, ball and free joints, welded bodies, sites, limits,
armature, damping) and then applies a few mutations, some harmless and some
that make the file invalid: truncation, a missing closing tag, a corrupted
number (nan, inf, overflow, text), actuators and equalities on existing or
missing targets, duplicate names, zero masses, unknown elements and attributes,
a free joint below the root, a massless moving body.

Every sample either loads on both backends, and then the backends agree
(``validate_model`` with a few samples) and a few integration steps run, or
it fails on both with the same mbsim error (VehicleFileError carrying
MuJoCo's message, or another MbsimError). Any other exception type fails the
test, and so would a crash of the process.
"""

from __future__ import annotations

import re
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mbsim import MbsimError, Scene, Simulation, SingleActuatorMsg
from mbsim.errors import UnsupportedFeatureError
from mbsim.validate import validate_model

from trees import random_tree_xml

BACKENDS = ("mujoco", "pinocchio")
_NUMBER_ATTR = re.compile(r'\b(pos|quat|mass|fullinertia|size|axis|range|armature|damping|ref|'
                          r'density|euler)="([^"]*)"')
_NAME_ATTR = re.compile(r'<(body|joint|site)\b[^>]*\bname="([^"]*)"')
_BAD_NUMBERS = ("nan", "inf", "-inf", "1e400", "abc", "", "1 2 3 4 5 6 7 8", "-1", "0", "1e-300")


def _names(xml: str, kind: str) -> list[str]:
    return [m.group(2) for m in _NAME_ATTR.finditer(xml) if m.group(1) == kind]


def _before_end(xml: str, text: str) -> str:
    i = xml.rfind("</mujoco>")
    return xml if i < 0 else xml[:i] + text + "\n" + xml[i:]


def _truncate(draw, xml):
    return xml[: draw(st.integers(0, len(xml)))]


def _drop_closing_tag(draw, xml):
    ends = [m.start() for m in re.finditer(r"</body>", xml)]
    if not ends:
        return xml
    i = draw(st.sampled_from(ends))
    return xml[:i] + xml[i + len("</body>"):]


def _corrupt_number(draw, xml):
    matches = list(_NUMBER_ATTR.finditer(xml))
    if not matches:
        return xml
    m = draw(st.sampled_from(matches))
    value = draw(st.sampled_from(_BAD_NUMBERS))
    return xml[: m.start(2)] + value + xml[m.end(2):]


def _target(draw, names, kind):
    """An existing name of ``kind`` most of the time, a missing one otherwise."""
    if names and draw(st.integers(0, 3)):
        return draw(st.sampled_from(names))
    return f"no_such_{kind}"


def _add_actuators(draw, xml):
    motors = []
    for k in range(draw(st.integers(1, 3))):
        name = draw(st.sampled_from([f"m{k}", "m0"]))  # "m0" twice: a duplicate name
        if draw(st.booleans()):
            where = f'joint="{_target(draw, _names(xml, "joint"), "joint")}"'
        else:
            where = f'site="{_target(draw, _names(xml, "site"), "site")}"'
        gear = draw(st.sampled_from(["1", "2.5", "0 0 1 0 0 0", "nan"]))
        ctrl = draw(st.sampled_from(["", ' ctrlrange="-1 1"', ' ctrlrange="1 -1"']))
        kind = draw(st.sampled_from(["motor", "motor", "position", "velocity"]))
        motors.append(f'<{kind} name="{name}" {where} gear="{gear}"{ctrl}/>')
    return _before_end(xml, "<actuator>" + "".join(motors) + "</actuator>")


def _add_equality(draw, xml):
    kind = draw(st.sampled_from(["joint", "connect", "weld"]))
    if kind == "joint":
        body = f'joint1="{_target(draw, _names(xml, "joint"), "joint")}"'
    else:
        body = (f'body1="{_target(draw, _names(xml, "body"), "body")}" '
                + ('anchor="0 0 0"' if kind == "connect" else ""))
    return _before_end(xml, f'<equality><{kind} name="eq" {body}/></equality>')


def _duplicate_name(draw, xml):
    names = _names(xml, "body")
    if len(names) < 2:
        return xml
    a, b = draw(st.sampled_from(names)), draw(st.sampled_from(names))
    return xml.replace(f'name="{b}"', f'name="{a}"', 1)


def _zero_mass(draw, xml):
    return re.sub(r'mass="[^"]*"', 'mass="0"', xml, count=draw(st.integers(1, 3)))


def _unknown_element(draw, xml):
    text = draw(st.sampled_from(["<gizmo/>", '<site name="x" bogus="1"/>', "<body>", "&bad;"]))
    i = xml.find("<worldbody>")
    return xml if i < 0 else xml[: i + 11] + text + xml[i + 11:]


def _free_joint_below_root(draw, xml):
    bodies = [m.end() for m in re.finditer(r"<body\b[^>]*>", xml)]
    if len(bodies) < 2:
        return xml
    i = draw(st.sampled_from(bodies[1:]))
    return xml[:i] + '<joint type="free"/>' + xml[i:]


def _massless_moving_body(draw, xml):
    ghost = '<body name="ghost"><joint name="ghost_j" type="hinge"/></body>'
    return xml.replace("</worldbody>", ghost + "</worldbody>", 1)


MUTATIONS = (_truncate, _drop_closing_tag, _corrupt_number, _add_actuators, _add_equality,
             _duplicate_name, _zero_mass, _unknown_element, _free_joint_below_root,
             _massless_moving_body)


@st.composite
def mjcf(draw) -> str:
    n = draw(st.integers(1, 8))
    xml = random_tree_xml(n, draw(st.integers(0, 2**32 - 1)), free_root=draw(st.booleans()),
                          n_roots=draw(st.integers(1, min(3, n))))
    for mutate in draw(st.lists(st.sampled_from(MUTATIONS), max_size=2)):
        xml = mutate(draw, xml)
    return xml


def _load(xml: str, backend: str) -> Scene | MbsimError:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unapplied actuators, XML gravity: warnings
        try:
            return Scene.from_xml_string(xml, backend=backend)
        except MbsimError as exc:
            assert str(exc), "an mbsim error must say what is wrong"
            return exc


def _validate(xml: str) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "vehicle.xml"
        path.write_text(xml)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return validate_model(path, samples=3)


def _few_steps(scene: Scene) -> None:
    for act in scene.actuators:  # actuators from the file need a command
        msg = SingleActuatorMsg(f"cmd.{act.name}")
        msg.write(time=0.0, input=0.1)
        act.actuator_in_msg.subscribe_to(msg)
    sim = Simulation(progress=False)
    sim.add_task("dynamics", 0.01)
    sim.add_model_to_task("dynamics", scene)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # equalities mbsim does not apply: warnings
        try:
            sim.run(0.03)
        except MbsimError as exc:
            assert str(exc)  # a stiff random tree may blow up RK4: named, not a crash


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mjcf())
def test_generated_mjcf_loads_on_both_backends_or_fails_clearly(xml):
    results = {backend: _load(xml, backend) for backend in BACKENDS}
    if isinstance(results["pinocchio"], UnsupportedFeatureError):
        # Active weld/connect equalities: MuJoCo solves them, Pinocchio refuses clearly.
        assert "backend='mujoco'" in str(results["pinocchio"])
        results.pop("pinocchio")
    kinds = {b: type(r).__name__ for b, r in results.items()}
    assert len(set(kinds.values())) == 1, f"the backends disagree: {kinds}"
    if isinstance(results["mujoco"], MbsimError):
        return
    report = _validate(xml)
    assert report["passed"], report
    for scene in results.values():
        _few_steps(scene)


@pytest.mark.parametrize("seed", [0, 3])
def test_a_weld_to_the_world_holds_a_random_tree_body_on_both_backends(seed):
    """Whatever the tree (ball, slide, hinge, two-joint bodies, free roots), a
    body welded to the world stays where the file puts it, on both backends."""
    xml = random_tree_xml(3, seed).replace(
        "</mujoco>", '<equality><weld name="w" body1="b1"/></equality></mujoco>')
    poses = []
    for backend in ("mujoco", "pinocchio"):
        scene = Scene.from_xml_string(xml, backend=backend)
        origin = scene.get_body("b1").get_origin()
        sim = Simulation(progress=False)
        sim.add_task("dynamics", 0.01)
        sim.add_model_to_task("dynamics", scene)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the equality's slow-path warning
            sim.initialize()
            r0 = origin.state_out_msg.payload.r_BN_N.copy()
            sim.run(0.5)
        r1 = origin.state_out_msg.payload.r_BN_N
        assert np.linalg.norm(r1 - r0) < 1e-10
        poses.append(np.concatenate([scene.q, scene.v]))
    np.testing.assert_allclose(poses[0], poses[1], rtol=0, atol=1e-9)


def test_validate_compares_unconstrained_dynamics():
    xml = random_tree_xml(1, 5).replace(
        "</mujoco>", '<equality><connect name="c" body1="b0" anchor="0 0 0"/></equality></mujoco>')
    assert _validate(xml)["passed"]
