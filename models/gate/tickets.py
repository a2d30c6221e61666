"""Execution tickets: the evolver's signed permission to run one motion once, on one
robot, played exactly as the gate validated it.

A ticket is an HMAC-SHA256, under a key only the evolver and the bridge hold, over the
JSON array ``["dualsim.ticket/3", motion hash, candidate, target, robot, run, speed,
episode_s, settle_s, expiry, nonce]``. It names its robot (so it runs once, not once per
robot of the target), the run whose evolver issued it (which the bridge asks, at execute
time, whether the ticket still stands: see :mod:`models.gate.ticket_check`), and the
playback the gate validated (:attr:`Ticket.playback`: the whole motion time ``episode_s``
at ``speed``, then ``settle_s`` watched), which the bridge plays and nothing else. It
lives at most :data:`MAX_TTL_S`. :func:`verify` checks everything a ticket says except
single use, which needs memory: the bridge keeps the nonces it has accepted
(:class:`UsedNonces`).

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
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from models.checks import number, text
from models.errors import InputError
from models.files import write_atomic
from models.motion.speed import Playback
from models.vocab import TARGETS

PREFIX = "dualsim.ticket/3"
KEY_BYTES = 32
DEFAULT_TTL_S = 600.0
#: The longest a ticket may live: a ticket is taken back by its evolver (rejection,
#: re-validation, a fall), and one that outlives its evolver's answer is refused anyway.
MAX_TTL_S = 600.0
#: Clock difference between the evolver's machine and the bridge's a ticket may show.
CLOCK_SLACK_S = 5.0


class TicketError(InputError):
    """A ticket that must not be honoured; the message says why."""


def _name(what: str, value: Any) -> str:
    """A non-empty name of at most 200 characters (a robot, a run, a candidate)."""
    got = text(what, value, 200)
    if not got:
        raise TicketError(f"{what} must not be empty")
    return got


@dataclass(frozen=True)
class Ticket:
    motion_hash: str
    candidate: str
    target: str
    robot: str
    run: str
    speed: float
    #: The motion time played (the gate's T); the robot takes episode_s / speed.
    episode_s: float
    #: How long the robot is watched after the motion, as the gate validated it.
    settle_s: float
    expires: float
    nonce: str
    signature: str

    @property
    def playback(self) -> Playback:
        """What the gate validated and the bridge plays: all of ``episode_s`` at ``speed``,
        then ``settle_s``."""
        return Playback(self.episode_s, self.speed, self.settle_s)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> Ticket:
        if not isinstance(data, dict):
            raise TicketError("ticket: must be a map")
        names = {f.name for f in fields(cls)}
        if set(data) != names:
            got = sorted(map(repr, data))  # keys may be of any type: compare their text
            raise TicketError(f"ticket: fields must be {sorted(names)}, got {got}")
        try:
            return cls(
                motion_hash=text("ticket motion_hash", data["motion_hash"], 64),
                candidate=text("ticket candidate", data["candidate"], 200),
                target=text("ticket target", data["target"], 10),
                robot=_name("ticket robot", data["robot"]),
                run=_name("ticket run", data["run"]),
                speed=number("ticket speed", data["speed"], 0.0, 1.0),
                episode_s=number("ticket episode_s", data["episode_s"], 0.01, 600.0),
                settle_s=number("ticket settle_s", data["settle_s"], 0.0, 600.0),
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
    fields_ = (
        t.motion_hash,
        t.candidate,
        t.target,
        t.robot,
        t.run,
        f"{t.speed:.6f}",
        f"{t.episode_s:.6f}",
        f"{t.settle_s:.6f}",
        f"{t.expires:.3f}",
    )
    return json.dumps([PREFIX, *fields_, t.nonce]).encode()


def sign(
    key: bytes,
    motion_hash: str,
    candidate: str,
    target: str,
    playback: Playback,
    *,
    robot: str,
    run: str,
    ttl_s: float = DEFAULT_TTL_S,
    now: float | None = None,
) -> Ticket:
    """A ticket for ``robot`` to play ``playback`` of the motion (its speed, motion time
    and settle, as the gate validated them)."""
    if target not in TARGETS:
        raise InputError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
    if not 0.0 < playback.speed <= 1.0:
        raise InputError(f"speed must be in (0, 1], got {playback.speed}")
    if ttl_s > MAX_TTL_S:
        raise InputError(f"a ticket lives at most {MAX_TTL_S:g} s, not {ttl_s:g}")
    _name("ticket robot", robot)
    _name("ticket run", run)
    unsigned = Ticket(
        motion_hash=motion_hash,
        candidate=candidate,
        target=target,
        robot=robot,
        run=run,
        speed=round(playback.speed, 6),
        episode_s=round(playback.motion_s, 6),
        settle_s=round(playback.settle_s, 6),
        expires=round((time.time() if now is None else now) + ttl_s, 3),
        nonce=secrets.token_hex(16),
        signature="",
    )
    mac = hmac.new(key, _message(unsigned), hashlib.sha256)
    return replace(unsigned, signature=mac.hexdigest())


def verify(
    key: bytes,
    ticket: Ticket,
    motion_hash: str,
    target: str,
    speed: float,
    robot: str,
    now: float | None = None,
) -> None:
    """Raise TicketError unless ``ticket`` was signed with ``key`` for exactly this motion,
    this target, this speed and this robot, and has neither expired nor an expiry further
    away than a ticket may live."""
    expected = hmac.new(key, _message(ticket), hashlib.sha256).hexdigest()
    if not hmac.compare_digest(expected, ticket.signature):
        raise TicketError("ticket signature does not verify (wrong key or altered ticket)")
    now = time.time() if now is None else now
    if now >= ticket.expires:
        raise TicketError("ticket has expired")
    if ticket.expires - now > MAX_TTL_S + CLOCK_SLACK_S:
        raise TicketError(
            f"ticket expires in {ticket.expires - now:.0f} s: a ticket lives at most "
            f"{MAX_TTL_S:g} s"
        )
    if ticket.motion_hash != motion_hash:
        raise TicketError("ticket is for another motion (content hash differs)")
    if ticket.target != target:
        raise TicketError(f"ticket is for target {ticket.target!r}, not {target!r}")
    if abs(ticket.speed - speed) > 1e-6:
        raise TicketError(f"ticket is for speed {ticket.speed}, not {speed}")
    if ticket.robot != robot:
        raise TicketError(f"ticket is for robot {ticket.robot!r}, not {robot!r}")


class UsedNonces:
    """Nonces already honoured, kept on disk until their tickets expire, so a restart
    of the bridge cannot make a ticket usable twice: a claim is written and fsynced (the
    file, then its folder) before it returns, so before anything moves on it."""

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
