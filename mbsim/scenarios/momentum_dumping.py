"""Momentum dumping: torque rods unload the reaction wheels while MRP feedback holds
the attitude.

The reaction-wheel vehicle and flight software of ``rw_attitude_control``
(inertial pointing, MRP feedback K = 3.5, P = 30, wheel torques clamped to
0.2 N m), in a 500 km sun-synchronous orbit, starting at its reference attitude
with its wheels spun up (800, -600, 700 rpm: 10.2 N m s). Added: the tilted-dipole
Earth field (IGRF-13 degree 1) at the bus in the scene's dynamics task, a
magnetometer and the momentum-management law (unloading gain 1e-3 1/s) at
1 Hz, and three orthogonal torque rods of 100 A m^2. The rods' torque
m x B is held off by the wheels, which give up their momentum.

Run:  mbsim run momentum_dumping [--backend pinocchio] [--out DIR] [--quick]
Writes DIR/momentum_dumping.parquet (t, h_B_1..3, sigma_BR_1..3, dipoles_1..3),
DIR/momentum_dumping.png and DIR/momentum_dumping.json (metrics).

Dispersions, from Python: build() and run() take the orbit, the wheel speeds, the unloading
gain, the rod limit, the magnetometer noise and its seed (SI units in build's
docstring).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim.campaign import Retain, ScenarioCampaign, Uniform
from mbsim.effects.gravity_models import R_EARTH
from mbsim.effects.magnetic_field import TiltedDipoleField
from mbsim.effects.magnetorquer import MagnetorquerRods
from mbsim.fsw.momentum_management import MtbMomentumManagement
from mbsim.orbits import OrbitalElements
from mbsim.scenario import scenario_main
from mbsim.scenarios import rw_attitude_control as rw
from mbsim.sensors.magnetometer import Magnetometer

ORBIT = OrbitalElements(a=R_EARTH + 500e3, e=0.001, i=np.radians(97.4), raan=np.radians(30.0),
                        argp=0.0, f=0.0)
WHEEL_SPEEDS = tuple(rpm * rw.RPM for rpm in (800.0, -600.0, 700.0))  # rad/s
ROD_AXES_B = np.eye(3)
SERIES_UNITS = {"h_B": "N m s", "sigma_BR": "-", "dipoles": "A m^2"}


def build(backend: str = "mujoco", *, orbit: OrbitalElements = ORBIT,
          Omega: ArrayLike = WHEEL_SPEEDS, K_unload: float = 1e-3, m_max: float = 100.0,
          tam_noise: float = 0.0, seed: Any = None, fsw_period: float = 1.0) -> dict:
    """The scenario's simulation and recorders.

    Args:
        backend: ``"mujoco"`` or ``"pinocchio"``.
        orbit: Initial osculating elements of the bus (a in m, angles in rad).
        Omega: Initial wheel speeds relative to the bus (rad/s), 3.
        K_unload: Momentum-unloading gain (1/s), > 0.
        m_max: Dipole limit of each rod (A m^2), > 0.
        tam_noise: Magnetometer noise (T, 1 sigma per axis), >= 0.
        seed: The magnetometer noise's seed (:func:`mbsim.seeding.seed_sequence`).
        fsw_period: Flight-software period and RK4 step (s).
    """
    setup = rw.build(backend, orbit=orbit, sigma_BN=(0.0, 0.0, 0.0),
                     omega_BN_B=(0.0, 0.0, 0.0), Omega=Omega, fsw_period=fsw_period)
    sim, scene, models = setup["sim"], setup["scene"], setup["models"]
    bus = scene.get_body("bus")
    com = bus.get_center_of_mass()
    field = TiltedDipoleField(name="earth_field")
    field.add_target(com.state_out_msg, "bus")
    scene.add_model_to_dynamics_task(field, priority=10)  # before the rods read it
    rods = MagnetorquerRods(bus, ROD_AXES_B, m_max, name="torque_rods")
    rods.field_in_msg.subscribe_to(field.field_out_msgs[0])
    scene.add_model_to_dynamics_task(rods)
    tam = Magnetometer(noise=tam_noise, seed=seed, name="tam")
    tam.state_in_msg.subscribe_to(com.state_out_msg)
    tam.field_in_msg.subscribe_to(field.field_out_msgs[0])
    unload = MtbMomentumManagement(K_unload, np.eye(3), rw.WHEEL_JS, ROD_AXES_B, m_max,
                                   name="momentum_management")
    unload.rw_speeds_in_msg.subscribe_to(models["wheel_speeds"].rw_speed_out_msg)
    unload.tam_in_msg.subscribe_to(tam.sensor_out_msg)
    rods.dipole_cmd_in_msg.subscribe_to(unload.dipole_cmd_out_msg)
    sim.add_model_to_task("fsw", tam, priority=6)  # after the scene (100), before the law
    sim.add_model_to_task("fsw", unload, priority=1)  # after the wheel speeds (2)
    dipoles = unload.dipole_cmd_out_msg.recorder()
    sim.add_model_to_task("fsw", dipoles, priority=-100)
    setup["recorders"]["dipoles"] = dipoles
    return setup


def run(backend: str = "mujoco", duration: float = 11400.0, **parameters: Any) -> dict:
    """Run for ``duration`` (s, two orbits by default); returns metrics and time series.

    ``parameters`` go to :func:`build` (keyword arguments, SI units).
    """
    setup = build(backend, **parameters)
    scene, rec = setup["scene"], setup["recorders"]
    wall = -time.perf_counter()
    setup["sim"].run(duration)
    wall += time.perf_counter()
    speeds = np.column_stack([r.state for r in rec["speeds"]])
    h_B = speeds * rw.WHEEL_JS  # wheel axes along the bus axes
    h_norm = np.linalg.norm(h_B, axis=1)
    sigma_BR = rec["guidance"].sigma_BR
    return {
        "backend": backend,
        "simulated_s": duration,
        "initial_wheel_momentum_N_m_s": float(h_norm[0]),
        "final_wheel_momentum_N_m_s": float(h_norm[-1]),
        "max_sigma_BR_norm": float(np.linalg.norm(sigma_BR, axis=1).max()),
        "derivative_evaluations": scene.integrator.n_evaluations,
        "wall_s": wall,
        "us_per_evaluation": 1e6 * wall / max(1, scene.integrator.n_evaluations),
        "series": {"t": rec["speeds"][0].times, "h_B": h_B,
                   "sigma_BR": sigma_BR, "dipoles": rec["dipoles"].dipoles},
    }


def final_wheel_momentum(setup: dict) -> float:
    """|h| of the wheels at the end of the run (N m s)."""
    return float(np.linalg.norm([r.state[-1] for r in setup["recorders"]["speeds"]])
                 * rw.WHEEL_JS)


def max_attitude_error(setup: dict) -> float:
    """The largest |sigma_BR| of the run (-)."""
    return float(np.linalg.norm(setup["recorders"]["guidance"].sigma_BR, axis=1).max())


#: ``mbsim campaign momentum_dumping``: dispersed initial wheel speeds (+-300 rpm each),
#: unloading gain (+-50 %) and rod dipole limit (+-20 %).
CAMPAIGN = ScenarioCampaign(
    dispersions={"Omega": Uniform(np.array(WHEEL_SPEEDS) - 300 * rw.RPM,
                                  np.array(WHEEL_SPEEDS) + 300 * rw.RPM, shape=(3,)),
                 "K_unload": Uniform(0.5e-3, 1.5e-3),
                 "m_max": Uniform(80.0, 120.0)},
    retain=[Retain("recorders.guidance.msg", ("sigma_BR",), period=10.0)],
    metrics={"final_wheel_momentum_N_m_s": final_wheel_momentum,
             "max_sigma_BR_norm": max_attitude_error},
    full=11400.0, quick=600.0)


def plot(result: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["series"]
    t_min = s["t"] / 60.0
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(14, 4.2), sharex=True)
    for i in range(3):
        ax1.plot(t_min, s["h_B"][:, i], label=rf"$h_{{{i + 1}}}$")
        ax2.plot(t_min, s["sigma_BR"][:, i], label=rf"$\sigma_{{BR,{i + 1}}}$")
        ax3.plot(t_min, s["dipoles"][:, i], label=rf"$m_{{{i + 1}}}$")
    ax1.set(xlabel="Time [min]", ylabel="Wheel momentum [N m s]", title="Wheel momentum")
    ax2.set(xlabel="Time [min]", ylabel=r"$\sigma_{BR}$ [-]", title="Attitude error")
    ax3.set(xlabel="Time [min]", ylabel=r"Dipole [A m$^2$]", title="Torque-rod dipoles")
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    fig.suptitle(f"Momentum dumping with torque rods ({result['backend']} backend)")
    fig.tight_layout()
    path = out / "momentum_dumping.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def _summary(m: dict) -> str:
    return (f"|h| {m['initial_wheel_momentum_N_m_s']:.3g} -> "
            f"{m['final_wheel_momentum_N_m_s']:.3g} N m s, max |sigma_BR| = "
            f"{m['max_sigma_BR_norm']:.2e} over {m['simulated_s']:.0f} s")


def main(argv: Sequence[str] | None = None) -> int:
    return scenario_main(argv, name="momentum_dumping", doc=__doc__, run=run,
                         units=SERIES_UNITS, plot=plot, summary=_summary, full=11400.0,
                         quick=1200.0, quick_help="20 min instead of two orbits (for tests)")


if __name__ == "__main__":
    raise SystemExit(main())
