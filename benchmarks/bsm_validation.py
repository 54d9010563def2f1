"""Cross-validation of mbsim against Basilisk's back-substitution method (BSM).

Runs each scenario in mbsim (both backends) and in BSM (``bsk_bsm.py``), with the
same integrator (RK4) and step, samples both at the same times and prints, per
state, max |mbsim - BSM| over the run and that divided by the state's peak
|value| (docs/bsm_validation.md explains every row):

- the reaction-wheel scenario, BSM's hub the bus alone (the naive setup);
- the same, BSM's hub carrying the wheels' mass and inertia (``bsm_setup``), mbsim
  with its gravity on each body (the paper's), then with BSM's gravity (the
  field at the composite centre of mass, ``FieldAtMassCentre``);
- a hub with one hinged panel on a spring and damper (``hinged_panel.xml``), at
  a fine and at a coarse RK4 step.

Run:  python benchmarks/bsm_validation.py [--quick]   (needs the bench extra)
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from mbsim import RK4, Scene, Simulation
from mbsim.effects.gravity_models import MU_EARTH, PointMassGravityModel
from mbsim.errors import SlowPathWarning
from mbsim.scenarios import rw_attitude_control as rw
from mbsim.vehicle import load_vehicle

from bsk_bsm import PANEL_MODEL, WHEELS, History, panel_history, rw_history
from bsm_setup import FieldAtMassCentre, RigidHub, balanced_wheel_hub

BACKENDS = ("mujoco", "pinocchio")
# The panel case: a tumbling hub and a deflected panel, free of external forces.
PANEL_SIGMA_BN = np.array([0.1, 0.2, -0.3])
PANEL_OMEGA_BN_B = np.array([0.02, -0.03, 0.05])  # rad/s
PANEL_THETA, PANEL_THETA_DOT = np.radians(5.0), 0.01  # rad, rad/s
PANEL_STEP = 0.01  # s
# A step at which the two RK4s' attitude parametrizations (BSM: MRPs; mbsim: the
# quaternion on its Lie group) differ visibly: the integrator's residual.
PANEL_COARSE_STEP = 0.5  # s


def _frame_history(rec: object) -> History:
    return {"t": rec.times, "r_BN_N": rec.r_BN_N, "v_BN_N": rec.v_BN_N,
            "sigma_BN": rec.sigma_BN, "omega_BN_B": rec.omega_BN_B}


def rw_mbsim(backend: str, duration: float = 600.0, bsm_gravity: bool = False) -> History:
    """The reaction-wheel scenario in mbsim, sampled every 0.1 s (bsk_bsm's History).

    ``bsm_gravity``: Earth's field at the composite centre of mass on every body, as
    BSM applies it; False: the scenario's, each body's gravity at its own centre of
    mass (with the gravity-gradient torque that implies).
    """
    field = None
    if bsm_gravity:
        vehicle = load_vehicle(rw.MODEL)
        masses = [vehicle.bodies.mass[vehicle.index("body", b)] for b in ("bus", *WHEELS)]
        field = FieldAtMassCentre(PointMassGravityModel(MU_EARTH), np.array(masses))
    setup = rw.build(backend, gravity_field=field)
    sim, scene, recs = setup["sim"], setup["scene"], setup["recorders"]
    bus = scene.get_body("bus").get_origin().state_out_msg.recorder()
    sim.add_model_to_task("fsw", bus, priority=-100)
    sim.run(duration)
    out = _frame_history(bus)
    out.update(Omega=np.column_stack([r.state for r in recs["speeds"]]),
               u_s=np.column_stack([r.input for r in recs["torques"]]),
               sigma_BR=recs["guidance"].sigma_BR, omega_BR_B=recs["guidance"].omega_BR_B)
    return out


def panel_mbsim(backend: str, duration: float, step: float = PANEL_STEP) -> History:
    """The hub-and-panel vehicle in mbsim, RK4 at ``step`` (s), sampled every step, from
    the state of :func:`panel_bsm`; no gravity."""
    sim = Simulation()
    sim.add_task("dynamics", step)
    scene = Scene.from_file(PANEL_MODEL, backend=backend, integrator=RK4())
    sim.add_model_to_task("dynamics", scene, priority=100)
    hub = scene.get_body("hub")
    hinge = scene.get_body("panel").get_scalar_joint("panelHinge")
    recs = (hub.get_origin().state_out_msg.recorder(), hinge.state_out_msg.recorder(),
            hinge.state_dot_out_msg.recorder())
    for rec in recs:
        sim.add_model_to_task("dynamics", rec, priority=-100)
    hub.set_attitude(PANEL_SIGMA_BN)
    hub.set_attitude_rate(PANEL_OMEGA_BN_B)
    hinge.set_position(PANEL_THETA)
    hinge.set_velocity(PANEL_THETA_DOT)
    sim.run(duration)
    out = _frame_history(recs[0])
    out.update(theta=recs[1].state[:, None], theta_dot=recs[2].state[:, None])
    return out


def bus_alone() -> RigidHub:
    """The naive BSM hub of the reaction-wheel scenario: the bus without its wheels."""
    return balanced_wheel_hub(load_vehicle(rw.MODEL), "bus", WHEELS)[1]


def panel_bsm(duration: float, step: float = PANEL_STEP) -> History:
    """The same case in BSM (the same initial state)."""
    return panel_history(duration, step, PANEL_SIGMA_BN, PANEL_OMEGA_BN_B, PANEL_THETA,
                         PANEL_THETA_DOT)


def residuals(a: History, b: History) -> dict[str, tuple[float, float]]:
    """Per state: (max |a - b| over samples and components, that / max |b|).

    Both histories must be sampled at the same times (checked to 1 ns).
    """
    if a["t"].shape != b["t"].shape or np.abs(a["t"] - b["t"]).max() > 1e-9:
        raise ValueError(f"the histories are not sampled at the same times "
                         f"({a['t'].shape} and {b['t'].shape} samples)")
    out = {}
    for name in b:
        if name == "t":
            continue
        diff = float(np.abs(np.asarray(a[name]) - np.asarray(b[name])).max())
        peak = float(np.abs(b[name]).max())
        out[name] = (diff, diff / peak if peak > 0 else float("inf"))
    return out


def _cases(quick: bool) -> list[tuple[str, Callable[[], History], Callable[[str], History]]]:
    """(label, BSM history, mbsim history per backend) of every row group."""
    t_rw, t_panel = (60.0, 20.0) if quick else (600.0, 120.0)
    return [
        ("RW, BSM hub = bus alone (naive); mbsim gravity per body",
         lambda: rw_history(t_rw, hub=bus_alone()), lambda be: rw_mbsim(be, t_rw)),
        ("RW, BSM hub = bus + wheels; mbsim gravity per body (the paper's)",
         lambda: rw_history(t_rw), lambda be: rw_mbsim(be, t_rw)),
        ("RW, BSM hub = bus + wheels; mbsim gravity at the mass centre (BSM's)",
         lambda: rw_history(t_rw), lambda be: rw_mbsim(be, t_rw, bsm_gravity=True)),
        (f"hinged panel, spring and damper, RK4 {PANEL_STEP} s",
         lambda: panel_bsm(t_panel), lambda be: panel_mbsim(be, t_panel)),
        (f"hinged panel, spring and damper, RK4 {PANEL_COARSE_STEP} s",
         lambda: panel_bsm(t_panel, PANEL_COARSE_STEP),
         lambda be: panel_mbsim(be, t_panel, PANEL_COARSE_STEP)),
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs (60 s and 20 s)")
    args = parser.parse_args(argv)
    # FieldAtMassCentre is a Python gravity source, so its gravity model runs in Python
    # and says so; expected here, and time is not what this script measures.
    warnings.filterwarnings("ignore", category=SlowPathWarning)
    start = time.perf_counter()
    for label, bsm, mbsim_run in _cases(args.quick):
        ref = bsm()
        runs = {be: mbsim_run(be) for be in BACKENDS}
        print(f"\n### {label}; {ref['t'][-1]:.0f} s, {len(ref['t'])} samples\n")
        print("| state | peak | " + " | ".join(f"{be}: max diff | {be}: / peak" for be in BACKENDS)
              + " |")
        print("|---|---|" + "---|---|" * len(BACKENDS))
        res = {be: residuals(runs[be], ref) for be in BACKENDS}
        for name in res[BACKENDS[0]]:
            peak = float(np.abs(ref[name]).max())
            cells = " | ".join(f"{res[be][name][0]:.2e} | {res[be][name][1]:.1e}"
                               for be in BACKENDS)
            print(f"| {name} | {peak:.3g} | {cells} |")
        print(f"\nfinal |sigma_BR|: BSM {np.linalg.norm(ref['sigma_BR'][-1]):.4e}, "
              + ", ".join(f"mbsim {be} {np.linalg.norm(runs[be]['sigma_BR'][-1]):.4e}"
                          for be in BACKENDS) if "sigma_BR" in ref else "")
    print(f"\n({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
