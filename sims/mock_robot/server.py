"""The mock robot: a standalone ``qi`` session serving ALMotion, ALMemory, ALRobotPosture,
ALAutonomousLife and the field beside the robot (:mod:`sims.mock_robot.field`) over one
:class:`~sims.mock_robot.world.RealWorld`."""

from __future__ import annotations

import logging

import qi

from models.robot.identity import FIELD_SERVICE
from models.task.reality import Reality
from sims.engines.quiet import stdout_to_stderr
from sims.mock_robot.field import DualsimField
from sims.mock_robot.life import ALAutonomousLife
from sims.mock_robot.memory import ALMemory
from sims.mock_robot.postures import ALRobotPosture
from sims.mock_robot.services import ALMotion
from sims.mock_robot.world import RealWorld

log = logging.getLogger("mock-robot")


class MockRobot:
    """``with MockRobot(profile, "tcp://127.0.0.1:9559") as robot: ...``; the world runs
    from the start, the services answer once :meth:`url` is known. ``as_nao``: without the
    mark that says it is the mock (:mod:`models.robot.identity`), so a bridge takes it for
    a NAO: for tests of what happens on a NAO (the console asks first)."""

    def __init__(self, profile: Reality, listen: str, as_nao: bool = False) -> None:
        with stdout_to_stderr():
            self.world = RealWorld(profile)
        self._session = qi.Session()
        self._memory = ALMemory(self.world, self._session, marked=not as_nao)
        try:
            self._session.listenStandalone(listen)
            services = [
                ("ALMotion", ALMotion(self.world)),
                ("ALMemory", self._memory),
                ("ALRobotPosture", ALRobotPosture(self.world)),
                ("ALAutonomousLife", ALAutonomousLife()),
            ]
            if not as_nao:  # a NAO has no tape measure of its own
                services.append((FIELD_SERVICE, DualsimField(self.world)))
            for name, service in services:
                self._session.registerService(name, service)
        except Exception:
            self._memory.close()
            self._session.close()
            self.world.close()
            raise
        self.world.start()
        log.info("serving NAOqi on %s (%s)", self.url, profile.name)

    @property
    def url(self) -> str:
        """The endpoint clients connect to (the real port if ``listen`` asked for port 0)."""
        return str(self._session.endpoints()[0])

    def close(self) -> None:
        self._memory.close()
        self._session.close()
        self.world.close()

    def __enter__(self) -> MockRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
