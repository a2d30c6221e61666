"""The Zenoh flags every networked dualsim command takes, as Zenoh's own tools spell them.

``-c/--zenoh-config FILE`` (or ``ZENOH_CONFIG``; ``--config`` is refused, naming it: on
the evolver ``--config`` was the run file, which is ``--run-file`` on every command),
``-m/--mode``, ``-e/--connect``, ``-l/--listen``, ``--no-multicast-scouting`` and
``--cfg KEY:VALUE`` (a JSON5 value). Pure: it builds the list of settings; the role that
owns the session applies them to a ``zenoh.Config`` (so this kernel never imports Zenoh).

On one machine the default is peers on loopback with multicast scouting off:
the evolver listens on :data:`DEFAULT_ENDPOINT`, every other role connects
to it and listens on :data:`LOOPBACK_ANY` (a free loopback port), never on Zenoh's
own default of every interface: peers still find each other through gossip, and
nothing is reachable from the network unless a flag or a config file says so.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import socket
import time
from dataclasses import dataclass
from typing import Protocol, TypeVar

from models.errors import InputError
from runtime.cli import renamed

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
#: Where a peer that only connects listens (Zenoh's own default is ``tcp/[::]:0``).
LOOPBACK_ANY = "tcp/127.0.0.1:0"
MODES = ("peer", "client", "router")
#: Every flag :func:`add_zenoh_arguments` takes (and the old ``--config``): what a
#: command that opens no session refuses.
ZENOH_FLAGS = (
    *("-c", "--zenoh-config", "--config", "-m", "--mode", "-e", "--connect"),
    *("-l", "--listen", "--no-multicast-scouting", "--cfg"),
)


class _Config(Protocol):
    def insert_json5(self, key: str, value: str) -> object: ...


_C = TypeVar("_C", bound=_Config)
_C_co = TypeVar("_C_co", bound=_Config, covariant=True)


class _ConfigFactory(Protocol[_C_co]):
    """What :meth:`ZenohOptions.apply` needs of ``zenoh.Config`` (the class itself)."""

    def __call__(self) -> _C_co: ...
    def from_file(self, path: str, /) -> _C_co: ...


@dataclass(frozen=True)
class ZenohOptions:
    config_file: str | None
    settings: tuple[tuple[str, str], ...]

    def apply(self, config_factory: _ConfigFactory[_C]) -> _C:
        """A ``zenoh.Config`` (built by ``config_factory``, i.e. the ``zenoh.Config`` class)
        from the file, if any, then every setting on top."""
        config = (
            config_factory.from_file(self.config_file) if self.config_file else config_factory()
        )
        for key, value in self.settings:
            try:
                config.insert_json5(key, value)
            except Exception as exc:  # zenoh raises its own error type
                raise InputError(f"zenoh config {key}={value}: {exc}") from None
        return config


def add_zenoh_arguments(
    parser: argparse.ArgumentParser,
    *,
    listen: bool = False,
    old_config: bool = True,
) -> None:
    """``listen=True`` for the role others connect to (the evolver) on one machine;
    ``old_config=False`` where the command refuses ``--config`` in words of its own (the
    evolver's, whose ``--config`` was the run file)."""
    group = parser.add_argument_group("Zenoh")
    group.add_argument(
        "-c",
        "--zenoh-config",
        metavar="FILE",
        help="Zenoh JSON5 config file, e.g. a deployment bundle's (default: $ZENOH_CONFIG)",
    )
    if old_config:
        renamed(parser, "--config", "-c/--zenoh-config", "the run file is --run-file")
    group.add_argument("-m", "--mode", choices=MODES, help="Zenoh session mode (default: peer)")
    group.add_argument(
        "-e",
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help=f"connect to ENDPOINT (repeatable; default {'none' if listen else DEFAULT_ENDPOINT})",
    )
    group.add_argument(
        "-l",
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="listen on ENDPOINT (repeatable; default "
        f"{DEFAULT_ENDPOINT if listen else LOOPBACK_ANY}, loopback only, for a peer)",
    )
    group.add_argument(
        "--no-multicast-scouting",
        action="store_true",
        help="disable multicast scouting (it is off unless a config file turns it on)",
    )
    group.add_argument(
        "--cfg",
        action="append",
        default=[],
        metavar="KEY:VALUE",
        help="set Zenoh config KEY to JSON5 VALUE (repeatable), e.g. transport/link/tx/lease:3000",
    )
    parser.set_defaults(_zenoh_listens=listen)


def zenoh_options(args: argparse.Namespace) -> ZenohOptions:
    config_file = args.zenoh_config or os.environ.get("ZENOH_CONFIG") or None
    settings: list[tuple[str, str]] = []
    if args.mode:
        settings.append(("mode", json.dumps(args.mode)))
    elif not config_file:
        settings.append(("mode", json.dumps("peer")))
    connect, listen = list(args.connect), list(args.listen)
    if not config_file:
        if not connect and not listen and not args._zenoh_listens:
            connect.append(DEFAULT_ENDPOINT)
        if not listen and args.mode != "client":  # a client listens on nothing
            listen.append(DEFAULT_ENDPOINT if args._zenoh_listens else LOOPBACK_ANY)
    if connect:
        settings.append(("connect/endpoints", json.dumps(connect)))
    if listen:
        settings.append(("listen/endpoints", json.dumps(listen)))
    if args.no_multicast_scouting or not config_file:
        settings.append(("scouting/multicast/enabled", "false"))
    for item in args.cfg:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise InputError(f"--cfg {item!r}: expected KEY:VALUE")
        settings.append((key, value))
    return ZenohOptions(config_file, tuple(settings))


#: Where :func:`free_port` takes ports: below Linux's ephemeral range (32768-60999), so
#: that no outgoing connection can be given one between the check and the bind.
PORT_RANGE = range(20000, 32768)
_handed_out: set[int] = set()
_ports = random.Random(os.getpid() ^ time.monotonic_ns())


def free_port() -> int:
    """A TCP port free on loopback now, that this process never handed out before (for
    local stacks and tests: two stacks, or two test processes, draw different ones)."""
    for _ in range(1000):
        port = _ports.choice(PORT_RANGE)
        if port in _handed_out:
            continue
        with socket.socket() as sock:
            try:
                sock.bind(("127.0.0.1", port))
            except OSError:
                continue
        _handed_out.add(port)
        return port
    raise OSError(f"no free loopback port in {PORT_RANGE.start}-{PORT_RANGE.stop - 1}")


def free_endpoint() -> str:
    """A Zenoh endpoint on a free loopback port."""
    return f"tcp/127.0.0.1:{free_port()}"
