"""Execution tickets: the evolver's signed permission to run one motion once.

A ticket is an HMAC-SHA256, under a key only the evolver and the bridge hold,
over the JSON array ``["dualsim.ticket/2", motion hash, candidate, target, robot, speed,
expiry, nonce]``; the robot is the one whose speed ramp allowed the speed ("" only for a
ramp's first step, or without a ramp: any robot of the target). :func:`verify` checks
everything a ticket says except single use, which needs memory: the bridge keeps the
nonces it has accepted (:class:`UsedNonces`).

A posture ticket (:class:`PostureTicket`) is the same permission for one posture command
(wake, rest or a NAOqi posture) on one robot: its own prefix, so neither kind can pass
for the other, and a life of seconds (:data:`POSTURE_TTL_S`).
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import json
import os
import secrets
import tempfile
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from models.checks import number, text
from models.errors import InputError
from models.files import write_atomic
from models.vocab import TARGETS

PREFIX = "dualsim.ticket/2"
KEY_BYTES = 32
DEFAULT_TTL_S = 600.0


class TicketError(InputError):
    """A ticket that must not be honoured; the message says why."""


@dataclass(frozen=True)
class Ticket:
    motion_hash: str
    candidate: str
    target: str
    speed: float
    expires: float
    nonce: str
    signature: str
    robot: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> Ticket:
        if not isinstance(data, dict):
            raise TicketError("ticket: must be a map")
        names = {
            "motion_hash",
            "candidate",
            "target",
            "robot",
            "speed",
            "expires",
            "nonce",
            "signature",
        }
        if set(data) != names:
            got = sorted(map(repr, data))  # keys may be of any type: compare their text
            raise TicketError(f"ticket: fields must be {sorted(names)}, got {got}")
        try:
            return cls(
                motion_hash=text("ticket motion_hash", data["motion_hash"], 64),
                candidate=text("ticket candidate", data["candidate"], 200),
                target=text("ticket target", data["target"], 10),
                robot=text("ticket robot", data["robot"], 200),
                speed=number("ticket speed", data["speed"], 0.0, 1.0),
                expires=number("ticket expires", data["expires"], 0.0, 1e11),
                nonce=text("ticket nonce", data["nonce"], 64),
                signature=text("ticket signature", data["signature"], 64),
            )
        except TicketError:
            raise
        except InputError as exc:
            raise TicketError(str(exc)) from None


def _message(t: Ticket) -> bytes:
    """What the HMAC covers, as a JSON array: no field can borrow another's text."""
    fields = (t.motion_hash, t.candidate, t.target, t.robot, f"{t.speed:.6f}", f"{t.expires:.3f}")
    return json.dumps([PREFIX, *fields, t.nonce]).encode()


def sign(
    key: bytes,
    motion_hash: str,
    candidate: str,
    target: str,
    speed: float,
    ttl_s: float = DEFAULT_TTL_S,
    now: float | None = None,
    robot: str = "",
) -> Ticket:
    if target not in TARGETS:
        raise InputError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
    if not 0.0 < speed <= 1.0:
        raise InputError(f"speed must be in (0, 1], got {speed}")
    expires = round((time.time() if now is None else now) + ttl_s, 3)
    speed = round(speed, 6)
    unsigned = Ticket(
        motion_hash, candidate, target, speed, expires, secrets.token_hex(16), "", robot
    )
    mac = hmac.new(key, _message(unsigned), hashlib.sha256)
    return replace(unsigned, signature=mac.hexdigest())


def verify(
    key: bytes,
    ticket: Ticket,
    motion_hash: str,
    target: str,
    speed: float,
    now: float | None = None,
    robot: str = "",
) -> None:
    """Raise TicketError unless ``ticket`` was signed with ``key`` for exactly this motion,
    this target, this speed and this robot (or any robot), and has not expired."""
    expected = hmac.new(key, _message(ticket), hashlib.sha256).hexdigest()
    if not hmac.compare_digest(expected, ticket.signature):
        raise TicketError("ticket signature does not verify (wrong key or altered ticket)")
    if (time.time() if now is None else now) >= ticket.expires:
        raise TicketError("ticket has expired")
    if ticket.motion_hash != motion_hash:
        raise TicketError("ticket is for another motion (content hash differs)")
    if ticket.target != target:
        raise TicketError(f"ticket is for target {ticket.target!r}, not {target!r}")
    if abs(ticket.speed - speed) > 1e-6:
        raise TicketError(f"ticket is for speed {ticket.speed}, not {speed}")
    if ticket.robot and ticket.robot != robot:
        raise TicketError(
            f"ticket is for robot {ticket.robot!r}, not {robot!r}: its speed ramp is that robot's"
        )


class UsedNonces:
    """Nonces already honoured, kept on disk until their tickets expire, so a restart
    of the bridge cannot make a ticket usable twice."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self._used: dict[str, float] = {}
        if path is not None and path.exists():
            try:
                self._used = {str(k): float(v) for k, v in json.loads(path.read_text()).items()}
            except (ValueError, OSError, AttributeError) as exc:
                raise InputError(f"{path}: unreadable nonce store ({exc})") from None

    def claim(self, ticket: Ticket | PostureTicket, now: float | None = None) -> None:
        """Mark the ticket used, or raise TicketError if it already was."""
        now = time.time() if now is None else now
        self._used = {n: exp for n, exp in self._used.items() if exp > now}
        if ticket.nonce in self._used:
            raise TicketError("ticket was already used")
        self._used[ticket.nonce] = ticket.expires
        if self.path is not None:
            write_atomic(self.path, json.dumps(self._used))


POSTURE_PREFIX = "dualsim.posture-ticket/1"
#: How long a posture ticket lives: asked for when the operator presses the key.
POSTURE_TTL_S = 15.0
#: The longest life a bridge honours (a little clock skew between machines allowed).
POSTURE_MAX_TTL_S = 60.0


@dataclass(frozen=True)
class PostureTicket:
    """The evolver's permission for one posture command on ``robot`` (a ``target``)."""

    robot: str
    target: str
    command: str
    posture: str
    speed: float
    expires: float
    nonce: str
    signature: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> PostureTicket:
        if not isinstance(data, dict):
            raise TicketError("posture ticket: must be a map")
        names = set(cls.__dataclass_fields__)
        if set(data) != names:
            got = sorted(map(repr, data))
            raise TicketError(f"posture ticket: fields must be {sorted(names)}, got {got}")
        try:
            return cls(
                robot=text("posture ticket robot", data["robot"], 200),
                target=text("posture ticket target", data["target"], 10),
                command=text("posture ticket command", data["command"], 20),
                posture=text("posture ticket posture", data["posture"], 40),
                speed=number("posture ticket speed", data["speed"], 0.0, 1.0),
                expires=number("posture ticket expires", data["expires"], 0.0, 1e11),
                nonce=text("posture ticket nonce", data["nonce"], 64),
                signature=text("posture ticket signature", data["signature"], 64),
            )
        except TicketError:
            raise
        except InputError as exc:
            raise TicketError(str(exc)) from None


def _posture_message(t: PostureTicket) -> bytes:
    fields = (t.robot, t.target, t.command, t.posture, f"{t.speed:.6f}", f"{t.expires:.3f}")
    return json.dumps([POSTURE_PREFIX, *fields, t.nonce]).encode()


def sign_posture(
    key: bytes,
    robot: str,
    target: str,
    command: str,
    posture: str,
    speed: float,
    ttl_s: float = POSTURE_TTL_S,
    now: float | None = None,
) -> PostureTicket:
    if not robot:
        raise InputError("a posture ticket names its robot")
    if target not in TARGETS:
        raise InputError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
    if not 0.0 < speed <= 1.0:
        raise InputError(f"speed must be in (0, 1], got {speed}")
    expires = round((time.time() if now is None else now) + ttl_s, 3)
    unsigned = PostureTicket(
        robot, target, command, posture, round(speed, 6), expires, secrets.token_hex(16), ""
    )
    mac = hmac.new(key, _posture_message(unsigned), hashlib.sha256)
    return replace(unsigned, signature=mac.hexdigest())


def verify_posture(
    key: bytes,
    ticket: PostureTicket,
    robot: str,
    target: str,
    command: str,
    posture: str,
    speed: float,
    now: float | None = None,
) -> None:
    """Raise TicketError unless ``ticket`` was signed with ``key`` for exactly this robot,
    target, command, posture and speed, has not expired and was not made to live long."""
    expected = hmac.new(key, _posture_message(ticket), hashlib.sha256).hexdigest()
    if not hmac.compare_digest(expected, ticket.signature):
        raise TicketError("posture ticket signature does not verify (wrong key or altered)")
    now = time.time() if now is None else now
    if now >= ticket.expires:
        raise TicketError("posture ticket has expired")
    if ticket.expires - now > POSTURE_MAX_TTL_S:
        raise TicketError(f"posture ticket lives longer than {POSTURE_MAX_TTL_S:g} s")
    if ticket.robot != robot:
        raise TicketError(f"posture ticket is for robot {ticket.robot!r}, not {robot!r}")
    if ticket.target != target:
        raise TicketError(f"posture ticket is for target {ticket.target!r}, not {target!r}")
    if (ticket.command, ticket.posture) != (command, posture):
        asked = f"{ticket.command} {ticket.posture}".strip()
        raise TicketError(f"posture ticket is for {asked}, not {f'{command} {posture}'.strip()}")
    if abs(ticket.speed - speed) > 1e-6:
        raise TicketError(f"posture ticket is for speed {ticket.speed}, not {speed}")


def load_or_create_key(path: str | Path) -> bytes:
    """The signing key in ``path`` (hex), created with mode 0600 if absent. A new key is
    written whole to a private temporary file and then linked to ``path``, so whoever
    sees the file (a bridge's operator copying it) sees all of it; if another process
    made one meanwhile, theirs is kept."""
    path = Path(path)
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(secrets.token_hex(KEY_BYTES) + "\n")
                f.flush()
                os.fsync(f.fileno())
            with contextlib.suppress(FileExistsError):
                os.link(tmp, path)
        finally:
            os.unlink(tmp)
    return load_key(path)


def load_key(path: str | Path) -> bytes:
    path = Path(path)
    try:
        raw = path.read_text().strip()
    except OSError as exc:
        raise InputError(f"{path}: cannot read the ticket key ({exc.strerror})") from None
    try:
        key = bytes.fromhex(raw)
    except ValueError:
        raise InputError(f"{path}: the ticket key must be hex") from None
    if len(key) < 16:
        raise InputError(f"{path}: the ticket key is too short ({len(key)} bytes)")
    if path.stat().st_mode & 0o077:
        raise InputError(f"{path}: the ticket key must not be readable by others (chmod 600)")
    return key
