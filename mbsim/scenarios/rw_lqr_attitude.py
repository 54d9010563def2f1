"""LQR attitude control of the reaction-wheel vehicle, designed from its linearization,
against the paper's MRP feedback from the same initial error.

The plant: the paper's reaction-wheel scene (:mod:`mbsim.scenarios.rw_attitude_control`:
bus and three hinged wheels, point-mass gravity on all four bodies) linearized
by ``scene.linearize`` at the reference attitude (sigma_BN = 0), at rest, the
wheels at their initial speeds, the three wheel motor torques as inputs. The
design keeps the bus attitude and rate rows and columns ([theta_BR, omega_BR_B],
the wheel speeds' coupling in them included) and solves the LQR with Bryson's
weights (theta 0.1 rad, omega 0.01 rad/s, u 0.2 N m): ``K = R^-1 B^T P``.
Both backends' designs are computed; their gains agree to round-off.

Both loops run the paper's 10 Hz flight software (navigation, inertial
pointing, tracking error), RK4 at 0.1 s, 0.2 N m wheel saturation; the LQR
(:class:`mbsim.fsw.lqr.AttitudeLqr`) replaces the MRP feedback and torque map.

Run:  mbsim run rw_lqr_attitude [--backend pinocchio] [--out DIR] [--quick]
Writes DIR/rw_lqr_attitude.parquet (t, sigma_BR_lqr_1..3, sigma_BR_mrp_1..3,
omega_BR_B_lqr_1..3, omega_BR_B_mrp_1..3, u_s_lqr_1..3, u_s_mrp_1..3),
DIR/rw_lqr_attitude.png (the comparison) and DIR/rw_lqr_attitude.json (settling
times, peak wheel torques, the gain and its difference between backends).

Dispersions, from Python: design(backend, **parameters) and run(backend, duration,
**parameters) take rw_attitude_control.build's keyword arguments (initial state,
inertia, wheel parameters; SI units in its docstring), the same for both loops.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mbsim.fsw.lqr import lqr_gain
from mbsim.linearization import LinearPlant
from mbsim.scenario import scenario_main
from mbsim.scenarios import rw_attitude_control as rw

#: Bryson's rule: the largest acceptable attitude (rad), rate (rad/s) and torque (N m).
THETA_MAX, OMEGA_MAX = 0.1, 0.01
SETTLING_FRACTION = 0.02  # settled: |theta_BR| stays within 2 % of its initial value
SERIES_UNITS = {f"{name}_{law}": unit for law in ("lqr", "mrp")
                for name, unit in (("sigma_BR", "-"), ("omega_BR_B", "rad/s"), ("u_s", "N m"))}


def design(backend: str = "mujoco", **parameters: Any) -> tuple[np.ndarray, LinearPlant]:
    """The LQR gain (3, 6) on [theta_BR (rad), omega_BR_B (rad/s)] and the plant
    it is designed on: the scene of ``rw_attitude_control.build(backend,
    **parameters)`` at sigma_BN = 0, at rest, linearized in the wheel motor torques."""
    setup = rw.build(backend, **{**parameters, "sigma_BN": (0.0, 0.0, 0.0),
                                 "omega_BN_B": (0.0, 0.0, 0.0)})
    sim, scene = setup["sim"], setup["scene"]
    sim.initialize()
    wheels = [scene.get_actuator(f"rw{i}Act") for i in (1, 2, 3)]
    for act in wheels:  # flight software writes them at its first tick: zero until then
        act.actuator_in_msg.source.write(None, 0.0, input=0.0)
    plant = scene.linearize(wheels)
    names = plant.state_names
    rows = [names.index(f"bus.{q}_{c}") for q in ("theta", "omega") for c in "xyz"]
    A, B = plant.A[np.ix_(rows, rows)], plant.B[rows]
    u_max = float(parameters.get("u_max", rw.WHEEL_U_MAX))
    Q = np.diag([THETA_MAX**-2] * 3 + [OMEGA_MAX**-2] * 3)
    return lqr_gain(A, B, Q, np.eye(3) / u_max**2), plant


def settling_time(t: np.ndarray, sigma_BR: np.ndarray) -> float:
    """The time (s) after which the error angle 4 atan|sigma_BR| stays within
    SETTLING_FRACTION of its initial value; inf if it never does."""
    angle = 4 * np.arctan(np.linalg.norm(sigma_BR, axis=1))
    outside = np.flatnonzero(angle > SETTLING_FRACTION * angle[0])
    if not len(outside):
        return float(t[0])
    return float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else float("inf")


def run(backend: str = "mujoco", duration: float = 600.0, **parameters: Any) -> dict:
    """Both loops for ``duration`` (s) from the same initial error; metrics and series."""
    gains = {be: design(be, **parameters)[0] for be in ("mujoco", "pinocchio")}
    K = gains[backend]
    results = {"lqr": rw.run(backend, duration, K_lqr=K, **parameters),
               "mrp": rw.run(backend, duration, **parameters)}
    series: dict[str, np.ndarray] = {"t": results["lqr"]["series"]["t"]}
    metrics: dict[str, Any] = {"backend": backend, "simulated_s": duration,
                               "K_lqr": K.tolist(),
                               "gain_rel_diff_backends": float(
                                   np.abs(gains["mujoco"] - gains["pinocchio"]).max()
                                   / np.abs(gains["pinocchio"]).max())}
    for law, res in results.items():
        s = res["series"]
        for name in ("sigma_BR", "omega_BR_B", "u_s"):
            series[f"{name}_{law}"] = s[name]
        metrics[f"settling_time_s_{law}"] = settling_time(s["t"], s["sigma_BR"])
        metrics[f"peak_wheel_torque_N_m_{law}"] = res["max_wheel_torque_N_m"]
        metrics[f"final_sigma_BR_norm_{law}"] = res["final_sigma_BR_norm"]
    for key in ("derivative_evaluations", "wall_s"):
        metrics[key] = sum(r[key] for r in results.values())
    metrics["us_per_evaluation"] = 1e6 * metrics["wall_s"] / max(1, metrics[
        "derivative_evaluations"])
    return {**metrics, "series": series}


def plot(result: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["series"]
    t_min = s["t"] / 60.0
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(14, 4.2), sharex=True)
    for law, style in (("lqr", "-"), ("mrp", "--")):
        label = {"lqr": "LQR (from linearize)", "mrp": "MRP feedback (paper)"}[law]
        angle = 4 * np.arctan(np.linalg.norm(s[f"sigma_BR_{law}"], axis=1))
        ax1.semilogy(t_min, np.degrees(angle), style, label=label)
        ax2.semilogy(t_min, np.linalg.norm(s[f"omega_BR_B_{law}"], axis=1), style, label=label)
        ax3.plot(t_min, np.abs(s[f"u_s_{law}"]).max(axis=1), style, label=label)
    ax1.set(xlabel="Time [min]", ylabel="Attitude error angle [deg]",
            title="Attitude error (settling: 2 % of the initial angle)")
    ax2.set(xlabel="Time [min]", ylabel=r"$|\omega_{BR}|$ [rad/s]", title="Rate error")
    ax3.set(xlabel="Time [min]", ylabel="max |u_s| [N m]", title="Largest wheel motor torque")
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    fig.suptitle(f"LQR vs MRP feedback, reaction-wheel vehicle ({result['backend']} backend)")
    fig.tight_layout()
    path = out / "rw_lqr_attitude.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]


def _summary(m: dict) -> str:
    return (f"settling time LQR {m['settling_time_s_lqr']:.1f} s, MRP "
            f"{m['settling_time_s_mrp']:.1f} s; peak wheel torque LQR "
            f"{m['peak_wheel_torque_N_m_lqr']:.3f} N m, MRP {m['peak_wheel_torque_N_m_mrp']:.3f}"
            f" N m; gains between backends differ by {m['gain_rel_diff_backends']:.1e}")


def main(argv: Sequence[str] | None = None) -> int:
    return scenario_main(argv, name="rw_lqr_attitude", doc=__doc__, run=run,
                         units=SERIES_UNITS, plot=plot, summary=_summary, full=600.0,
                         quick=60.0, quick_help="60 s instead of 10 min (for tests)")


if __name__ == "__main__":
    raise SystemExit(main())
