"""Zenoh config profiles per role: ``local``, ``lab`` and ``secure``.

- ``local``: peers on loopback, multicast scouting off (the commands' own default;
  no files needed).
- ``lab``: a router, every other role a client; TLS with the lab CA, and each
  role logs in with its own user and password.
- ``secure``: mutual TLS, and the router's access control admits each role by its
  certificate's common name to send only what that role sends: only the
  evolver publishes run and candidate keys and serves the gate (and asks bridges
  for the outcomes they kept); only workers
  serve evaluation keys; only the bridge publishes robot state and outcomes;
  only the operator console queries ``execute`` and puts ``estop`` and
  ``heartbeat``. Everything else is denied; every role may receive under
  ``dualsim/**``.
"""

from __future__ import annotations

import json
import secrets
from pathlib import Path
from typing import Any

from deploy.pki import ROLES, Issued, create_ca, issue
from models.wire.keys import ROOT

PROFILES = ("local", "lab", "secure")
ALL = f"{ROOT}/**"
_PUB = ["put", "delete"]
_SERVE = ["declare_queryable", "reply"]
_LISTEN = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]

#: What each role may send into the router: (messages, key expressions).
SENDS: dict[str, list[tuple[list[str], list[str]]]] = {
    "evolver": [
        (_PUB + _SERVE, [f"{ROOT}/run/**"]),
        (["query"], [f"{ROOT}/worker/**", f"{ROOT}/robot/*/outcome/**"]),
        (_PUB, [f"{ROOT}/robot/*/outcome-ack/*"]),
        (_LISTEN, [ALL]),
    ],
    "worker": [([*_SERVE, "liveliness_token"], [f"{ROOT}/worker/**"])],
    "bridge": [
        ([*_PUB, *_SERVE, "liveliness_token"], [f"{ROOT}/robot/**"]),
        (["query"], [f"{ROOT}/run/*/ticket"]),
        (_LISTEN, [ALL]),
    ],
    "console": [
        (["query"], [f"{ROOT}/run/**", f"{ROOT}/robot/**"]),
        (_PUB, [f"{ROOT}/robot/*/estop", f"{ROOT}/robot/*/heartbeat"]),
        (_LISTEN, [ALL]),
    ],
}
_EVERYTHING = [*_PUB, *_SERVE, "query", "liveliness_token", *_LISTEN]


def access_control() -> dict[str, Any]:
    rules = [
        {
            "id": "receive",
            "messages": _EVERYTHING,
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": [ALL],
        }
    ]
    subjects = [{"id": "any-role", "cert_common_names": [r for r in ROLES if r != "router"]}]
    policies = [{"id": "receive", "rules": ["receive"], "subjects": ["any-role"]}]
    for role, sends in SENDS.items():
        ids = []
        for i, (messages, keys) in enumerate(sends):
            ids.append(f"{role}-sends-{i}")
            rules.append(
                {
                    "id": ids[-1],
                    "messages": messages,
                    "flows": ["ingress"],
                    "permission": "allow",
                    "key_exprs": keys,
                }
            )
        subjects.append({"id": role, "cert_common_names": [role]})
        policies.append({"id": role, "rules": ids, "subjects": [role]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


_RETRY = {"period_init_ms": 500, "period_max_ms": 2000, "period_increase_factor": 2}


def router_config(profile: str, pki: Path, listen: list[str], users: Path | None) -> dict[str, Any]:
    tls: dict[str, str | bool] = {
        "root_ca_certificate": str(pki / "ca.pem"),
        "listen_certificate": str(pki / "router.pem"),
        "listen_private_key": str(pki / "router-key.pem"),
    }
    config: dict[str, Any] = {
        "mode": "router",
        "listen": {"endpoints": listen},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": tls}},
    }
    if profile == "lab":
        config["transport"]["auth"] = {"usrpwd": {"dictionary_file": str(users)}}
    else:
        tls["enable_mtls"] = True
        config["access_control"] = access_control()
    return config


def client_config(
    profile: str, role: str, pki: Path, connect: list[str], password: str | None = None
) -> dict[str, Any]:
    tls: dict[str, Any] = {"root_ca_certificate": str(pki / "ca.pem")}
    config: dict[str, Any] = {
        "mode": "client",
        "connect": {"endpoints": connect, "exit_on_failure": False, "retry": _RETRY},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": tls}},
    }
    if profile == "lab":
        config["transport"]["auth"] = {"usrpwd": {"user": role, "password": password}}
    else:
        tls["enable_mtls"] = True  # the client presents its certificate only with this set
        tls["connect_certificate"] = str(pki / f"{role}.pem")
        tls["connect_private_key"] = str(pki / f"{role}-key.pem")
    return config


def write_profile(directory: Path, profile: str, router: str, hosts: list[str]) -> list[Path]:
    """The CA, one certificate per role and one Zenoh config file per role, in
    ``directory`` (``router`` is the endpoint clients connect to, e.g.
    ``tls/lab-pc:7447``; the router listens on the same port on every interface)."""
    if profile not in ("lab", "secure"):
        raise ValueError(f"profile must be lab or secure, got {profile!r}")
    directory.mkdir(parents=True, exist_ok=True)
    ca: Issued = create_ca(directory)
    for role in ROLES:
        issue(ca, directory, role, hosts)
    port = router.rsplit(":", 1)[-1]
    written = []
    users = directory / "users.txt" if profile == "lab" else None
    passwords = {r: secrets.token_urlsafe(18) for r in ROLES if r != "router"}
    if users is not None:
        users.write_text("".join(f"{r}:{p}\n" for r, p in passwords.items()))
        users.chmod(0o600)
        written.append(users)
    configs = {"router": router_config(profile, directory, [f"tls/0.0.0.0:{port}"], users)}
    for role in passwords:
        configs[role] = client_config(profile, role, directory, [router], passwords[role])
    for role, config in configs.items():
        path = directory / f"{role}.json5"
        path.write_text(json.dumps(config, indent=2) + "\n")
        path.chmod(0o600)
        written.append(path)
    return written
