"""The kick task, written once against the engine read-outs and shared by every engine.

Fall rule (checked after every control period, 10 ms): the robot has fallen
when its torso's z axis is tilted more than ``fall_tilt_deg`` (45) from the
vertical, or when any robot part other than the two feet touches the ground.
The episode ends at the fall; the upright time is the (wall) time of the last check
the robot passed, and the fitness counts it in motion time (:mod:`models.motion.speed`).
The ball's travel is measured from its start to that moment.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import chain

import numpy as np

from models.motion.keyframes import Motion
from models.motion.speed import Playback
from models.robot.body import FOOT_LINKS
from models.task.episode import Episode
from models.task.fitness import kick_fitness
from models.task.path import Sample, sample, sample_ticks, support_margin
from models.task.scenario import Scenario
from sims.engines.base import Engine
from sims.task.actuation import reference_blocks


def tilt_deg(up_z: float) -> float:
    """Angle between the torso's z axis and the world's vertical, from its z component."""
    return math.degrees(math.acos(max(-1.0, min(1.0, up_z))))


def fall_cause(engine: Engine, limit_deg: float) -> tuple[str, float]:
    """Why the robot has fallen ("" if it has not), and its torso tilt (deg)."""
    tilt = tilt_deg(engine.torso_up_z())
    if tilt > limit_deg:
        return "tilt", tilt
    other = engine.off_feet_contact()
    return (f"contact:{other}" if other else ""), tilt


@dataclass
class Trace:
    """What the robot did, control tick by control tick, while it stood (for comparing
    engines): wall time, torso tilt (deg), whole-body centre of mass (m), which feet touch
    the ground (left, right) and the ball's position (m)."""

    t: list[float] = field(default_factory=list)
    tilt: list[float] = field(default_factory=list)
    com: list[np.ndarray] = field(default_factory=list)
    feet: list[tuple[bool, bool]] = field(default_factory=list)
    ball: list[np.ndarray] = field(default_factory=list)

    def add(self, t: float, tilt: float, engine: Engine) -> None:
        touching = engine.ground_contacts()
        self.t.append(t)
        self.tilt.append(tilt)
        self.com.append(engine.com_position())
        self.feet.append((FOOT_LINKS[0] in touching, FOOT_LINKS[1] in touching))
        self.ball.append(engine.ball_position())


def _watch(
    engine: Engine,
    t: float,
    up_z: float,
    ball0: np.ndarray,
    playback: Playback,
    trace: Trace | None,
    on_tick: Callable[[float, float], None] | None,
) -> None:
    if trace is not None:
        trace.add(t, tilt_deg(up_z), engine)
    if on_tick is not None:
        dx = float(engine.ball_position()[0] - ball0[0])
        on_tick(t, kick_fitness(playback.credited_time(t), dx))


def run_episode(
    engine: Engine,
    motion: Motion,
    scenario: Scenario,
    playback: Playback | None = None,
    on_tick: Callable[[float, float], None] | None = None,
    trace: Trace | None = None,
) -> Episode:
    """One trial: reset, play the motion (all of it, at the playback's speed, then the
    settle; the settings' T at full speed by default) until its end or a fall, score it.
    ``on_tick(time, fitness so far)`` is called after each control period the robot
    stood (for pictures); ``trace`` records it."""
    settings = engine.settings
    playback = playback or Playback(settings.episode_s)
    blocks = reference_blocks(motion, settings, scenario, playback)
    dt = settings.control_dt
    t0 = time.perf_counter()
    engine.reset(scenario)
    ball0 = engine.ball_position()
    # The fall rule every tick, lean: the tilt limit as a bound on the torso's up z.
    control, up_z, off_feet = engine.control, engine.torso_up_z, engine.off_feet_contact
    cos_limit = math.cos(math.radians(settings.fall_tilt_deg))
    watch = trace is not None or on_tick is not None
    lowest, ticks, cause = 1.0, 0, ""
    path: list[Sample] = []
    at = sample_ticks(round(playback.wall_s / dt))
    due = at.pop(0) if at else -1
    for row in chain.from_iterable(blocks):
        control(row)
        z = up_z()
        if z < cos_limit:
            cause = "tilt"
            break
        other = off_feet()
        if other:
            cause = f"contact:{other}"
            break
        if z < lowest:
            lowest = z
        ticks += 1
        if ticks == due:
            path.append(_sampled(engine, z))
            due = at.pop(0) if at else -1
        if watch:
            _watch(engine, ticks * dt, z, ball0, playback, trace, on_tick)
    upright = ticks * dt
    max_tilt = tilt_deg(lowest)
    ball_end = engine.ball_position()
    dx, dy = (ball_end - ball0)[:2]
    covered = playback.credited_time(upright)
    return Episode(
        engine=engine.name,
        fitness=kick_fitness(covered, float(dx)),
        upright_time=round(upright, 6),
        fell=bool(cause),
        fall_cause=cause,
        ball_dx=float(dx),
        ball_dy=float(dy),
        max_tilt=max_tilt,
        steps=engine.steps,
        wall_s=time.perf_counter() - t0,
        speed=playback.speed,
        motion_time=round(covered, 6),
        path=tuple(path),
    )


def _sampled(engine: Engine, up_z: float) -> Sample:
    com = engine.com_position()
    return sample(tilt_deg(up_z), com, support_margin(com, engine.support_points()))
