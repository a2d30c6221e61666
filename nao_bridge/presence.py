"""One bridge per robot name: a second bridge for a robot that already has one refuses
to start, so two never answer the same ``execute`` or stream to the same NAO.

The bridge's liveliness token (``dualsim/robot/<name>``) says a bridge serves the robot.
Before declaring its own, a starting bridge listens for it for a moment (Zenoh finds the
other peers a few milliseconds after the session opens). Two bridges started within
that moment of each other are not caught.
"""

from __future__ import annotations

import threading

import zenoh

from models.errors import InputError
from models.wire.keys import ROBOT_TOKEN

#: How long a starting bridge listens for another one's token (s).
LISTEN_S = 0.5


class RobotTaken(InputError):
    """Another bridge already serves this robot name."""


def refuse_if_served(session: zenoh.Session, robot: str, listen_s: float = LISTEN_S) -> None:
    key = ROBOT_TOKEN.build(robot=robot)
    seen = threading.Event()

    def on_token(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            seen.set()

    sub = session.liveliness().declare_subscriber(key, on_token, history=True)
    try:
        seen.wait(listen_s)
    finally:
        sub.undeclare()
    if seen.is_set():
        raise RobotTaken(
            f"another bridge already serves robot {robot!r} (its liveliness token {key} "
            "is up): stop that one first, or give this one another --robot"
        )
