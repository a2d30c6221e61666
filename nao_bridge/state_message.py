"""The bridge's ``state`` message (:class:`models.wire.robot_protocol.RobotState`) from
one reading."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from models.wire.robot_protocol import RobotState
from nao_bridge.config import BridgeConfig
from nao_bridge.execution import Execution
from nao_bridge.health import hottest
from nao_bridge.reader import Reading


def robot_state(
    config: BridgeConfig,
    reading: Reading | None,
    running: Execution | None,
    seq: int,
    heartbeat_age: float | None,
    health: str,
    falls_last_hour: int,
    estop: str,
) -> RobotState:
    """``running``: the execution under way (None when idle); ``estop``: the latched
    e-stop's reason ("" when none is)."""
    measured: dict[str, Any] = {}
    if reading is not None:
        joint, temperature = hottest(reading.temperature)
        measured = {
            "hottest_joint": joint,
            "max_temperature": temperature,
            "falls_last_hour": falls_last_hour,
            "health": health,
        }
    return RobotState(
        robot=config.robot,
        target=config.target,
        time=time.time(),
        seq=seq,
        connected=reading is not None,
        joints=[] if reading is None else reading.joints.tolist(),
        stiffness=[] if reading is None else np.clip(reading.stiffness, 0, 1).tolist(),
        imu=[] if reading is None else reading.imu.tolist(),
        tilt=0.0 if reading is None else reading.tilt,
        fallen=reading is not None and reading.fallen,
        busy=running is not None,
        execution=running.id if running is not None else "",
        progress=running.progress() if running is not None else 0.0,
        heartbeat_age=-1.0 if heartbeat_age is None else heartbeat_age,
        max_speed=config.max_speed,
        estop=estop,
        **measured,
    )
