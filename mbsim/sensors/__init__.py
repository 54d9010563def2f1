"""Sensor models for flight software: IMU, star tracker, coarse Sun sensors, magnetometer.

Each reads truth messages (a frame's state, a field) in a flight-software task
and writes a measurement message with seeded, reproducible noise: a sensor's
draws come from ``numpy.random.Generator(PCG64(SeedSequence(seed)))``, restarted
at ``reset`` (two runs with the same seed see the same noise) and saved in
checkpoints (``state_dict``). The draws run in Python, so a task holding a sensor
is not one compiled program (``Simulation.describe()`` says so).
"""

from mbsim.sensors.allan import allan_deviation, gauss_markov_allan_variance
from mbsim.sensors.imu import Imu, ImuSensorMsg
from mbsim.sensors.magnetometer import Magnetometer, TamSensorMsg
from mbsim.sensors.star_tracker import StarTracker, STSensorMsg
from mbsim.sensors.sun_sensors import CoarseSunSensors, CSSArrayMsg

__all__ = ["Imu", "ImuSensorMsg", "StarTracker", "STSensorMsg", "CoarseSunSensors",
           "CSSArrayMsg", "Magnetometer", "TamSensorMsg", "allan_deviation",
           "gauss_markov_allan_variance"]
