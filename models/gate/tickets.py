"""Execution tickets: the evolver's signed permission to run one motion once.

A ticket is an HMAC-SHA256, under a key only the evolver and the bridge hold,
over the JSON array ``["dualsim.ticket/2", motion hash, candidate, target, robot, speed,
expiry, nonce]``; the robot is the one whose speed ramp allowed the speed ("" only for a
ramp's first step, or without a ramp: any robot of the target). :func:`verify` checks
everything a ticket says except single use, which needs memory: the bridge keeps the
nonces it has accepted (:class:`UsedNonces`).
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

    def claim(self, ticket: Ticket, now: float | None = None) -> None:
        """Mark the ticket used, or raise TicketError if it already was."""
        now = time.time() if now is None else now
        self._used = {n: exp for n, exp in self._used.items() if exp > now}
        if ticket.nonce in self._used:
            raise TicketError("ticket was already used")
        self._used[ticket.nonce] = ticket.expires
        if self.path is not None:
            write_atomic(self.path, json.dumps(self._used))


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
