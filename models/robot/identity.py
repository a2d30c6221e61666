"""What robot answers on a NAOqi URL: the mock robot or a real NAO, asked, not declared.

A bridge's ``--target`` decides which tickets it takes and whether the console asks
before a NAO moves, so the bridge checks it against the robot itself. The mock robot
says what it is under an ALMemory key of its own (:data:`MOCK_MARK`), which no NAO has;
a NAO is known by ALMotion.getRobotConfig's model type ("naoH25", "naoH21", ...). A
robot that is neither is refused by every target.
"""

from __future__ import annotations

from typing import Any

from models.errors import InputError
from models.vocab import Target

#: The ALMemory key the mock robot answers "mock" on.
MOCK_MARK = "Dualsim/Robot"
MOCK_MARK_VALUE: str = Target.MOCK.value  # a plain str: NAOqi carries it
#: The mock's own NAOqi service for the field beside the robot (no NAO has it): the ball
#: put back on its spot before a play, and where the ball is, measured as by a tape.
FIELD_SERVICE = "DualsimField"


class WrongRobot(InputError):
    """The robot on the NAOqi URL is not what the bridge was told it drives."""


def kind_of(mark: Any, robot_config: Any) -> Target:
    """ "mock" or "nao" from the robot's mark (None: it has none) and its
    getRobotConfig answer (``[keys, values]``); WrongRobot if it is neither."""
    if mark == MOCK_MARK_VALUE:
        return Target.MOCK
    model = ""
    try:
        keys, values = robot_config
        model = str(dict(zip(keys, values, strict=True)).get("Model Type", ""))
    except (TypeError, ValueError):
        pass
    if model.lower().startswith("nao"):
        return Target.NAO
    raise WrongRobot(f"the robot is neither the mock robot nor a NAO (model type {model!r})")


def check_target(kind: str, target: str, url: str) -> None:
    if kind != target:
        raise WrongRobot(
            f"the robot at {url} answers as a {kind} robot, not as the {target!r} "
            f"this bridge was started for: start it with --target {kind}"
        )
