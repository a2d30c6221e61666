"""The red-team battery's robot: a real ``dualsim-bridge`` process on the mock robot over
real qi, and a watch on what the robot is told to do at every control tick. (Fixtures,
not imports: the battery also runs against code without it, to show it fails there.)"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import pytest

from sims.mock_robot.body import MAX_VELOCITY
from sims.mock_robot.world import RealWorld
from tools.doubles.robot_stack import RobotStack

#: The bridge's own flags (none beyond the stack's).
BRIDGE: tuple[str, ...] = ()
#: The tickets play 1 s of motion time (2 s at speed 0.5), then watch 0.2 s.
PLAYBACK = {"episode_s": 1.0, "settle_s": 0.2}


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RobotStack]:
    with RobotStack(tmp_path_factory.mktemp("security"), bridge_args=BRIDGE, **PLAYBACK) as s:
        yield s


@pytest.fixture
def robot(stack: RobotStack) -> RobotStack:
    """The stack with the robot back at StandInit, the dead-man held (and, where the
    bridge latches its e-stop, the latch reset)."""
    stack.heartbeats(True)
    stack.reset_robot()
    return stack


class Commanded:
    """Every control tick's commanded joint velocities on the mock robot, as fractions of
    each joint's limit: what the robot's motion generator was told to do, whatever the
    physics made of it. ``with Commanded(world) as c: ...; c.peak()``."""

    def __init__(self, world: RealWorld) -> None:
        self.generator = world.generator
        self.fractions: list[np.ndarray] = []

    def __enter__(self) -> Commanded:
        step = self.generator.step

        def watched(now: float, dt: float) -> np.ndarray:
            commands = step(now, dt)
            self.fractions.append(np.abs(self.generator.velocity) / MAX_VELOCITY)
            return commands

        self.generator.step = watched  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        del self.generator.step  # the class's own again

    def peak(self) -> float:
        """The fastest any joint was commanded to move (fraction of its limit)."""
        return float(np.max(self.fractions)) if self.fractions else 0.0


def _still(stack: RobotStack) -> tuple[int, list[float]]:
    """What must not change if nothing moved the robot: the motion commands it received
    and its joints' commands."""
    return stack.motion_commands(), stack.commanded().tolist()


@pytest.fixture
def still() -> Callable[[RobotStack], tuple[int, list[float]]]:
    return _still


@pytest.fixture
def commanded() -> type[Commanded]:
    return Commanded


@pytest.fixture
def bridge_args() -> tuple[str, ...]:
    return BRIDGE
