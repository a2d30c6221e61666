"""The kick task, written once against the engine read-outs and shared by every engine.

Fall rule (checked after every control period, 10 ms): the robot has fallen
when its torso's z axis is tilted more than ``fall_tilt_deg`` (45) from the
vertical, or when any robot part other than the two feet touches the ground.
The episode ends at the fall; the upright time is the time of the last check
the robot passed. The ball's travel is measured from its start to that moment.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from models.motion.keyframes import Motion
from models.robot.body import FOOT_LINKS
from models.task.episode import Episode
from models.task.fitness import kick_fitness
from models.task.scenario import Scenario
from sims.engines.base import Engine
from sims.task.actuation import reference

_FEET = frozenset(FOOT_LINKS)


def tilt_deg(up_z: float) -> float:
    """Angle between the torso's z axis and the world's vertical, from its z component."""
    return math.degrees(math.acos(max(-1.0, min(1.0, up_z))))


def fall_cause(engine: Engine, limit_deg: float) -> tuple[str, float]:
    tilt = tilt_deg(engine.torso_up_z())
    if tilt > limit_deg:
        return "tilt", tilt
    others = engine.ground_contacts() - _FEET
    if others:
        return f"contact:{min(others)}", tilt
    return "", tilt


def run_episode(
    engine: Engine,
    motion: Motion,
    scenario: Scenario,
    speed: float = 1.0,
    on_tick: Callable[[float, float], None] | None = None,
) -> Episode:
    """One trial: reset, play the motion until T or a fall, score it. ``on_tick(time,
    fitness so far)`` is called after each control period the robot stood (for pictures)."""
    settings = engine.settings
    targets = reference(motion, settings, scenario, speed)
    t0 = time.perf_counter()
    engine.reset(scenario)
    ball0 = engine.ball_position()
    upright, cause, max_tilt = 0.0, "", 0.0
    ball_end = ball0
    for i in range(settings.control_ticks):
        engine.control(targets[i])
        cause, tilt = fall_cause(engine, settings.fall_tilt_deg)
        if cause:
            break
        max_tilt = max(max_tilt, tilt)
        upright = (i + 1) * settings.control_dt
        if on_tick is not None:
            on_tick(upright, kick_fitness(upright, float(engine.ball_position()[0] - ball0[0])))
    ball_end = engine.ball_position()
    dx, dy = (ball_end - ball0)[:2]
    return Episode(
        engine=engine.name,
        fitness=kick_fitness(upright, float(dx)),
        upright_time=round(upright, 6),
        fell=bool(cause),
        fall_cause=cause,
        ball_dx=float(dx),
        ball_dy=float(dy),
        max_tilt=max_tilt,
        steps=engine.steps,
        wall_s=time.perf_counter() - t0,
    )
