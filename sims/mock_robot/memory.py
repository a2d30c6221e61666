"""ALMemory of the mock robot: NAOqi's key names for what the mock's world measures, the
data a script inserts, and the events (:mod:`sims.mock_robot.events`).

The measured keys are read from the world's latest snapshot (the units and signs of the
inertial unit's, the feet's and the motors': :mod:`sims.mock_robot.sensors`) and are
read-only: writing one (``insertData``, ``raiseEvent``) is refused, since the robot would
overwrite it at its next tick. ``insertData`` only stores (it notifies no subscriber);
``raiseEvent`` stores and fires. A declared event that was never raised reads as None.
"""

from __future__ import annotations

import threading
from typing import Any

import qi

from models.robot.identity import MOCK_MARK, MOCK_MARK_VALUE
from models.robot.joints import BODY_NAMES
from sims.mock_robot.events import OWN_EVENTS, EventHub, Subscriber, WorldEvents
from sims.mock_robot.replies import naoqi_errors
from sims.mock_robot.sensors import CONTACT_KG, FSR_NAMES
from sims.mock_robot.world import RealWorld

_DEVICE = "Device/SubDeviceList"
_IMU = f"{_DEVICE}/InertialSensor"
#: ALMemory's foot names and ALFsr's key prefixes, in the snapshot's foot order.
_FEET = (("LFoot", "left"), ("RFoot", "right"))


def memory_keys(marked: bool = True) -> dict[str, Any]:
    """Every measured ALMemory key of the mock, mapped to how to read it from a world
    (joint arrays are NAOqi's 26-joint Body, hands included); ``marked``: with the key
    that says it is the mock (without it, it answers as a NAO does)."""
    keys: dict[str, Any] = {}
    for j, name in enumerate(BODY_NAMES):
        keys[f"{_DEVICE}/{name}/Position/Sensor/Value"] = lambda w, s, j=j: float(s.sensors[j])
        keys[f"{_DEVICE}/{name}/Position/Actuator/Value"] = lambda w, s, j=j: float(s.commands[j])
        keys[f"{_DEVICE}/{name}/Hardness/Actuator/Value"] = lambda w, s, j=j: float(s.stiffness[j])
        keys[f"{_DEVICE}/{name}/Temperature/Sensor/Value"] = lambda w, s, j=j: float(
            s.readings.temperature[j]
        )
        keys[f"{_DEVICE}/{name}/ElectricCurrent/Sensor/Value"] = lambda w, s, j=j: float(
            s.readings.current[j]
        )
    for i, axis in enumerate("XYZ"):
        keys[f"{_IMU}/Angle{axis}/Sensor/Value"] = lambda w, s, i=i: float(s.imu[i])
        for gyro in ("Gyroscope", "Gyr"):  # NAOqi 2.x's name, then 1.x's
            keys[f"{_IMU}/{gyro}{axis}/Sensor/Value"] = lambda w, s, i=i: float(s.readings.gyro[i])
        for acc in ("Accelerometer", "Acc"):  # SI under both names (1.x's AccX was not)
            keys[f"{_IMU}/{acc}{axis}/Sensor/Value"] = lambda w, s, i=i: float(s.readings.acc[i])
    for f, (foot, side) in enumerate(_FEET):
        for k, fsr in enumerate(FSR_NAMES):
            keys[f"{_DEVICE}/{foot}/FSR/{fsr}/Sensor/Value"] = lambda w, s, f=f, k=k: float(
                s.readings.fsr[f, k]
            )
        total = lambda w, s, f=f: float(s.readings.fsr[f].sum())  # noqa: E731
        keys[f"{_DEVICE}/{foot}/FSR/TotalWeight/Sensor/Value"] = total
        keys[f"{side}FootTotalWeight"] = total
        keys[f"{side}FootContact"] = lambda w, s, f=f: float(s.readings.fsr[f].sum() > CONTACT_KG)
    keys["footContact"] = lambda w, s: float(s.readings.fsr.sum(axis=1).max() > CONTACT_KG)
    keys["robotHasFallen"] = lambda w, s: bool(s.fallen)
    keys["ALMotion/RobotIsFalling"] = lambda w, s: bool(s.fallen)
    keys["Dualsim/FallCause"] = lambda w, s: s.fall_cause
    keys["Dualsim/MotionCommands"] = lambda w, s: w.generator.commands_received
    keys["Dualsim/Overruns"] = lambda w, s: w.overruns
    keys["Dualsim/Engine"] = lambda w, s: w.settings.engine
    if marked:
        keys[MOCK_MARK] = lambda w, s: MOCK_MARK_VALUE
    return keys


def _name(method: str, what: str, value: Any) -> str:
    if not isinstance(value, str):
        raise RuntimeError(f"ALMemory.{method}: {what} must be a string, got {value!r}")
    return value


def _plain(value: Any) -> Any:
    """A str subclass (a vocabulary member) as a plain str: qi cannot carry one."""
    return str(value) if isinstance(value, str) and type(value) is not str else value


@qi.multiThreaded()
@naoqi_errors
class ALMemory:
    """Every public method is a NAOqi call, and none calls another (each one answers its
    errors as a reply, not as an exception); qi binds ``_`` methods too, so the helpers
    are ``qi.nobind``. ``session`` is the robot's own: NAOqi 1.x modules are found on it
    for ``subscribeToEvent``. :meth:`close` stops the events' thread."""

    def __init__(
        self, world: RealWorld, session: qi.Session | None = None, marked: bool = True
    ) -> None:
        self.world = world
        self.keys = memory_keys(marked)
        self._lock = threading.Lock()
        self._values: dict[str, Any] = {}
        self._events = set(OWN_EVENTS)
        self._hub = EventHub(session)
        self._watcher = WorldEvents(world, self._record)
        self._watcher.start()

    @qi.nobind
    def close(self) -> None:
        self._watcher.close()

    @qi.nobind
    def _record(self, event: str, value: Any) -> None:
        """Store an event's value (a measured key keeps its reading) and fire it."""
        if event not in self.keys:
            with self._lock:
                self._values[event] = value
        self._hub.fire(event, value)

    @qi.nobind
    def _writable(self, method: str, key: Any) -> str:
        key = _name(method, "key", key)
        if key in self.keys:
            raise RuntimeError(
                f"ALMemory.{method}: {key!r} is measured by the robot, it is read-only"
            )
        return key

    @qi.nobind
    def _read(self, keys: list[str]) -> list[Any]:
        snap = self.world.snapshot
        with self._lock:
            known = self.keys.keys() | self._values.keys() | self._events
            unknown = [k for k in keys if k not in known]
            if unknown:
                raise RuntimeError(f"ALMemory: data not found for key {unknown[0]!r}")
            return [
                _plain(self.keys[k](self.world, snap) if k in self.keys else self._values.get(k))
                for k in keys
            ]

    @qi.nobind
    def _names(self) -> list[str]:
        with self._lock:
            return sorted(self.keys.keys() | self._values.keys() | self._events)

    def getData(self, key: Any) -> Any:
        return self._read([_name("getData", "key", key)])[0]

    def getListData(self, keys: Any) -> list[Any]:
        if not isinstance(keys, list) or not all(isinstance(k, str) for k in keys):
            raise RuntimeError("ALMemory.getListData: keys must be a list of strings")
        return self._read(keys)

    def insertData(self, key: Any, value: Any) -> None:
        key = self._writable("insertData", key)
        with self._lock:
            self._values[key] = value

    def removeData(self, key: Any) -> None:
        """Remove an inserted key, or an event a script declared (not the robot's own)."""
        key = self._writable("removeData", key)
        if key in OWN_EVENTS:
            raise RuntimeError(f"ALMemory.removeData: {key!r} is the robot's own event")
        with self._lock:
            if key not in self._values and key not in self._events:
                raise RuntimeError(f"ALMemory: data not found for key {key!r}")
            self._values.pop(key, None)
            self._events.discard(key)

    def getDataListName(self) -> list[str]:
        return self._names()

    def getDataList(self, filter: Any) -> list[str]:
        part = _name("getDataList", "filter", filter)
        return [k for k in self._names() if part in k]

    def getEventList(self) -> list[str]:
        with self._lock:
            return sorted(self._events)

    def declareEvent(self, eventName: Any) -> None:
        event = _name("declareEvent", "eventName", eventName)
        with self._lock:
            self._events.add(event)

    def raiseEvent(self, name: Any, value: Any) -> None:
        event = self._writable("raiseEvent", name)
        with self._lock:
            self._events.add(event)
        self._record(event, value)

    def subscriber(self, eventName: Any) -> Subscriber:
        return self._hub.subscriber(_name("subscriber", "eventName", eventName))

    def subscribeToEvent(self, name: Any, callbackModule: Any, callbackMethod: Any) -> None:
        self._hub.subscribe(
            _name("subscribeToEvent", "name", name),
            _name("subscribeToEvent", "callbackModule", callbackModule),
            _name("subscribeToEvent", "callbackMethod", callbackMethod),
        )

    def unsubscribeToEvent(self, name: Any, callbackModule: Any) -> None:
        self._hub.unsubscribe(
            _name("unsubscribeToEvent", "name", name),
            _name("unsubscribeToEvent", "callbackModule", callbackModule),
        )
