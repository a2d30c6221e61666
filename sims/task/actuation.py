"""The actuator model shared by every engine: what reference each joint servo tracks.

The timeline is open-loop, so the reference is computed ahead, a block of ticks at a
time (an episode that ends in a fall never pays for the rest): sampled at the control
rate, delayed by the scenario's latency (holding the start pose), coupled
(RHipYawPitch = LHipYawPitch), rate-limited to the NAO's joint velocities, and passed
through the gear play if the settings have any. Each engine's servo then tracks it.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from models.motion.keyframes import Motion
from models.motion.speed import Playback
from models.motion.timeline import Timeline
from models.robot.joints import MAX_VELOCITY, couple
from models.task.scenario import Scenario
from models.task.settings import SimSettings

#: Ticks of reference computed at a time.
BLOCK = 64


def reference_blocks(
    motion: Motion, settings: SimSettings, scenario: Scenario, playback: Playback | None = None
) -> Iterator[np.ndarray]:
    """Servo targets in blocks of ticks (each (n, 24)); row i of them all is sent at the
    start of control tick i. The whole motion plays at the playback's speed, then its last
    pose is held through the settle."""
    playback = playback or Playback(settings.episode_s)
    dt = settings.control_dt
    ticks = round(playback.wall_s / dt)
    timeline = Timeline(motion, speed=playback.speed)
    max_step = MAX_VELOCITY * dt
    play = scenario.servo(settings.servo).backlash
    previous = held = timeline.start
    for first in range(0, ticks, BLOCK):
        times = np.arange(first + 1, min(first + BLOCK, ticks) + 1) * dt - scenario.latency
        wanted = timeline.sample(np.clip(times, 0.0, playback.motion_wall_s))
        wanted[times < 0] = timeline.start
        block = rate_limit(couple(wanted), previous, max_step)
        previous = block[-1]
        if play > 0:
            block = backlash(block, held, play)
            held = block[-1]
        yield block


def reference(
    motion: Motion, settings: SimSettings, scenario: Scenario, playback: Playback | None = None
) -> np.ndarray:
    """The whole reference of an episode at once, (ticks, 24)."""
    return np.concatenate(list(reference_blocks(motion, settings, scenario, playback)))


def rate_limit(targets: np.ndarray, start: np.ndarray, max_step: np.ndarray) -> np.ndarray:
    """Each row moves at most ``max_step`` from the previous one (the first from ``start``).

    Only the joints whose wanted path ever jumps further than their limit need the
    sequential pass; the others are returned as they are.
    """
    out = np.array(targets, dtype=float, copy=True)
    first = np.abs(out[0] - start) > max_step
    later = (np.abs(np.diff(out, axis=0)) > max_step).any(axis=0)
    for c in np.flatnonzero(first | later):
        limit, prev = float(max_step[c]), float(start[c])
        column = out[:, c].tolist()
        for i, wanted in enumerate(column):
            if wanted - prev > limit:
                prev += limit
            elif prev - wanted > limit:
                prev -= limit
            else:
                prev = wanted
            column[i] = prev
        out[:, c] = column
    return out


def backlash(commands: np.ndarray, start: np.ndarray, play: float) -> np.ndarray:
    """Gear play: the output stays put until the command moves ``play / 2`` past it, then
    trails it by that much (a dead band that remembers the direction of travel)."""
    half = play / 2
    out = np.empty_like(commands)
    held = np.array(start, dtype=float)
    for i, row in enumerate(commands):
        held = np.clip(held, row - half, row + half)
        out[i] = held
    return out
