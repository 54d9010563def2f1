"""What every Basilisk configuration of the suite shares: counting, running, end state."""

from __future__ import annotations

import time
from typing import Any

import numpy as np


def make_counter() -> Any:
    """A Basilisk model that counts its calls; in a scene's dynamics task it counts
    derivative evaluations. Basilisk keeps no such count itself."""
    from Basilisk.architecture import sysModel

    class EvaluationCounter(sysModel.SysModel):
        def __init__(self) -> None:
            super().__init__()
            self.ModelTag = "evaluation_counter"
            self.count = 0

        def UpdateState(self, current_nanos: int) -> None:
            self.count += 1

    return EvaluationCounter()


def run(setup: dict, duration: float) -> float:
    """Run an initialized setup to ``duration`` seconds; wall time of the run alone."""
    from Basilisk.utilities import macros

    sim = setup["sim"]
    sim.ConfigureStopTime(macros.sec2nano(duration))
    start = time.perf_counter()
    sim.ExecuteSimulation()
    return time.perf_counter() - start


def end_state(setup: dict) -> dict[str, list[float]]:
    """qpos/qvel of the scene (MuJoCo's layout, as mbsim's)."""
    state = setup["scene"].stateOutMsg.read()
    return {"q": np.ravel(state.qpos).tolist(), "v": np.ravel(state.qvel).tolist()}


def attitude_fsw(sc_state_msg: Any, rw_config_msg: Any, veh_config_msg: Any,
                 rw_speeds_msg: Any, K: float, P: float) -> tuple:
    """The peer's flight software of the reaction-wheel scenario: simple navigation
    from ``sc_state_msg``, inertial pointing, the tracking error, MRP feedback (no
    integral term) and the wheel torque mapping on the bus axes; returns
    (nav, guidance, error, control, torque_map), to add to a task in that order."""
    from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpFeedback, rwMotorTorque
    from Basilisk.simulation import simpleNav

    nav = simpleNav.SimpleNav()
    nav.ModelTag = "simple_nav"
    nav.scStateInMsg.subscribeTo(sc_state_msg)
    guidance = inertial3D.inertial3D()
    guidance.ModelTag = "inertial_pointing"
    guidance.sigma_R0N = [0.0, 0.0, 0.0]
    error = attTrackingError.attTrackingError()
    error.ModelTag = "att_tracking_error"
    error.attNavInMsg.subscribeTo(nav.attOutMsg)
    error.attRefInMsg.subscribeTo(guidance.attRefOutMsg)
    control = mrpFeedback.mrpFeedback()
    control.ModelTag = "mrp_feedback"
    control.K, control.P, control.Ki, control.integralLimit = K, P, -1.0, 0.0
    control.guidInMsg.subscribeTo(error.attGuidOutMsg)
    control.vehConfigInMsg.subscribeTo(veh_config_msg)
    control.rwParamsInMsg.subscribeTo(rw_config_msg)
    control.rwSpeedsInMsg.subscribeTo(rw_speeds_msg)
    torque_map = rwMotorTorque.rwMotorTorque()
    torque_map.ModelTag = "rw_motor_torque"
    torque_map.controlAxes_B = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    torque_map.rwParamsInMsg.subscribeTo(rw_config_msg)
    torque_map.vehControlInMsg.subscribeTo(control.cmdTorqueOutMsg)
    return nav, guidance, error, control, torque_map
