"""One look at the robot per state tick: a single ALMemory ``getListData`` call for the
joint encoders, the stiffness, the torso IMU, the motors' temperatures and currents, and
NAOqi's fall report.

The fall keys (``robotHasFallen``, ``ALMotion/RobotIsFalling``) are probed once per
connection and left out where the robot has none, so the same reader serves a NAO with
its fall manager in any state and the mock. A fall is either NAOqi's report or the torso
past the fall tilt (the evaluators' rule), whichever comes first.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from models.robot.joints import JOINT_NAMES, N_JOINTS
from nao_bridge.naoqi import NaoqiError, NaoqiLink, Services
from nao_bridge.safety import tilt_deg

log = logging.getLogger("bridge")
_DEVICE = "Device/SubDeviceList"
JOINT_KEYS = [f"{_DEVICE}/{n}/Position/Sensor/Value" for n in JOINT_NAMES]
STIFFNESS_KEYS = [f"{_DEVICE}/{n}/Hardness/Actuator/Value" for n in JOINT_NAMES]
IMU_KEYS = [f"{_DEVICE}/InertialSensor/Angle{a}/Sensor/Value" for a in "XY"]
TEMPERATURE_KEYS = [f"{_DEVICE}/{n}/Temperature/Sensor/Value" for n in JOINT_NAMES]
CURRENT_KEYS = [f"{_DEVICE}/{n}/ElectricCurrent/Sensor/Value" for n in JOINT_NAMES]
_SENSOR_KEYS = JOINT_KEYS + STIFFNESS_KEYS + IMU_KEYS + TEMPERATURE_KEYS + CURRENT_KEYS
FALL_KEYS = ["robotHasFallen", "ALMotion/RobotIsFalling"]


@dataclass(frozen=True)
class Reading:
    time: float
    joints: np.ndarray
    stiffness: np.ndarray
    imu: np.ndarray
    tilt: float
    fallen: bool
    #: Each joint's motor temperature (deg C) and current (A).
    temperature: np.ndarray
    current: np.ndarray


class Reader:
    def __init__(self, link: NaoqiLink, fall_tilt_deg: float) -> None:
        self.link = link
        self.fall_tilt_deg = fall_tilt_deg
        self._generation = -1
        self._keys: list[str] = []

    def read(self) -> Reading:
        """Raises LinkDown or NaoqiError; never returns stale values."""
        values = self.link.call(self._fetch)
        now = time.monotonic()
        n, count = N_JOINTS, len(_SENSOR_KEYS)
        try:
            numbers = np.array(values[:count], dtype=float)
        except (TypeError, ValueError):
            raise NaoqiError("ALMemory returned a non-number for a sensor key") from None
        if numbers.shape != (count,) or not np.all(np.isfinite(numbers)):
            raise NaoqiError("ALMemory returned too few or non-finite sensor values")
        imu = numbers[2 * n : 2 * n + 2]
        tilt = tilt_deg(float(imu[0]), float(imu[1]))
        reported = any(bool(v) for v in values[count:])
        return Reading(
            time=now,
            joints=numbers[:n],
            stiffness=numbers[n : 2 * n],
            imu=imu,
            tilt=tilt,
            fallen=reported or tilt > self.fall_tilt_deg,
            temperature=numbers[2 * n + 2 : 3 * n + 2],
            current=numbers[3 * n + 2 :],
        )

    def _fetch(self, services: Services) -> list:
        if services.generation != self._generation:
            self._keys = _SENSOR_KEYS + self._probe(services)
            self._generation = services.generation
        return services.memory.getListData(self._keys)

    @staticmethod
    def _probe(services: Services) -> list[str]:
        found = []
        for key in FALL_KEYS:
            try:
                services.memory.getData(key)
                found.append(key)
            except RuntimeError:
                log.info("this robot has no ALMemory key %s; falls come from the IMU", key)
        return found
