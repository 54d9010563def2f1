"""Staged deployment of a branching solar array (paper: Appendix A, Listings 1-3, Fig. 6).

A hub carries six hinged panels in a 3 x 2 branching tree (``branching_panels.xml``).
Deployment runs in three 90-minute legs: the centre panels (10, 20), then the
right ones (1p, 2p), then the left ones (1n, 2n). Each hinge follows a
trapezoidal profile (v_max = 0.05 deg/s, a_max = 1e-4 deg/s^2) from its stowed
angle (panel 10: 90 deg, the others 180 deg) to 0, tracked by a PID controller
(K_p = 0.1, K_d = 0.002, K_i = 1e-4) whose integral is a model-owned state; the
interpolators and PIDs run in the scene's dynamics task (Listing 3). Panels
that are not deploying are locked at their stowed angle through
``constrained_state_in_msg`` (Listing 2); deployed panels are latched at the end
of their leg where they stand (within a small fraction of a degree of 0): like
a mechanical latch, and unlike a lock at exactly 0, this does not kick a panel
that is still settling, which would jolt its freshly unlocked children. The
joint ranges of the XML act as stops; a panel arriving at one takes an
inelastic impact. The scene is integrated with RKF45 (rtol 1e-5, atol 1e-6)
over 10 s task intervals, as in the peer's run.

Run:  mbsim run branching_panels [--backend pinocchio] [--out DIR] [--quick]
Writes DIR/branching_panels.parquet (the time series: t, theta_P and
theta_P_ref for each panel P = 10, 1p, 1n, 20, 2p, 2n), DIR/branching_panels.png
(Fig. 6) and DIR/branching_panels.json (metrics).

Dispersions, from Python: mbsim.scenarios.branching_panels.build() and run() take
the stowed angles, the vehicle file, the PID gains, the profile limits and the
integrator tolerances as keyword arguments (SI units in build's docstring); their
defaults are the paper's.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mbsim import RKF45, ScalarJointStateMsg, Scene, Simulation
from mbsim.campaign import KeyedOffsets, Retain, ScenarioCampaign, TruncatedNormal, Uniform
from mbsim.errors import ConfigurationError
from mbsim.fsw import JointPID, generate_profiles
from mbsim.scenario import scenario_main

MODEL = Path(__file__).resolve().parents[1] / "vehicles" / "branching_panels.xml"
PANELS = ("10", "1p", "1n", "20", "2p", "2n")
LEGS = (("10", "20"), ("1p", "2p"), ("1n", "2n"))  # deployment order (Fig. 4)
STOWED = {"10": np.pi / 2, "1p": np.pi, "1n": np.pi, "20": np.pi, "2p": np.pi, "2n": np.pi}
V_MAX, A_MAX = np.radians(0.05), np.radians(1e-4)
# Units of the saved time series (the columns of OUT/branching_panels.parquet).
SERIES_UNITS = {f"theta_{pid}{ref}": "rad" for pid in PANELS for ref in ("", "_ref")}


def lock_message(angle: float) -> ScalarJointStateMsg:
    """A stand-alone joint-state message holding ``angle`` (the paper's lockJoint)."""
    msg = ScalarJointStateMsg()
    payload = ScalarJointStateMsg.Payload()
    payload.state = angle
    msg.write(payload, 0.0)
    return msg


def build(backend: str = "mujoco", leg_duration: float = 5400.0, *,
          vehicle: str | Path = MODEL, stowed: Mapping[str, float] = STOWED,
          K_p: float = 0.1, K_d: float = 0.002, K_i: float = 0.0001,
          v_max: float = V_MAX, a_max: float = A_MAX, task_period: float = 10.0,
          rtol: float = 1e-5, atol: float = 1e-6) -> dict:
    """The scenario's simulation, its joints, profiles and recorders.

    Every keyword defaults to the paper's value.

    Args:
        backend: ``"mujoco"`` or ``"pinocchio"``.
        leg_duration: Duration of each of the three deployment legs (s); below 5400 s
            the same profiles run faster (time scaled by 5400 s / leg_duration).
        vehicle: MJCF file with bodies ``panel_P`` on hinges ``panel_P_deploy``, one
            for each panel P of ``PANELS``.
        stowed: Initial (stowed) hinge angle of each panel (rad), by panel name; each
            panel is locked there until its leg and deploys from there to 0.
        K_p: PID proportional gain (N m/rad), each panel.
        K_d: PID derivative gain (N m s/rad), each panel.
        K_i: PID integral gain (N m/(rad s)), each panel.
        v_max: Profile rate limit at leg_duration = 5400 s (rad/s).
        a_max: Profile acceleration limit at leg_duration = 5400 s (rad/s^2).
        task_period: Period of the task that runs the scene and the recorders (s).
        rtol: RKF45 relative tolerance (-).
        atol: RKF45 absolute tolerance (rad and rad/s).
    """
    missing = [pid for pid in PANELS if pid not in stowed]
    if missing:
        raise ConfigurationError(f"branching_panels: stowed has no angle for the panels "
                                 f"{missing}; give one (rad) for each of {list(PANELS)}")
    speed = 5400.0 / leg_duration
    sim = Simulation()
    sim.add_task("dynamics", task_period)
    scene = Scene.from_file(vehicle, backend=backend, integrator=RKF45(rtol=rtol, atol=atol))
    sim.add_model_to_task("dynamics", scene)

    joints = {}  # Listing 1
    for pid in PANELS:
        joints[pid] = scene.get_body(f"panel_{pid}").get_scalar_joint(f"panel_{pid}_deploy")
        joints[pid].set_position(stowed[pid])

    desired = {}
    for leg, panels in enumerate(LEGS):  # Listing 3
        for pid in panels:
            joint = joints[pid]
            act = scene.add_joint_single_actuator(f"panel_{pid}_deploy", joint)
            pid_ctrl = JointPID(K_p=K_p, K_d=K_d, K_i=K_i, name=f"pid_{pid}")
            position, velocity = generate_profiles(
                initial_point=stowed[pid], final_point=0.0, v_max=v_max * speed,
                a_max=a_max * speed**2,
                time_offset=leg * leg_duration, name=f"panel_{pid}")
            pid_ctrl.desired_in_msg.subscribe_to(position.interpolated_out_msg)
            pid_ctrl.desired_dot_in_msg.subscribe_to(velocity.interpolated_out_msg)
            pid_ctrl.measured_in_msg.subscribe_to(joint.state_out_msg)
            pid_ctrl.measured_dot_in_msg.subscribe_to(joint.state_dot_out_msg)
            act.actuator_in_msg.subscribe_to(pid_ctrl.output_out_msg)
            scene.add_model_to_dynamics_task(position, priority=50)
            scene.add_model_to_dynamics_task(velocity, priority=49)
            scene.add_model_to_dynamics_task(pid_ctrl, priority=25)
            desired[pid] = position

    recorders = {pid: joints[pid].state_out_msg.recorder() for pid in PANELS}
    recorders.update({f"{pid}_desired": desired[pid].interpolated_out_msg.recorder()
                      for pid in PANELS})
    for rec in recorders.values():
        sim.add_model_to_task("dynamics", rec, priority=-10)
    return {"sim": sim, "scene": scene, "joints": joints, "recorders": recorders,
            "desired": desired, "leg_duration": leg_duration, "stowed": dict(stowed)}


def deploy(setup: dict, leg_duration: float) -> None:
    """Run the three legs of ``leg_duration`` (s) on what :func:`build` returned: every
    panel locked stowed, each leg's panels released, then latched where they stand."""
    sim, joints = setup["sim"], setup["joints"]

    def lock(pid: str, angle: float) -> None:  # Listing 2
        joints[pid].constrained_state_in_msg.subscribe_to(lock_message(angle))

    for pid in PANELS:
        lock(pid, setup["stowed"][pid])
    for leg, panels in enumerate(LEGS):
        for pid in panels:
            joints[pid].constrained_state_in_msg.unsubscribe()
        sim.run((leg + 1) * leg_duration)
        for pid in panels:
            lock(pid, float(joints[pid].state_out_msg.payload.state))  # latched deployed


def tracking_errors_deg(setup: dict) -> dict[str, float]:
    """Each panel's largest |theta - theta_ref| during its leg (deg), after :func:`deploy`."""
    rec, leg_duration = setup["recorders"], setup["leg_duration"]
    t = rec[PANELS[0]].times
    tracking = {}
    for leg, panels in enumerate(LEGS):
        deploying = (t >= leg * leg_duration) & (t < (leg + 1) * leg_duration)
        for pid in panels:
            err = rec[pid].state[deploying] - rec[f"{pid}_desired"].state[deploying]
            tracking[pid] = float(np.degrees(np.max(np.abs(err))))
    return tracking


def max_tracking_error_deg(setup: dict) -> float:
    """The largest tracking error of any panel during its leg (deg)."""
    return max(tracking_errors_deg(setup).values())


def max_final_angle_deg(setup: dict) -> float:
    """The largest |theta| of any panel at the end, latched deployed (deg)."""
    return max(abs(float(np.degrees(r.state[-1]))) for pid, r in setup["recorders"].items()
               if pid in PANELS)


#: ``mbsim campaign branching_panels``: the PID gains +-20 % and the stowed angles
#: up to 1 deg short of their stops (truncated normal, 0.5 deg); the centre panels'
#: angles at every task tick.
CAMPAIGN = ScenarioCampaign(
    dispersions={"K_p": Uniform(0.08, 0.12), "K_d": Uniform(0.0016, 0.0024),
                 "stowed": KeyedOffsets(STOWED, TruncatedNormal(
                     0.0, np.radians(0.5), np.radians(-1.0), 0.0, shape=(len(PANELS),)))},
    retain=[Retain(f"joints.{pid}.state_out_msg", ("state",), prefix=f"theta_{pid}_")
            for pid in ("10", "20")],
    metrics={"max_tracking_error_deg": max_tracking_error_deg,
             "max_final_angle_deg": max_final_angle_deg},
    procedure=deploy, length_parameter="leg_duration", full=5400.0, quick=1500.0)


def run(backend: str = "mujoco", leg_duration: float = 5400.0, **parameters: Any) -> dict:
    """Run the three legs of ``leg_duration`` (s); returns metrics and time histories.

    ``parameters`` go to :func:`build` (keyword arguments, SI units).
    """
    setup = build(backend, leg_duration, **parameters)
    scene, rec = setup["scene"], setup["recorders"]
    start = time.perf_counter()
    deploy(setup, leg_duration)
    wall = time.perf_counter() - start
    t = rec[PANELS[0]].times
    return {
        "backend": backend,
        "simulated_s": 3 * leg_duration,
        "max_tracking_error_deg": tracking_errors_deg(setup),
        "final_angle_deg": {pid: float(np.degrees(rec[pid].state[-1])) for pid in PANELS},
        "derivative_evaluations": scene.integrator.n_evaluations,
        "wall_s": wall,
        "us_per_evaluation": 1e6 * wall / max(1, scene.integrator.n_evaluations),
        "series": {"t": t, **{f"theta_{pid}": rec[pid].state for pid in PANELS},
                   **{f"theta_{pid}_ref": rec[f"{pid}_desired"].state for pid in PANELS}},
        "leg_duration": leg_duration,
    }


def plot(result: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s, leg = result["series"], result["leg_duration"]
    t_min = s["t"] / 60.0
    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5), sharex=True)
    for ax, pid in zip(axes.T.ravel(), PANELS):
        ax.plot(t_min, np.degrees(s[f"theta_{pid}_ref"]), "-", color="tab:blue",
                label="commanded")
        ax.plot(t_min, np.degrees(s[f"theta_{pid}"]), "--", color="tab:red", label="achieved")
        for k in (1, 2):
            ax.axvline(k * leg / 60.0, color="gray", ls=":", lw=1)
        ax.set_title(f"panel {pid}")
        ax.set_ylabel("angle [deg]")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("Time [min]")
    axes[0, 0].legend(loc="upper right")
    fig.suptitle(f"Staged deployment of the branching array ({result['backend']} backend); "
                 "dotted: phase boundaries")
    fig.tight_layout()
    path = out / "branching_panels.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def _summary(m: dict) -> str:
    angles = ", ".join(f"{p}: {a:.4f}" for p, a in m["final_angle_deg"].items())
    return (f"final angles [deg] {angles}; max tracking error "
            f"{max(m['max_tracking_error_deg'].values()):.3g} deg")


def main(argv: Sequence[str] | None = None) -> int:
    return scenario_main(argv, name="branching_panels", doc=__doc__, run=run,
                         units=SERIES_UNITS, plot=plot, summary=_summary, full=5400.0,
                         quick=1500.0,
                         quick_help="legs of 1500 s, profiles 3.6x faster (for tests)")

if __name__ == "__main__":
    raise SystemExit(main())
