"""The field beside the mock robot, as a NAOqi service of the mock's own
(:data:`models.robot.identity.FIELD_SERVICE`, which no NAO has): what the person beside a
real robot does and sees. ``placeBall`` puts the ball back on its spot before a play;
``ballPosition`` is where the ball is (m, the world's frame: x is forward), measured as
by a tape, not by any sensor of the robot's. On a NAO the operator does both by hand."""

from __future__ import annotations

import qi

from sims.mock_robot.replies import naoqi_errors
from sims.mock_robot.world import RealWorld


@qi.multiThreaded()
@naoqi_errors
class DualsimField:
    def __init__(self, world: RealWorld) -> None:
        self.world = world

    def placeBall(self) -> None:
        try:
            self.world.place_ball()
        except TimeoutError as exc:
            raise RuntimeError(f"DualsimField.placeBall: {exc}") from None

    def ballPosition(self) -> list[float]:
        return [float(v) for v in self.world.snapshot.ball]
