"""The mock robot's body: a physics engine on a reality profile, stepped in wall-clock time.

Every 10 ms (the NAO's DCM cycle) the control thread takes the motion generator's
commands and passes them through the servo model the evaluators use
(:mod:`sims.task.actuation`: the profile's latency, the NAO's joint speed limits, the gear
play), scales the servo's pull by each joint's stiffness (stiffness 0: the servo only
follows the measured angle, so the joint is limp but damped), advances the engine one
control period and reads the sensors, with the profile's noise: the joints and the
torso's angles here, the inertial unit, the feet and the motors in
:mod:`sims.mock_robot.sensors`. It then applies the fall rule of the evaluators
(:func:`sims.task.kick.fall_cause`); with the fall manager on, as on a NAO, a fall ends
every motion task.

Only the control thread touches the engine; NAOqi calls read the latest
:class:`Snapshot` and queue requests (a reset) for it. If the thread falls behind by
more than :data:`MAX_LAG_S` it skips ahead rather than replaying lost time, and counts
an overrun: real time wins, as on a robot.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from models.robot.joints import MAX_VELOCITY, N_JOINTS, STAND_INIT, body_posture
from models.task.reality import Reality
from sims.mock_robot import body
from sims.mock_robot.motion import MotionGenerator
from sims.mock_robot.sensors import Readings, Sensors
from sims.task.actuation import backlash, rate_limit
from sims.task.evaluator import make_engine
from sims.task.kick import fall_cause

log = logging.getLogger("mock-robot")
MAX_LAG_S = 0.1
#: What the control thread may be asked to do at its next tick (as its errors say it).
RESET, PLACE_BALL = "reset the world", "place the ball"
#: Ground-truth joint speeds kept for measurements (ticks): the last 30 s.
TRUTH_TICKS = 3000


@dataclass(frozen=True)
class Snapshot:
    """The robot as its sensors saw it at the end of one control tick; joint arrays are
    NAOqi's 26-joint Body (:mod:`sims.mock_robot.body`)."""

    time: float
    sensors: np.ndarray
    commands: np.ndarray
    stiffness: np.ndarray
    #: Torso roll, pitch, yaw (rad) as NAO's AngleX, AngleY, AngleZ, with noise.
    imu: np.ndarray
    fallen: bool
    fall_cause: str
    #: Gyros, accelerometers, foot pressures, motor temperatures and currents.
    readings: Readings = field(default_factory=Readings.at_rest)
    #: Where the ball is (m, world frame): the truth a tape measure would find, not a
    #: sensor of the robot's.
    ball: np.ndarray = field(default_factory=lambda: np.zeros(3))


def euler_xyz(rotation: np.ndarray) -> np.ndarray:
    """Roll (about x), pitch (about y), yaw of a rotation matrix (Z-Y-X convention)."""
    r = rotation
    roll = math.atan2(r[2, 1], r[2, 2])
    pitch = math.atan2(-r[2, 0], math.hypot(r[2, 1], r[2, 2]))
    yaw = math.atan2(r[1, 0], r[0, 0])
    return np.array([roll, pitch, yaw])


class RealWorld:
    def __init__(self, profile: Reality) -> None:
        self.profile = profile
        self.settings = profile.settings
        self.dt = self.settings.control_dt
        self.engine = make_engine(self.settings.engine, self.settings)
        self.generator = MotionGenerator(body_posture("StandInit"))
        self.fall_manager = True
        self.ticks = 0
        self.overruns = 0
        self._rng = np.random.default_rng(profile.scenario.seed)
        self._sensors = Sensors(profile, self.dt, self._rng)
        self._lock = threading.Lock()
        self._stiffness = np.ones(body.N_BODY)
        #: What the control thread is asked to do at its next tick, each with its event.
        self._asked: dict[str, threading.Event] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._truth: collections.deque[tuple[float, np.ndarray]] = collections.deque(
            maxlen=TRUTH_TICKS
        )
        self._restart()
        self.snapshot = self._read(time.monotonic())

    def _restart(self) -> None:
        """Back to StandInit, awake, on the profile's scenario (control thread or init)."""
        self.engine.reset(self.profile.scenario)
        self.generator.reset(body_posture("StandInit"))
        with self._lock:
            self._stiffness[:] = 1.0
        latency_ticks = round(self.profile.scenario.latency / self.dt)
        self._delay: collections.deque[np.ndarray] = collections.deque(
            [STAND_INIT.copy()] * latency_ticks
        )
        self._reference = STAND_INIT.copy()
        self._held = STAND_INIT.copy()
        self._q = self.engine.joint_angles()
        self._hands = body_posture("StandInit")[body.HANDS]
        self._hands_moving = np.zeros(len(body.HANDS), dtype=bool)
        self._sensors.restart()
        self._fallen, self._cause = False, ""

    # --- requests from NAOqi calls ---------------------------------------------------

    def set_stiffness(self, joints: list[int], values: np.ndarray) -> None:
        with self._lock:
            self._stiffness[joints] = np.clip(values, 0.0, 1.0)

    def stiffness(self) -> np.ndarray:
        with self._lock:
            return self._stiffness.copy()

    def reset(self, timeout: float = 5.0) -> None:
        """Stand the robot up at StandInit (done by the control thread at its next tick)."""
        self._at_next_tick(RESET, timeout)

    def place_ball(self, timeout: float = 5.0) -> None:
        """Put the ball back on its spot, at rest, and leave the robot as it is (done by
        the control thread at its next tick): the person beside the robot between plays."""
        self._at_next_tick(PLACE_BALL, timeout)

    def _at_next_tick(self, what: str, timeout: float) -> None:
        done = threading.Event()
        with self._lock:
            self._asked[what] = done
        if self._thread is None:
            self._tick(time.monotonic())
        elif not done.wait(timeout):
            raise TimeoutError(f"the control loop did not {what}")

    def fastest_joint(self) -> float:
        """The fastest true joint speed (rad/s) at the latest tick."""
        with self._lock:
            return float(self._truth[-1][1].max()) if self._truth else 0.0

    def joint_speed_history(self) -> tuple[np.ndarray, np.ndarray]:
        """Tick times (n,) and every joint's true speed (n, 24) in rad/s: ground truth,
        without the sensor noise."""
        with self._lock:
            truth = list(self._truth)
        times = np.array([t for t, _ in truth])
        return times, np.array([v for _, v in truth]).reshape(-1, N_JOINTS)

    # --- the control loop --------------------------------------------------------------

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="mock-physics", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)
        self.generator.kill_all()
        self.engine.close()

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now < next_t:
                self._stop.wait(next_t - now)
                continue
            try:
                self._tick(next_t)
            except Exception:
                log.exception("control tick failed; resetting the world")
                self._restart()
            next_t += self.dt
            if time.monotonic() - next_t > MAX_LAG_S:
                self.overruns += 1
                next_t = time.monotonic()

    def _tick(self, now: float) -> None:
        with self._lock:
            asked, self._asked = self._asked, {}
            stiffness = self._stiffness.copy()
        if RESET in asked:
            self._restart()
        if PLACE_BALL in asked:
            self.engine.place_ball(self.profile.scenario)
        try:
            self._advance(now, stiffness)
        finally:
            for event in asked.values():
                event.set()

    def _advance(self, now: float, stiffness: np.ndarray) -> None:
        """One control period: commands through delay, rate limit and backlash to the
        engine; then the published snapshot (a reset is done only once it shows)."""
        commands = self.generator.step(now, self.dt)
        self._move_hands(commands[body.HANDS], stiffness[body.HANDS])
        wanted, stiffness = commands[body.SIMULATED], stiffness[body.SIMULATED]
        self._delay.append(wanted)
        delayed = self._delay.popleft()
        self._reference = rate_limit(delayed[None], self._reference, MAX_VELOCITY * self.dt)[0]
        play = self.settings.servo.backlash
        servo = (
            backlash(self._reference[None], self._held, play)[0] if play > 0 else self._reference
        )
        self._held = servo
        q_before = self._q
        self.engine.control(q_before + stiffness * (servo - q_before))
        self._q = self.engine.joint_angles()
        speed = np.abs(self._q - q_before) / self.dt
        if not self._fallen:
            cause, _ = fall_cause(self.engine, self.settings.fall_tilt_deg)
            if cause:
                self._fallen, self._cause = True, cause
                log.warning("the robot fell (%s)", cause)
                if self.fall_manager:
                    self.generator.kill_all()
        snapshot = self._read(now)
        with self._lock:
            self._truth.append((now, speed))
            self.snapshot = snapshot
        self.ticks += 1

    def _move_hands(self, commands: np.ndarray, stiffness: np.ndarray) -> None:
        """A stiff hand heads for its command at the hand's top speed; a limp one stays."""
        step = commands - self._hands
        reach = body.MAX_VELOCITY[body.HANDS] * self.dt
        step = np.where(stiffness > 0, np.clip(step, -reach, reach), 0.0)
        self._hands = self._hands + step
        self._hands_moving = step != 0.0

    def _read(self, now: float) -> Snapshot:
        noise = self.profile.joint_noise
        rotation = self.engine.torso_rotation()
        imu = euler_xyz(rotation)
        sensors = np.empty(body.N_BODY)
        sensors[body.SIMULATED] = self._q + self._rng.normal(0.0, noise, N_JOINTS)
        sensors[body.HANDS] = self._hands
        return Snapshot(
            time=now,
            sensors=sensors,
            commands=self.generator.commands(),
            stiffness=self.stiffness(),
            imu=imu + self._rng.normal(0.0, self.profile.imu_noise, 3),
            fallen=self._fallen,
            fall_cause=self._cause,
            readings=self._sensors.measure(self.engine, rotation, self._hands_moving),
            ball=self.engine.ball_position(),
        )
