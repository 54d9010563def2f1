"""The cost of contact: microseconds per evaluation of ``CompliantContact``, beside
the bare MuJoCo collision calls it makes and the scene evaluation around it.

Two cases, each in contact at the measured state: a box resting on a plane (one
body, four contact points) and the asteroid lander standing on its four feet
(five bodies, four points; ``mbsim/vehicles/asteroid_lander.xml``). Columns:

- bare: ``mj_kinematics`` + ``mj_collision`` on the contact model's private
  collision model, called from Python (the floor of any Python model that
  uses MuJoCo's collision detection);
- contact: one ``CompliantContact.update`` (gather the frame messages, pose,
  collide, the law, scatter the wrenches);
- scene + contact / scene alone: one derivative evaluation of the scene with
  and without the contact model in its dynamics task, on each backend.

Run:  python benchmarks/contact.py [--repeat N]
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections.abc import Callable

import mujoco

from mbsim import RK4, Scene, Simulation
from mbsim.effects import CompliantContact
from mbsim.errors import ContactStiffnessWarning, SlowPathWarning
from mbsim.scenarios import asteroid_landing

BOX = """<mujoco><worldbody><geom name="floor" type="plane" size="0 0 1"/>
<body name="box" pos="0 0 0.0999"><freejoint/><geom type="box" size="0.1 0.1 0.1"
 mass="1"/></body></worldbody></mujoco>"""


def _us(repeat: int, fn: Callable[..., object], *args: object) -> float:
    """Median over 5 batches of ``repeat`` calls ``fn(*args)``, us per call."""
    times = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeat):
            fn(*args)
        times.append((time.perf_counter() - start) / repeat * 1e6)
    return sorted(times)[2]


def _bare(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    mujoco.mj_kinematics(m, d)
    mujoco.mj_collision(m, d)


def _scene(case: str, backend: str, with_contact: bool) -> tuple[Scene, CompliantContact | None]:
    if case == "box":
        scene = Scene.from_xml_string(BOX, backend, integrator=RK4(max_step=1e-4))
    else:
        scene = Scene.from_file(asteroid_landing.MODEL, backend, integrator=RK4(max_step=1e-4))
        scene.get_body("lander").set_position([0.0, 0.0, asteroid_landing.RADIUS + 1.097])
    contact = CompliantContact(scene) if with_contact else None
    if contact is not None:
        scene.add_model_to_dynamics_task(contact)
    sim = Simulation(progress=False)
    sim.add_task("ticks", 0.1)
    sim.add_model_to_task("ticks", scene)
    sim.initialize()
    return scene, contact


def measure(case: str, repeat: int) -> dict[str, float]:
    row: dict[str, float] = {}
    for backend in ("mujoco", "pinocchio"):
        scene, contact = _scene(case, backend, True)
        assert contact is not None
        n = len(contact.points.depth)
        if n == 0:
            raise RuntimeError(f"{case}: not in contact at the measured state")
        row["points"] = n
        if backend == "mujoco":
            world = contact._world
            m, d = world.model, world.data
            row["bare"] = _us(repeat, _bare, m, d)
            row["contact"] = _us(repeat, contact.update, 0.0)
        row[f"scene+contact {backend}"] = _us(repeat, scene.derivative, 0.0, scene.y.copy())
        alone, _ = _scene(case, backend, False)
        row[f"scene {backend}"] = _us(repeat, alone.derivative, 0.0, alone.y.copy())
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2000, help="calls per batch")
    args = parser.parse_args()
    warnings.simplefilter("ignore", SlowPathWarning)
    warnings.simplefilter("ignore", ContactStiffnessWarning)
    print("| case | points | bare mj_kinematics + mj_collision (us) | CompliantContact.update "
          "(us) | ratio | scene + contact, MuJoCo (us) | scene alone, MuJoCo (us) | "
          "scene + contact, Pinocchio (us) | scene alone, Pinocchio (us) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for case in ("box", "lander"):
        r = measure(case, args.repeat)
        print(f"| {case} | {r['points']:.0f} | {r['bare']:.1f} | {r['contact']:.1f} | "
              f"{r['contact'] / r['bare']:.1f} | {r['scene+contact mujoco']:.1f} | "
              f"{r['scene mujoco']:.1f} | {r['scene+contact pinocchio']:.1f} | "
              f"{r['scene pinocchio']:.1f} |")


if __name__ == "__main__":
    main()
