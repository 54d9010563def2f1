"""A four-legged lander touching down on a 1 km asteroid (contact, issue 20).

The lander (``asteroid_lander.xml``: a 400 kg hub with four 10 kg legs, each
on a hinge with a spring and a damper, ending in a spherical foot) descends
at 8 cm/s onto the surface of a small body: a static sphere of radius 500 m
whose point-mass gravity (mu = 70 m^3/s^2, a density of 2 g/cm^3; 2.8e-4 m/s^2
at the surface, escape speed 0.53 m/s) acts on every body through
``NBodyGravity``. The lander is tilted by 6 deg and drifts sideways at 2 cm/s,
so the feet touch one after another. ``CompliantContact`` applies a
Hunt-Crossley normal force and regularised Coulomb friction at every foot
(and at the struts and hub, should they touch). The feet's law is chosen for a
restitution of 0.05 at the touchdown speed. The lander touches down at 3.9 s;
the feet, light and on sprung, damped hinges, bounce for a few seconds while
the legs' dampers take the energy; the lander leaves the surface again at
under 5 % of its touchdown speed, far below the escape speed, and after slow
hops (gravity is weak) rocks on its feet within 6 mm of its resting height
from about 45 s, sliding on at about 1.4 cm/s against friction. RKF45 (rtol
1e-8, atol 1e-9); the task, which samples the recorders, every 0.005 s.

Run:  mbsim run asteroid_landing [--backend pinocchio] [--out DIR] [--quick]
Writes DIR/asteroid_landing.parquet (the time series: t; altitude of the hub's
origin above the surface, h (m); its radial and horizontal speeds v_r, v_h (m/s);
the contact force on each leg, F_1..F_4 (N, magnitude); the leg hinge angles
theta_1..theta_4 (rad)), DIR/asteroid_landing.png (the legs' contact forces)
and DIR/asteroid_landing.json (metrics: first touchdown time, peak leg force
(of the samples),
the final altitude and speed, the stiffness-limited step).

Dispersions, from Python: mbsim.scenarios.asteroid_landing.build() and run()
take the vehicle file, the touchdown speed, drift and tilt, the asteroid's mu
and radius and the contact law's parameters as keyword arguments (SI units in
build's docstring).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mbsim import RKF45, Scene, Simulation
from mbsim.campaign import Retain, ScenarioCampaign, Uniform
from mbsim.effects import CompliantContact, NBodyGravity, PointMassGravityModel
from mbsim.effects.contact_law import damping_for_restitution
from mbsim.scenario import scenario_main

MODEL = Path(__file__).resolve().parents[1] / "vehicles" / "asteroid_lander.xml"
LEGS = ("1", "2", "3", "4")
RADIUS = 500.0  # m, the surface sphere of the vehicle file
MU = 6.674e-11 * 2000.0 * 4.0 / 3.0 * math.pi * RADIUS**3  # m^3/s^2, 2 g/cm^3: 69.9
SERIES_UNITS = {"h": "m", "v_r": "m/s", "v_h": "m/s",
                **{f"F_{leg}": "N" for leg in LEGS}, **{f"theta_{leg}": "rad" for leg in LEGS}}


def build(backend: str = "mujoco", *, vehicle: str | Path = MODEL, speed: float = 0.08,
          drift: float = 0.02, tilt: float = math.radians(6.0), altitude: float = 1.5,
          mu: float = MU, radius: float = RADIUS, stiffness: float = 5.0e4,
          restitution: float = 0.05, friction: float = 0.6, slip_velocity: float = 1e-3,
          task_period: float = 0.005) -> dict:
    """The scenario's simulation, scene, contact model and recorders.

    Args:
        backend: ``"mujoco"`` or ``"pinocchio"``.
        vehicle: MJCF file with the static ``surface`` sphere about the origin, a
            free body ``lander`` and bodies ``leg_L`` on hinges ``leg_L_hinge``
            with geoms ``foot_L``, L = 1..4.
        speed: Descent speed along the local vertical at the start (m/s).
        drift: Horizontal speed at the start, along x (m/s).
        tilt: Initial tilt of the lander about its x axis (rad).
        altitude: Initial height of the hub's origin above the surface (m).
        mu: The asteroid's gravitational parameter (m^3/s^2).
        radius: Radius of the vehicle file's surface sphere (m), for the altitude.
        stiffness: Foot-surface contact stiffness k (N/m, exponent 1).
        restitution: Foot-surface restitution at ``speed`` (-), which sets the
            Hunt-Crossley damping (``contact_law.damping_for_restitution``).
        friction: Foot-surface Coulomb coefficient (-).
        slip_velocity: Friction regularisation speed (m/s).
        task_period: Period of the task that runs the scene and the recorders (s).
    """
    scene = Scene.from_file(vehicle, backend=backend, integrator=RKF45(rtol=1e-8, atol=1e-9))
    lander = scene.get_body("lander")
    lander.set_position([0.0, 0.0, radius + altitude])
    lander.set_velocity([drift, 0.0, -speed])
    lander.set_attitude([math.tan(tilt / 4.0), 0.0, 0.0])

    gravity = NBodyGravity()
    gravity.add_gravity_source("asteroid", PointMassGravityModel(mu=mu), is_central_body=True)
    bodies = ["lander", *(f"leg_{leg}" for leg in LEGS)]
    for name in bodies:
        gravity.add_gravity_target(name, scene.get_body(name))
    scene.add_model_to_dynamics_task(gravity)

    d = damping_for_restitution(restitution, speed)
    contact = CompliantContact(scene, stiffness=stiffness, damping=d, friction=friction,
                               slip_velocity=slip_velocity)
    for leg in LEGS:
        contact.set_pair_parameters(f"foot_{leg}", "surface", stiffness=stiffness, damping=d,
                                    friction=friction, slip_velocity=slip_velocity)
    scene.add_model_to_dynamics_task(contact)

    sim = Simulation(progress=False)
    sim.add_task("dynamics", task_period)
    sim.add_model_to_task("dynamics", scene)
    slot = {name: i for i, name in enumerate(contact.body_names)}
    recorders = {"hub": lander.get_origin().state_out_msg.recorder(),
                 **{f"F_{leg}": contact.force_out_msgs[slot[f"leg_{leg}"]].recorder()
                    for leg in LEGS},
                 **{f"theta_{leg}": scene.get_body(f"leg_{leg}").get_scalar_joint(
                     f"leg_{leg}_hinge").state_out_msg.recorder() for leg in LEGS}}
    for rec in recorders.values():
        sim.add_model_to_task("dynamics", rec, priority=-10)
    return {"sim": sim, "scene": scene, "contact": contact, "recorders": recorders,
            "radius": radius}


def run(backend: str = "mujoco", duration: float = 60.0, **parameters: Any) -> dict:
    """Run for ``duration`` (s); returns metrics and time histories.

    ``parameters`` go to :func:`build` (keyword arguments, SI units).
    """
    setup = build(backend, **parameters)
    sim, scene, contact, rec = setup["sim"], setup["scene"], setup["contact"], setup["recorders"]
    start = time.perf_counter()
    sim.run(until=duration)
    wall = time.perf_counter() - start
    t = rec["hub"].times
    r, v = rec["hub"].r_BN_N, rec["hub"].v_BN_N
    up = r / np.linalg.norm(r, axis=1, keepdims=True)
    v_r = np.einsum("ij,ij->i", v, up)
    v_h = np.linalg.norm(v - v_r[:, None] * up, axis=1)
    forces = {f"F_{leg}": np.linalg.norm(rec[f"F_{leg}"].force_S, axis=1) for leg in LEGS}
    touched = [t[f > 0][0] for f in forces.values() if np.any(f > 0)]
    n_eval = scene.integrator.n_evaluations
    return {
        "backend": backend,
        "simulated_s": duration,
        "first_touchdown_s": float(min(touched)) if touched else None,
        "peak_leg_force_N": float(max(f.max() for f in forces.values())),
        "final_altitude_m": float(np.linalg.norm(r[-1]) - setup["radius"]),
        "final_speed_m_s": float(np.linalg.norm(v[-1])),
        "stiffness_limited_step_s": contact.stiffness_limited_step,
        "derivative_evaluations": n_eval,
        "wall_s": wall,
        "us_per_evaluation": 1e6 * wall / max(1, n_eval),
        "series": {"t": t, "h": np.linalg.norm(r, axis=1) - setup["radius"], "v_r": v_r,
                   "v_h": v_h, **forces,
                   **{f"theta_{leg}": rec[f"theta_{leg}"].state for leg in LEGS}},
    }


def peak_leg_force(setup: dict) -> float:
    """The largest contact force on any leg during the run (N)."""
    rec = setup["recorders"]
    return float(max(np.linalg.norm(rec[f"F_{leg}"].force_S, axis=1).max() for leg in LEGS))


def final_speed(setup: dict) -> float:
    """The hub's speed at the end of the run (m/s)."""
    return float(np.linalg.norm(setup["recorders"]["hub"].v_BN_N[-1]))


#: ``mbsim campaign asteroid_landing``: descent speed 0.05-0.11 m/s, drift 0-0.04 m/s,
#: tilt 0-10 deg, friction 0.4-0.8.
CAMPAIGN = ScenarioCampaign(
    dispersions={"speed": Uniform(0.05, 0.11), "drift": Uniform(0.0, 0.04),
                 "tilt": Uniform(0.0, math.radians(10.0)), "friction": Uniform(0.4, 0.8)},
    retain=[Retain("recorders.hub.msg", ("r_BN_N",), period=0.5)],
    metrics={"peak_leg_force_N": peak_leg_force, "final_speed_m_s": final_speed},
    full=60.0, quick=10.0)


def plot(result: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["series"]
    fig, (ax_h, ax_f) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    ax_h.plot(s["t"], s["h"], color="tab:blue")
    ax_h.set_ylabel("hub altitude [m]")
    ax_v = ax_h.twinx()
    ax_v.plot(s["t"], s["v_r"], color="tab:orange", ls="--")
    ax_v.set_ylabel("radial speed [m/s] (dashed)")
    for leg in LEGS:
        ax_f.plot(s["t"], s[f"F_{leg}"], label=f"leg {leg}")
    ax_f.set_yscale("symlog", linthresh=1e-2)  # the impacts' 100s of N and the rest's 0.03 N
    ax_f.set_ylabel("contact force on the leg [N]")
    ax_f.set_xlabel("Time [s]")
    ax_f.legend(loc="upper right")
    for ax in (ax_h, ax_f):
        ax.grid(alpha=0.3)
    fig.suptitle(f"Touchdown on a 1 km asteroid ({result['backend']} backend)")
    fig.tight_layout()
    path = out / "asteroid_landing.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def _summary(m: dict) -> str:
    return (f"first touchdown {m['first_touchdown_s']:.2f} s, peak leg force "
            f"{m['peak_leg_force_N']:.1f} N, final altitude {m['final_altitude_m']:.4f} m, "
            f"speed {m['final_speed_m_s']:.2e} m/s")


def main(argv: Sequence[str] | None = None) -> int:
    return scenario_main(argv, name="asteroid_landing", doc=__doc__, run=run,
                         units=SERIES_UNITS, plot=plot, summary=_summary, full=60.0,
                         quick=12.0, quick_help="12 s: the touchdown only (for tests)")


if __name__ == "__main__":
    raise SystemExit(main())
