"""How long the mock robot took to stand still after a stop, from its own physics."""

from __future__ import annotations

from dataclasses import dataclass

from sims.mock_robot.world import RealWorld

#: Standstill: every joint slower than this (rad/s), about one count of a NAO joint
#: encoder (12 bits a turn) per 10 ms cycle, so the robot itself could not tell.
STANDSTILL = 0.2


@dataclass(frozen=True)
class StopTiming:
    """A stop as the mock robot's ground truth saw it, from the stop message (ms)."""

    #: The robot's killAll arrived.
    kill_ms: float
    #: Every joint slower than STANDSTILL.
    standstill_ms: float
    #: The fastest joint when the stop was sent (rad/s).
    speed_before: float


def stop_timing(world: RealWorld, sent: float, window: float = 1.0) -> StopTiming:
    """How long the robot took to stop after a stop message sent at ``sent`` (monotonic);
    reads the world's ground truth, so call it once ``window`` s have passed."""
    times, speeds = world.joint_speed_history()
    fastest = speeds.max(axis=1)
    before = fastest[times <= sent]
    after = (times > sent) & (times <= sent + window) & (fastest < STANDSTILL)
    kills = [t for t in list(world.generator.kills) if t >= sent]
    if not after.any() or not kills:
        raise TimeoutError(f"the robot did not stop within {window:g} s")
    return StopTiming(
        kill_ms=(kills[0] - sent) * 1000,
        standstill_ms=(float(times[after][0]) - sent) * 1000,
        speed_before=float(before[-1]) if len(before) else 0.0,
    )
