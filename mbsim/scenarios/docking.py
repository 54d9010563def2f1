"""Two spacecraft in one scene: a chaser approaches a target from 10 m and docks.

The chaser (``docking_chaser.xml``, 510 kg) and the target (``docking_target.xml``,
2005 kg) are composed into one scene (``Scene.from_files``, prefixes ``chaser/``
and ``target/``) with a weld between their docking ports, released at the start.
Flight software at 10 Hz (``DockingApproach``): the chaser's port closes on the
target's along the target port's axis at a commanded speed of 2 % of the
distance per second, between 1 cm/s and 10 cm/s, with the lateral offset taken
out at 0.05 /s, by an ideal force at the chaser's centre of mass (body
thrusters), and its axes are aligned with the target port's by an MRP PD
torque. ``DockingLatch`` engages the weld (an ActivationMsg to its
``active_in_msg``) once the ports are within 1 cm and 1 deg; the approach
then stops thrusting, and the weld's capture impact leaves one rigid
vehicle. No gravity (proximity operations over minutes in a free-drift frame).

Run:  mbsim run docking [--backend pinocchio] [--out DIR] [--quick]
Writes DIR/docking.parquet (t, r_PT_T: the chaser port relative to the target
port in its axes (m), theta_PT: their relative rotation angle (rad), v_PT_T
(m/s), F_N (N), latched), DIR/docking.png and DIR/docking.json.

Dispersions, from Python: mbsim.scenarios.docking.build() and run() take the
chaser's initial position, yaw and velocity, the target's body rate and the
latch thresholds as keyword arguments (SI units in build's docstring).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mbsim import RK4, Scene, Simulation
from mbsim.attitude import mrp_to_dcm, sub_mrp
from mbsim.campaign import Retain, ScenarioCampaign, Uniform
from mbsim.composition import SiteEquality
from mbsim.errors import ConfigurationError
from mbsim.messages import (
    ActivationMsg,
    FrameStateMsg,
    InertialForceAtSiteMsg,
    InMsg,
    TorqueAtSiteMsg,
)
from mbsim.model import Model
from mbsim.scenario import scenario_main

VEHICLES = Path(__file__).resolve().parents[1] / "vehicles"
CHASER, TARGET = VEHICLES / "docking_chaser.xml", VEHICLES / "docking_target.xml"
_FRAME_FIELDS = ("r_BN_N", "v_BN_N", "sigma_BN", "omega_BN_B")
SERIES_UNITS = {"r_PT_T": "m", "theta_PT": "rad", "v_PT_T": "m/s", "F_N": "N", "latched": "-"}


def _relative(chaser_port: Any, target_port: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                            float, np.ndarray]:
    """The chaser port P relative to the target port T: position and velocity in
    T's axes (m, m/s), [TN], the rotation angle between them (rad) and sigma_PN."""
    C_TN = mrp_to_dcm(target_port.sigma_BN)
    r = C_TN @ (chaser_port.r_BN_N - target_port.r_BN_N)
    v = C_TN @ (chaser_port.v_BN_N - target_port.v_BN_N)
    C_PT = mrp_to_dcm(chaser_port.sigma_BN) @ C_TN.T
    angle = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(C_PT) - 1.0))))
    return r, v, C_TN, angle, np.asarray(chaser_port.sigma_BN)


class DockingLatch(Model):
    """Engages the docking weld when the ports are within ``distance`` (m) and
    ``angle`` (rad); it stays engaged.

    Inputs: ``chaser_port_in_msg``, ``target_port_in_msg`` (FrameStateMsg).
    Output: ``latch_out_msg`` (ActivationMsg): 1 from the tick of capture on.
    """

    def __init__(self, distance: float = 0.01, angle: float = math.radians(1.0),
                 name: str | None = None) -> None:
        super().__init__(name)
        if not (distance > 0 and angle > 0):
            raise ConfigurationError(f"{self.name}: distance (m) and angle (rad) must be > 0, "
                                     f"got {distance!r}, {angle!r}")
        self.distance, self.angle = float(distance), float(angle)
        self.chaser_port_in_msg = InMsg(FrameStateMsg, self, "chaser_port_in_msg")
        self.target_port_in_msg = InMsg(FrameStateMsg, self, "target_port_in_msg")
        self.latch_out_msg = ActivationMsg(f"{self.name}.latch_out_msg")
        self.latch_out_msg.write(None, 0.0, active=0.0)
        self.capture_time = math.nan  #: (s) when the weld engaged; NaN before

    def update(self, t: float) -> None:
        if not self.latch_out_msg.payload.active:
            r, _, _, angle, _ = _relative(self.chaser_port_in_msg.read(),
                                          self.target_port_in_msg.read())
            if np.linalg.norm(r) < self.distance and angle < self.angle:
                self.capture_time = t
                self.latch_out_msg.payload.active[...] = 1.0
        self.latch_out_msg.stamp(t)

    def state_dict(self) -> dict[str, Any]:
        return {"capture_time": self.capture_time}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.capture_time = float(state["capture_time"])


class DockingApproach(Model):
    """Closes the chaser's port on the target's; silent once latched.

    Force at the chaser's CoM, in N: F = m k_v (v_ref - v_PT) with v_ref (in
    the target port's axes T) = -clamp(k_c |x|, v_min, v_max) along x (x
    being the distance in front of the port, x < 0 on the approach side) and
    -k_lat (y, z) across; torque in the chaser's axes: the MRP PD L = -K
    sigma_PT - P omega_PT toward the target port's axes.

    Args:
        mass: chaser mass m (kg); I_B: its inertia, B axes (kg m^2).
        k_v: velocity-loop gain (1/s); k_c: closing rate (1/s); v_min, v_max:
            closing speed bounds (m/s); k_lat: lateral gain (1/s);
        omega_a, zeta_a: attitude bandwidth (rad/s) and damping ratio.
    Inputs: ``chaser_port_in_msg``, ``target_port_in_msg`` (FrameStateMsg),
        ``latch_in_msg`` (ActivationMsg).
    Outputs: ``force_out_msg`` (InertialForceAtSiteMsg) and ``torque_out_msg``
        (TorqueAtSiteMsg, B axes) for the chaser CoM's actuators.
    """

    def __init__(self, mass: float, I_B: ArrayLike, k_v: float = 0.2, k_c: float = 0.02,
                 v_min: float = 0.01, v_max: float = 0.1, k_lat: float = 0.05,
                 omega_a: float = 0.2, zeta_a: float = 0.9, name: str | None = None) -> None:
        super().__init__(name)
        for label, value in (("mass", mass), ("k_v", k_v), ("k_c", k_c), ("v_min", v_min),
                             ("v_max", v_max), ("k_lat", k_lat), ("omega_a", omega_a),
                             ("zeta_a", zeta_a)):
            if not value > 0:
                raise ConfigurationError(f"{self.name}: {label} must be > 0, got {value!r}")
        self.mass, self.k_v, self.k_c, self.k_lat = mass, k_v, k_c, k_lat
        self.v_min, self.v_max = v_min, v_max
        I_B = np.asarray(I_B, dtype=float)
        self._K = 4.0 * omega_a**2 * np.trace(I_B) / 3.0  # sigma ~ theta / 4
        self._P = 2.0 * zeta_a * omega_a * I_B
        self.chaser_port_in_msg = InMsg(FrameStateMsg, self, "chaser_port_in_msg")
        self.target_port_in_msg = InMsg(FrameStateMsg, self, "target_port_in_msg")
        self.latch_in_msg = InMsg(ActivationMsg, self, "latch_in_msg")
        self.force_out_msg = InertialForceAtSiteMsg(f"{self.name}.force_out_msg")
        self.torque_out_msg = TorqueAtSiteMsg(f"{self.name}.torque_out_msg")
        self.force_out_msg.write(None, 0.0, force_N=np.zeros(3))
        self.torque_out_msg.write(None, 0.0, torque_S=np.zeros(3))

    def update(self, t: float) -> None:
        force, torque = np.zeros(3), np.zeros(3)
        if not self.latch_in_msg.read().active:
            chaser, target = self.chaser_port_in_msg.read(), self.target_port_in_msg.read()
            r, v, C_TN, _, sigma_PN = _relative(chaser, target)
            closing = min(max(self.k_c * abs(r[0]), self.v_min), self.v_max)
            v_ref = np.array([closing if r[0] < 0 else -closing, -self.k_lat * r[1],
                              -self.k_lat * r[2]])
            force = C_TN.T @ (self.mass * self.k_v * (v_ref - v))
            sigma_PT = sub_mrp(sigma_PN, np.asarray(target.sigma_BN))
            omega_PT_P = (np.asarray(chaser.omega_BN_B) - mrp_to_dcm(sigma_PT)
                          @ np.asarray(target.omega_BN_B))
            torque = -self._K * sigma_PT - self._P @ omega_PT_P
        self.force_out_msg.write(time=t, force_N=force)
        self.torque_out_msg.write(time=t, torque_S=torque)


def build(backend: str = "mujoco", *, r_chaser_N: ArrayLike = (-10.6, 0.3, 0.1),
          yaw_chaser: float = math.radians(3.0), v_chaser_N: ArrayLike = (0.0, 0.0, 0.0),
          omega_target_B: ArrayLike = (0.0, 0.0, 0.0), latch_distance: float = 0.01,
          latch_angle: float = math.radians(1.0)) -> dict:
    """The composed scene, its flight software and recorders.

    Args:
        r_chaser_N: chaser bus origin at the start (m; the target's is at (1, 0, 0)).
        yaw_chaser: chaser attitude at the start, a rotation about z (rad).
        v_chaser_N: chaser velocity at the start (m/s).
        omega_target_B: target's body rate (rad/s).
        latch_distance, latch_angle: capture thresholds (m, rad).
    """
    dock = SiteEquality("dock", "weld", "chaser/port", "target/port")
    scene = Scene.from_files([(CHASER, "chaser/"), (TARGET, "target/")], backend=backend,
                             equalities=[dock], integrator=RK4(max_step=0.1))
    chaser, target = scene.get_body("chaser/bus"), scene.get_body("target/bus")
    chaser.set_position(r_chaser_N)
    chaser.set_attitude([0.0, 0.0, math.tan(yaw_chaser / 4.0)])
    chaser.set_velocity(v_chaser_N)
    target.set_attitude_rate(omega_target_B)
    chaser_port, target_port = chaser.get_site("chaser/port"), target.get_site("target/port")
    props = chaser.mass_properties_out_msg.payload
    mass, I_B = float(props.mass), np.array(props.I_B)
    latch = DockingLatch(latch_distance, latch_angle, name="latch")
    approach = DockingApproach(mass, I_B, name="approach")
    for model in (latch, approach):
        model.chaser_port_in_msg.subscribe_to(chaser_port.state_out_msg)
        model.target_port_in_msg.subscribe_to(target_port.state_out_msg)
    approach.latch_in_msg.subscribe_to(latch.latch_out_msg)
    scene.get_equality("dock").active_in_msg.subscribe_to(latch.latch_out_msg)
    com = chaser.get_center_of_mass()
    thrust = scene.add_inertial_force_actuator("thrust", com)
    thrust.force_in_msg.subscribe_to(approach.force_out_msg)
    torque = scene.add_torque_actuator("torque", com)
    torque.torque_in_msg.subscribe_to(approach.torque_out_msg)

    sim = Simulation()
    sim.add_task("fsw", 0.1)
    sim.add_model_to_task("fsw", scene, priority=100)
    sim.add_model_to_task("fsw", latch, priority=50)
    sim.add_model_to_task("fsw", approach, priority=40)
    recorders = {"chaser": chaser_port.state_out_msg.recorder(),
                 "target": target_port.state_out_msg.recorder(),
                 "force": approach.force_out_msg.recorder(),
                 "latch": latch.latch_out_msg.recorder()}
    for rec in recorders.values():
        sim.add_model_to_task("fsw", rec, priority=-100)
    return {"sim": sim, "scene": scene, "latch": latch, "recorders": recorders}


def run(backend: str = "mujoco", duration: float = 400.0, **parameters: Any) -> dict:
    """Run for ``duration`` (s); ``parameters`` go to :func:`build`."""
    setup = build(backend, **parameters)
    sim, scene, rec = setup["sim"], setup["scene"], setup["recorders"]
    start = time.perf_counter()
    sim.run(duration)
    wall = time.perf_counter() - start
    # Each field's history once (a recorder's attribute is a new array at every access).
    histories = [{f: getattr(r, f) for f in _FRAME_FIELDS} for r in (rec["chaser"], rec["target"])]
    rows = [_relative(*(SimpleNamespace(**{f: h[f][k] for f in _FRAME_FIELDS})
                        for h in histories)) for k in range(len(rec["chaser"]))]
    capture = setup["latch"].capture_time
    return {
        "backend": backend,
        "simulated_s": duration,
        "capture_time_s": capture,
        "captured": bool(np.isfinite(capture)),
        "final_distance_m": float(np.linalg.norm(rows[-1][0])),
        "final_angle_rad": float(rows[-1][3]),
        "derivative_evaluations": scene.integrator.n_evaluations,
        "wall_s": wall,
        "us_per_evaluation": 1e6 * wall / max(1, scene.integrator.n_evaluations),
        "series": {
            "t": rec["chaser"].times,
            "r_PT_T": np.array([row[0] for row in rows]),
            "theta_PT": np.array([row[3] for row in rows]),
            "v_PT_T": np.array([row[1] for row in rows]),
            "F_N": rec["force"].force_N,
            "latched": rec["latch"].active,
        },
    }


def captured(setup: dict) -> float:
    """1 if the weld engaged during the run, else 0."""
    return float(np.isfinite(setup["latch"].capture_time))


def final_port_distance(setup: dict) -> float:
    """The ports' distance at the end of the run (m)."""
    rec = setup["recorders"]
    return float(np.linalg.norm(rec["chaser"].r_BN_N[-1] - rec["target"].r_BN_N[-1]))


#: ``mbsim campaign docking``: the chaser's start dispersed by +-0.5 m across the
#: approach axis and +-1 m along it, its yaw by +-5 deg, the target's rate by +-1 mrad/s.
CAMPAIGN = ScenarioCampaign(
    dispersions={"r_chaser_N": Uniform(np.array([-11.6, -0.5, -0.5]), np.array([-9.6, 0.5, 0.5]),
                                       shape=(3,)),
                 "yaw_chaser": Uniform(-math.radians(5.0), math.radians(5.0)),
                 "omega_target_B": Uniform(-1e-3, 1e-3, shape=(3,))},
    retain=[Retain("recorders.chaser.msg", ("r_BN_N",), period=1.0)],
    metrics={"captured": captured, "final_port_distance_m": final_port_distance},
    full=400.0, quick=40.0)


def plot(result: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["series"]
    t = s["t"]
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(14, 4.2), sharex=True)
    for i, axis in enumerate("xyz"):
        ax1.plot(t, s["r_PT_T"][:, i], label=f"${axis}$")
        ax3.plot(t, s["F_N"][:, i], label=f"$F_{axis}$")
    ax2.semilogy(t, np.degrees(np.maximum(s["theta_PT"], 1e-12)))
    ax1.set(xlabel="Time [s]", ylabel="Port offset in the target port's axes [m]",
            title="Relative position")
    ax2.set(xlabel="Time [s]", ylabel="Relative rotation [deg]", title="Relative attitude")
    ax3.set(xlabel="Time [s]", ylabel="Thrust (inertial axes) [N]", title="Chaser thrust")
    capture = result["capture_time_s"]
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
        if np.isfinite(capture):
            ax.axvline(capture, color="k", lw=0.8, ls="--")
    ax1.legend(loc="lower right")
    ax3.legend(loc="upper right")
    fig.suptitle(f"Docking: approach from 10 m, weld at capture ({result['backend']} backend)")
    fig.tight_layout()
    path = out / "docking.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def _summary(m: dict) -> str:
    if not m["captured"]:
        return f"no capture by t = {m['simulated_s']:.0f} s; {m['final_distance_m']:.3f} m apart"
    return (f"captured at t = {m['capture_time_s']:.1f} s; at t = {m['simulated_s']:.0f} s the "
            f"ports are {m['final_distance_m']:.1e} m and {m['final_angle_rad']:.1e} rad apart")


def main(argv: Sequence[str] | None = None) -> int:
    return scenario_main(argv, name="docking", doc=__doc__, run=run, units=SERIES_UNITS,
                         plot=plot, summary=_summary, full=400.0, quick=40.0,
                         quick_help="40 s of the approach instead of 400 s (no capture)")


if __name__ == "__main__":
    raise SystemExit(main())
