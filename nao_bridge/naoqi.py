"""The bridge's one link to NAOqi, through ``qi``: the same code for the mock and a NAO.

A background thread connects, and reconnects whenever the link drops (qi's
``disconnected`` signal, or a call that finds the socket gone), so a robot that
reboots or a mock that is restarted is picked up again by itself. NAOqi 2.8+ robots
want an authenticated connection (``tcps://<robot>:9503``, a user and a token); give
:class:`Credentials` and the session presents them.

Given the target it was started for, the link asks every robot it connects to what it
is (:mod:`models.robot.identity`) and uses none that disagrees: it stops and says why
(:attr:`NaoqiLink.refused`), so a NAO is never driven as the mock.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import qi

from models.errors import InputError
from models.robot.identity import FIELD_SERVICE, MOCK_MARK, WrongRobot, check_target, kind_of

log = logging.getLogger("bridge")
T = TypeVar("T")


class LinkDown(RuntimeError):
    """NAOqi cannot be reached now; nothing was sent."""


class NaoqiError(RuntimeError):
    """NAOqi answered a call with an error (the link is fine)."""


@dataclass(frozen=True)
class Credentials:
    user: str
    token: str

    @classmethod
    def from_file(cls, user: str, path: str | Path) -> Credentials:
        """The token is read from a file, so it never shows on a command line."""
        try:
            token = Path(path).read_text().strip()
        except OSError as exc:
            raise InputError(f"{path}: cannot read the NAOqi token ({exc.strerror})") from None
        if not token:
            raise InputError(f"{path}: the NAOqi token file is empty")
        return cls(user, token)


class _Authenticator:
    """What libqi asks of a client authenticator: the user and token to present."""

    def __init__(self, credentials: Credentials) -> None:
        self._credentials = credentials

    def initialAuthData(self) -> dict[str, str]:
        return {"user": self._credentials.user, "token": self._credentials.token}


class _AuthenticatorFactory:
    def __init__(self, credentials: Credentials) -> None:
        self._credentials = credentials

    def newAuthenticator(self) -> _Authenticator:
        return _Authenticator(self._credentials)


@dataclass(frozen=True)
class Services:
    motion: Any
    memory: Any
    posture: Any
    #: Counts connections, so readers can redo per-connection set-up.
    generation: int
    #: The mock's field beside the robot (it puts the ball back and measures it); None
    #: on a NAO, whose operator does both by hand.
    field: Any = None


class NaoqiLink:
    def __init__(
        self,
        url: str,
        credentials: Credentials | None = None,
        retry_s: float = 0.5,
        target: str | None = None,
    ) -> None:
        """``target``: what the robot must answer it is ("mock" or "nao"); None: not asked."""
        self.url = url
        self.credentials = credentials
        self.retry_s = retry_s
        self.target = target
        #: Set, with the reason in ``refused_why``, once a robot that is not ``target``
        #: answered: the link has stopped for good.
        self.refused = threading.Event()
        self.refused_why = ""
        self._lock = threading.Lock()
        self._session: Any = None
        self._services: Services | None = None
        self._generation = 0
        self._lost = threading.Event()
        self._closed = threading.Event()
        self.connected_event = threading.Event()
        self._thread = threading.Thread(target=self._run, name="naoqi-link", daemon=True)

    def start(self) -> None:
        self._thread.start()

    @property
    def connected(self) -> bool:
        return self.connected_event.is_set()

    def alive(self) -> bool:
        """Whether the connection is up right now (asks the session, not the last event)."""
        with self._lock:
            session = self._session if self._services is not None else None
        return _is_connected(session)

    def call(self, what: Callable[[Services], T]) -> T:
        """Run ``what`` on the services; LinkDown if there are none or the link broke
        meanwhile, NaoqiError if NAOqi refused the call."""
        with self._lock:
            services, session = self._services, self._session
        if services is None:
            raise LinkDown(f"the NAOqi link to {self.url} is down (reconnecting)")
        try:
            return what(services)
        except RuntimeError as exc:
            if not _is_connected(session):
                self.mark_lost(services.generation)
                raise LinkDown(f"lost the NAOqi link to {self.url}") from None
            raise NaoqiError(str(exc).split("\n", 1)[0]) from None

    def check(self, call: Any) -> None:
        """Raise for an asynchronous call that ended in an error, as :meth:`call` does:
        LinkDown if the link is gone, else NaoqiError with NAOqi's message."""
        if call.hasError():
            if not self.alive():
                raise LinkDown(f"lost the NAOqi link to {self.url}")
            raise NaoqiError(str(call.error()).split("\n", 1)[0])

    def mark_lost(self, generation: int) -> None:
        """The connection of this generation is gone; the link thread reconnects."""
        with self._lock:
            if self._services is None or self._services.generation != generation:
                return
            self._services = None
        self.connected_event.clear()
        self._lost.set()

    def close(self) -> None:
        self._closed.set()
        self._lost.set()
        if self._thread.is_alive():
            self._thread.join(5)
        self._drop()

    def _run(self) -> None:
        reported = False
        while not self._closed.is_set():
            try:
                self._connect()
            except WrongRobot as exc:
                self.refused_why = str(exc)
                log.error("%s", exc)
                self.refused.set()
                return
            except RuntimeError as exc:
                if not reported:
                    log.warning("cannot reach NAOqi at %s (%s); retrying", self.url, exc)
                    reported = True
                self._closed.wait(self.retry_s)
                continue
            reported = False
            log.info("connected to NAOqi at %s", self.url)
            self._lost.wait()
            self._drop()
            if not self._closed.is_set():
                log.warning("lost the NAOqi link to %s; reconnecting", self.url)

    def _connect(self) -> None:
        session = qi.Session()
        try:
            if self.credentials is not None:
                session.setClientAuthenticatorFactory(_AuthenticatorFactory(self.credentials))
            session.connect(self.url)
            motion = session.service("ALMotion")
            memory = session.service("ALMemory")
            posture = session.service("ALRobotPosture")
            if self.target is not None:
                check_target(_kind(memory, motion), self.target, self.url)
            field = _field(session)
        except (RuntimeError, WrongRobot):
            session.close()
            raise
        with self._lock:
            self._generation += 1
            generation = self._generation
            self._session = session
            self._services = Services(motion, memory, posture, generation, field)
            self._lost.clear()
        session.disconnected.connect(lambda *_: self.mark_lost(generation))
        if not session.isConnected():  # it dropped before the signal was connected
            self.mark_lost(generation)
            return
        self.connected_event.set()

    def _drop(self) -> None:
        with self._lock:
            session, self._session, self._services = self._session, None, None
        self.connected_event.clear()
        if session is not None:
            session.close()


def _kind(memory: Any, motion: Any) -> str:
    """What the robot says it is (RuntimeError if the link fails while asking)."""
    marked = MOCK_MARK in memory.getDataList(MOCK_MARK)
    return kind_of(memory.getData(MOCK_MARK) if marked else None, motion.getRobotConfig())


def _field(session: Any) -> Any:
    """The mock's field service, or None where the robot has none (a NAO)."""
    if FIELD_SERVICE not in {s["name"] for s in session.services()}:
        return None
    return session.service(FIELD_SERVICE)


def _is_connected(session: Any) -> bool:
    try:
        return bool(session is not None and session.isConnected())
    except RuntimeError:
        return False
