"""Whom a role's own Zenoh config speaks for: its TLS certificate's common name, or
its login (``lab`` profile), which ``dualsim-pki`` makes the same name.

A console takes its operator's name from it, and a bridge checks that it is its
robot's, so a bundle used for another operator or robot is refused at start rather
than cut off by the router's access control without a word.
"""

from __future__ import annotations

import json
from pathlib import Path

import zenoh
from cryptography import x509
from cryptography.x509.oid import NameOID

from models.errors import InputError
from models.identity import Identity
from runtime.zenoh_cli import ZenohOptions


def _setting(config: zenoh.Config, key: str) -> str:
    try:
        value = json.loads(config.get_json(key))
    except (zenoh.ZError, ValueError):
        return ""
    return value if isinstance(value, str) else ""


def _identity(name: str) -> Identity | None:
    try:
        return Identity.parse(name)
    except InputError:  # a name of someone else's PKI: not ours to check
        return None


def certified(options: ZenohOptions) -> Identity | None:
    """The dualsim identity the session presents to the router, or None (no config file,
    neither a client certificate nor a login in it, or a name dualsim-pki did not make)."""
    if options.config_file is None:
        return None
    config = options.apply(zenoh.Config)
    path = _setting(config, "transport/link/tls/connect_certificate")
    if not path:
        user = _setting(config, "transport/auth/usrpwd/user")
        return _identity(user)
    try:
        cert = x509.load_pem_x509_certificate(Path(path).read_bytes())
    except (OSError, ValueError) as exc:
        raise InputError(f"the Zenoh config's certificate {path}: {exc}") from None
    names = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    if not names:
        raise InputError(f"the Zenoh config's certificate {path} has no common name")
    return _identity(str(names[0].value))
