"""One execution of a ticketed motion: its plan, its recorded trajectory, its outcome.

The state loop records every sample taken while the motion plays: the time on the
execution's clock, what the slowed timeline commanded then (clamped, as sent) and what
the encoders measured. The summary and the outcome message are computed from that.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np

from models.motion.timeline import Timeline
from models.vocab import ExecutionState
from models.wire.robot_protocol import Outcome
from models.wire.tracking import Summary, Trajectory
from nao_bridge.safety import clamp

#: The outcome's trajectory is decimated to about this rate (Hz).
TRAJECTORY_HZ = 10.0


class _Wear(TypedDict):
    """The summary's per-joint wear lists (empty: not measured)."""

    peak_temperature: list[float]
    peak_current: list[float]
    joint_load: list[float]


def _listed(values: np.ndarray | None) -> list[float]:
    return [] if values is None else [float(x) for x in values]


@dataclass
class Execution:
    id: str
    robot: str
    candidate: str
    motion_hash: str
    target: str
    speed: float
    timeline: Timeline
    duration_s: float
    #: How long the robot is watched after the motion before it counts as transferred.
    settle_s: float = 0.0
    #: The nonce of the ticket it runs on (the ledger finds the operator by it).
    ticket: str = ""
    #: How far the ball went forward (m), where the robot's field measures it (the
    #: mock's); None: not measured.
    ball_m: float | None = None
    #: Monotonic time the motion starts (after any lead-in to StandInit); None before.
    t0: float | None = None
    state: str = ExecutionState.RUNNING
    reason: str = ""
    ended_at: float | None = None
    ended: threading.Event = field(default_factory=threading.Event)
    #: Set when the final outcome goes out: from then on the bridge is free again.
    reported: threading.Event = field(default_factory=threading.Event)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _t: list[float] = field(default_factory=list)
    _measured: list[np.ndarray] = field(default_factory=list)
    _tilt: list[float] = field(default_factory=list)
    _max_tilt: float = 0.0
    #: Per joint, over every sample while it runs: hottest motor, largest current, and
    #: the current's integral (A s).
    _peak_temperature: np.ndarray | None = None
    _peak_current: np.ndarray | None = None
    _load: np.ndarray | None = None
    _last_when: float | None = None

    def finish(self, state: str, reason: str = "") -> bool:
        """Settle the result once: the first cause wins. True if this call settled it."""
        with self._lock:
            if self.state != ExecutionState.RUNNING:
                return False
            self.state, self.reason = state, reason
            self.ended_at = time.monotonic()
        self.ended.set()
        return True

    @property
    def finished(self) -> bool:
        return self.state != ExecutionState.RUNNING

    def progress(self, now: float | None = None) -> float:
        if self.t0 is None:
            return 0.0
        now = time.monotonic() if now is None else now
        elapsed = min(now, self.ended_at or now) - self.t0
        return float(min(max(elapsed / self.duration_s, 0.0), 1.0))

    def record(
        self,
        when: float,
        measured: np.ndarray,
        tilt: float,
        temperature: np.ndarray,
        current: np.ndarray,
    ) -> None:
        """One state sample: its tilt, heat and current count from the first; its angles
        are kept while the motion plays (from t0 to its end)."""
        with self._lock:
            self._max_tilt = max(self._max_tilt, tilt)
            self._wear(when, temperature, current)
            if self.t0 is None or not 0.0 <= when - self.t0 <= self.duration_s:
                return
            self._t.append(when - self.t0)
            self._measured.append(np.array(measured, dtype=float))
            self._tilt.append(tilt)

    def _wear(self, when: float, temperature: np.ndarray, current: np.ndarray) -> None:
        if self._peak_temperature is None or self._peak_current is None or self._load is None:
            self._peak_temperature, self._peak_current = temperature.copy(), current.copy()
            self._load = np.zeros_like(current)
        else:
            self._peak_temperature = np.maximum(self._peak_temperature, temperature)
            self._peak_current = np.maximum(self._peak_current, current)
            self._load += current * max(0.0, when - (self._last_when or when))
        self._last_when = when

    def _wear_lists(self) -> _Wear:
        return _Wear(
            peak_temperature=_listed(self._peak_temperature),
            peak_current=_listed(self._peak_current),
            joint_load=_listed(self._load),
        )

    def summary(self, with_trajectory: bool) -> Summary:
        with self._lock:
            t = np.array(self._t)
            measured = np.array(self._measured).reshape(-1, 24)
            tilt = list(self._tilt)
            max_tilt = self._max_tilt
            wear = self._wear_lists()
        played = float(t[-1]) if len(t) else 0.0
        if not len(t):
            return Summary(max_tilt_deg=max_tilt, ball_m=self.ball_m, **wear)
        commanded = clamp(self.timeline.sample(t))
        error = measured - commanded
        trajectory = None
        if with_trajectory:
            step = max(1, round(len(t) / max(played * TRAJECTORY_HZ, 1.0)))
            pick = slice(None, None, step)
            trajectory = Trajectory(
                t=[float(x) for x in t[pick]],
                commanded=commanded[pick].tolist(),
                measured=measured[pick].tolist(),
                tilt=tilt[pick],
            )
        return Summary(
            duration_s=played,
            samples=len(t),
            rms_error=float(np.sqrt(np.mean(error**2))),
            max_error=float(np.max(np.abs(error))),
            joint_rms=[float(v) for v in np.sqrt(np.mean(error**2, axis=0))],
            max_tilt_deg=max_tilt,
            trajectory=trajectory,
            ball_m=self.ball_m,
            **wear,
        )

    def outcome(self, final: bool) -> Outcome:
        """The final outcome, or a progress report (``running``, whatever the state)."""
        return Outcome(
            execution=self.id,
            robot=self.robot,
            candidate=self.candidate,
            motion_hash=self.motion_hash,
            target=self.target,
            speed=self.speed,
            state=self.state if final else ExecutionState.RUNNING,
            progress=self.progress(),
            reason=self.reason if final else "",
            time=time.time(),
            summary=self.summary(with_trajectory=final),
            ticket=self.ticket,
        )
