"""The router's access control: what each identity may send, per role, per robot.

Zenoh 1.10's ``access_control`` (rules, subjects, policies; ``default_permission:
deny``): a subject is one identity, matched by its certificate's common name (``secure``)
or its login (``lab``); its rules allow, on the way into the router (``ingress``), only
the messages its role sends, on only its keys. Every identity may receive what the
router forwards to it (``egress``), which is only what it subscribed to or serves.

- the evolver publishes run and candidate keys and serves the gate (approvals, so the
  tickets, and whether a ticket still stands), queries workers and the outcomes bridges
  keep, and acknowledges the outcomes it stored;
- a worker serves and announces only worker keys;
- the bridge of robot R publishes R's state and outcomes, serves R's execute, posture,
  e-stop, reset and outcome keys, announces R, asks the evolver whether a ticket still
  stands, and listens only to R's keys: never another robot's, and it never puts a
  heartbeat or an e-stop;
- a console queries the gate and the robots (execute, posture, e-stop, outcomes) and
  puts e-stops and heartbeats: the only role that may.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from models.identity import Identity
from models.wire.keys import ROOT

ALL = f"{ROOT}/**"
_PUB = ["put", "delete"]
_SERVE = ["declare_queryable", "reply"]
_LISTEN = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]
_EVERYTHING = [*_PUB, *_SERVE, "query", "liveliness_token", *_LISTEN]

Sends = list[tuple[list[str], list[str]]]


def sends(who: Identity) -> Sends:
    """(messages, key expressions) ``who`` may send into the router."""
    if who.role == "evolver":
        return [
            (_PUB + _SERVE, [f"{ROOT}/run/**"]),
            (["query"], [f"{ROOT}/worker/**", f"{ROOT}/robot/*/outcome/**"]),
            (_PUB, [f"{ROOT}/robot/*/outcome-ack/*"]),
            (_LISTEN, [ALL]),
        ]
    if who.role == "worker":
        return [([*_SERVE, "liveliness_token"], [f"{ROOT}/worker/**"])]
    if who.role == "bridge":
        robot = f"{ROOT}/robot/{who.robot}"
        return [
            (_PUB, [f"{robot}/state", f"{robot}/outcome/**"]),
            (
                _SERVE,
                [f"{robot}/{k}" for k in ("execute", "posture", "estop", "reset", "outcome/**")],
            ),
            (["query"], [f"{ROOT}/run/*/ticket"]),
            # The e-stop's ack goes out on the console's key, ``robot/*/estop``; only a query
            # on R's own e-stop reaches R's bridge, so only that one can be answered.
            (["reply"], [f"{ROOT}/robot/*/estop"]),
            (["liveliness_token"], [robot]),
            (_LISTEN, [robot, f"{robot}/**"]),
        ]
    if who.role == "console":
        return [
            (["query"], [f"{ROOT}/run/**", f"{ROOT}/robot/**"]),
            (_PUB, [f"{ROOT}/robot/*/estop", f"{ROOT}/robot/*/heartbeat"]),
            (_LISTEN, [ALL]),
        ]
    return []  # the router's own session is not a remote subject


def access_control(identities: Iterable[Identity], by: str) -> dict[str, Any]:
    """The ``access_control`` section for ``identities``; ``by`` is the subject attribute
    that names them: ``cert_common_names`` (mutual TLS) or ``usernames`` (a login)."""
    known = sorted({i.name: i for i in identities if i.role != "router"}.items())
    rules: list[dict[str, Any]] = [
        {
            "id": "receive",
            "messages": _EVERYTHING,
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": [ALL],
        }
    ]
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for name, who in known:
        ids = []
        for i, (messages, keys) in enumerate(sends(who)):
            ids.append(f"{name}-sends-{i}")
            rules.append(
                {
                    "id": ids[-1],
                    "messages": messages,
                    "flows": ["ingress"],
                    "permission": "allow",
                    "key_exprs": keys,
                }
            )
        subjects.append({"id": name, by: [name]})
        policies.append({"id": name, "rules": ["receive", *ids], "subjects": [name]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
