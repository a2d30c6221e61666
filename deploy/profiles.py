"""Zenoh config profiles: ``local``, ``lab`` and ``secure``; the config of one bundle.

- ``local``: peers on loopback, multicast scouting off (the commands' own default;
  no files needed).
- ``lab``: a router, every other role a client; TLS with the lab CA (clients check the
  router), and each bundle logs in with its own user and password.
- ``secure``: mutual TLS: each bundle presents its own certificate.

In both, the router's access control (:mod:`deploy.acl`) admits each identity to send
only what its role sends, on its own keys: by certificate common name (``secure``) or
by login (``lab``). A bundle's config names its files under the bundle's folder as
given to ``dualsim-pki issue --out`` (relative paths stay relative: run the role from
the folder that holds the bundle).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from deploy.acl import access_control
from models.identity import Identity

PROFILES = ("local", "lab", "secure")
_RETRY = {"period_init_ms": 500, "period_max_ms": 2000, "period_increase_factor": 2}


def _tls(bundle: Path) -> dict[str, Any]:
    return {"root_ca_certificate": str(bundle / "ca.pem")}


def router_config(
    profile: str, bundle: Path, listen: list[str], admitted: list[Identity]
) -> dict[str, Any]:
    """The router's config: it listens on ``listen`` and admits ``admitted``."""
    tls = _tls(bundle) | {
        "listen_certificate": str(bundle / "cert.pem"),
        "listen_private_key": str(bundle / "key.pem"),
    }
    config: dict[str, Any] = {
        "mode": "router",
        "listen": {"endpoints": listen},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": tls}},
    }
    if profile == "lab":
        config["transport"]["auth"] = {"usrpwd": {"dictionary_file": str(bundle / "users.txt")}}
        config["access_control"] = access_control(admitted, "usernames")
    else:
        tls["enable_mtls"] = True
        config["access_control"] = access_control(admitted, "cert_common_names")
    return config


def client_config(
    profile: str, who: Identity, bundle: Path, connect: list[str], password: str = ""
) -> dict[str, Any]:
    """A client's config: it connects to the router at ``connect`` and listens nowhere."""
    tls = _tls(bundle)
    config: dict[str, Any] = {
        "mode": "client",
        "connect": {"endpoints": connect, "exit_on_failure": False, "retry": _RETRY},
        "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": tls}},
    }
    if profile == "lab":
        config["transport"]["auth"] = {"usrpwd": {"user": who.name, "password": password}}
    else:
        tls["enable_mtls"] = True  # the client presents its certificate only with this set
        tls["connect_certificate"] = str(bundle / "cert.pem")
        tls["connect_private_key"] = str(bundle / "key.pem")
    return config
