"""What this process listens on, from the OS's own socket table, said once at start.

Zenoh's configuration says what a session was asked to listen on; the kernel says
what it bound (``tcp/127.0.0.1:0`` becomes a port only there). So every role logs the
kernel's view after it opens its session: loopback only at INFO, anything beyond
loopback as a WARNING, since whoever reaches that address reaches the role.
Linux only (``/proc``); elsewhere the line says it cannot tell.
"""

from __future__ import annotations

import ipaddress
import logging
import os
from dataclasses import dataclass
from pathlib import Path

_TCP_LISTEN = "0A"


@dataclass(frozen=True)
class Bound:
    """One socket this process listens on (TCP) or has bound (UDP)."""

    protocol: str
    address: str
    port: int

    @property
    def loopback(self) -> bool:
        return ipaddress.ip_address(self.address).is_loopback

    def __str__(self) -> str:
        host = f"[{self.address}]" if ":" in self.address else self.address
        return f"{self.protocol}/{host}:{self.port}"


def _address(hex_ip: str) -> str:
    raw = bytes.fromhex(hex_ip)
    # /proc prints each 32-bit word of the address in host (little-endian) order.
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
    ip = ipaddress.ip_address(words)
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        return str(ip.ipv4_mapped)
    return str(ip)


def _inodes(pid: str) -> set[str]:
    out = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:  # closed meanwhile
            continue
        if target.startswith("socket:["):
            out.add(target[8:-1])
    return out


def bound(pid: int | str = "self") -> list[Bound]:
    """The TCP sockets ``pid`` listens on and the UDP sockets it has bound."""
    inodes = _inodes(str(pid))
    found = []
    for table in ("tcp", "tcp6", "udp", "udp6"):
        path = Path(f"/proc/{pid}/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if inode not in inodes or (table.startswith("tcp") and state != _TCP_LISTEN):
                continue
            hex_ip, hex_port = local.split(":")
            found.append(Bound(table.rstrip("6"), _address(hex_ip), int(hex_port, 16)))
    return sorted(set(found), key=str)


def listening(what: str = "this process") -> tuple[int, str]:
    """(logging level, line) saying what ``what`` listens on: WARNING beyond loopback."""
    if not Path("/proc/self/net/tcp").exists():
        return logging.INFO, f"{what}: cannot read the socket table here to say what it listens on"
    sockets = bound()
    beyond = [s for s in sockets if not s.loopback]
    if beyond:
        shown = ", ".join(map(str, beyond))
        return logging.WARNING, f"{what} listens beyond loopback on {shown}: reachable from afar"
    if sockets:
        return logging.INFO, f"{what} listens on {', '.join(map(str, sockets))} (loopback only)"
    return logging.INFO, f"{what} listens on nothing (it only connects)"


def announce(log: logging.Logger, what: str = "this process") -> None:
    """Log :func:`listening` for ``what``."""
    log.log(*listening(what))
