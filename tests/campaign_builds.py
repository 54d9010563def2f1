"""Build functions for the campaign tests (module-level, so that worker processes,
and a campaign process started by a test, import them by name)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mbsim import Model, TorqueAtSiteMsg
from mbsim.campaign import Campaign, Inertia, Retain, Uniform, UniformAttitude
from mbsim.scenarios import rw_attitude_control as rw

KICK_TIME = 5.0  # s: when a kicked run's bus torque jumps to KICK_TORQUE
KICK_TORQUE = 1e300  # N m: the state overflows within a step


class Kick(Model):
    """A bus torque of 0 until KICK_TIME, then KICK_TORQUE about x."""

    def __init__(self) -> None:
        super().__init__("kick")
        self.torque_out_msg = TorqueAtSiteMsg("kick.torque_out_msg")

    def reset(self, t: float) -> None:
        self.update(t)

    def update(self, t: float) -> None:
        self.torque_out_msg.write(time=t, torque_S=[KICK_TORQUE if t >= KICK_TIME else 0.0,
                                                    0.0, 0.0])


def faulty_rw(backend: str = "mujoco", *, fault: float = 0.0, **parameters: Any) -> dict:
    """The reaction-wheel scenario; ``fault`` > 0.75 raises in the build, ``fault`` in
    (0.5, 0.75] kicks the bus at KICK_TIME (the run goes non-finite)."""
    if fault > 0.75:
        raise ValueError(f"fault {fault} > 0.75: this build refuses")
    setup = rw.build(backend, **parameters)
    if fault > 0.5:
        scene = setup["scene"]
        act = scene.add_torque_actuator("kick", scene.get_body("bus").get_origin())
        kick = Kick()
        act.torque_in_msg.subscribe_to(kick.torque_out_msg)
        setup["sim"].add_model_to_task("fsw", kick, priority=1000)
    return setup


def rw_campaign(runs: int, seed: int = 7, duration: float = 20.0, build: Any = rw.build,
                **dispersions: Any) -> Campaign:
    """The reaction-wheel campaign of the issue (attitude, rates, bus inertia, torque
    limit), short runs, retaining the tracking errors every second."""
    return Campaign(
        build, duration=duration, runs=runs, seed=seed, parameters={"backend": "mujoco"},
        dispersions={"sigma_BN": UniformAttitude(4 * np.arctan(0.3)),
                     "omega_BN_B": Uniform(-0.03, 0.03, shape=(3,)),
                     "I_bus_B": Inertia((900.0, 800.0, 600.0), Uniform(0.9, 1.1, shape=(3,)),
                                        axes_max_angle=np.radians(5.0)),
                     "u_max": Uniform(0.16, 0.24), **dispersions},
        retain=[Retain("recorders.guidance.msg", ("sigma_BR", "omega_BR_B"), period=1.0)],
        metrics=rw.CAMPAIGN.metrics)


def faulty_campaign(runs: int, seed: int = 7) -> Campaign:
    return rw_campaign(runs, seed, build=faulty_rw, fault=Uniform(0.0, 1.0))
