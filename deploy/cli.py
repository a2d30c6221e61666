"""``dualsim-pki``: a lab CA that stays where it is made, and one bundle per machine.

``init CA_DIR`` makes the CA; ``issue CA_DIR ROLE`` makes one identity's bundle (its
key and certificate, the CA's certificate, its Zenoh config) to copy to the one machine
that runs it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from deploy.authority import Authority
from models.identity import ROLES, Identity
from runtime.cli import run_command

PROG = "dualsim-pki"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="A lab CA whose key never leaves its folder, and for each machine a "
        "bundle of its own: one role's key and certificate (a bridge's for one robot, a "
        "console's for one operator), the CA's certificate and the role's Zenoh config.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    init = sub.add_parser("init", help="create the CA (keep its folder on this machine)")
    init.add_argument("directory", type=Path)
    init.add_argument(
        "--profile",
        choices=("secure", "lab"),
        default="secure",
        help="secure: mutual TLS; lab: TLS + a password per bundle; both: access control "
        "per role, robot and operator",
    )
    init.add_argument(
        "--router",
        default="tls/localhost:7447",
        help="endpoint the clients connect to (default tls/localhost:7447)",
    )
    init.add_argument(
        "--host",
        action="append",
        default=[],
        metavar="NAME",
        help="a name or address of the router machine (repeatable)",
    )
    iss = sub.add_parser("issue", help="one identity's bundle, for the machine that runs it")
    iss.add_argument("directory", type=Path, help="the CA's folder (dualsim-pki init)")
    iss.add_argument("role", choices=ROLES)
    iss.add_argument("--robot", default="", help="the bridge's robot (its --robot)")
    iss.add_argument("--operator", default="", help="the console's operator")
    iss.add_argument("--out", type=Path, help="the bundle's new folder (default: its name)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_command(PROG, lambda: init(args) if args.command == "init" else issue(args))


def init(args: argparse.Namespace) -> int:
    Authority.create(args.directory, args.profile, args.router, args.host)
    print(
        f"made a CA in {args.directory} ({args.profile} profile, clients connect to "
        f"{args.router}); keep that folder here, and give each machine a bundle: "
        f"{PROG} issue {args.directory} ROLE",
        file=sys.stderr,
    )
    return 0


def issue(args: argparse.Namespace) -> int:
    authority = Authority.open(args.directory)
    who = Identity(args.role, robot=args.robot, operator=args.operator)
    bundle = args.out or Path(who.name)
    authority.issue(who, bundle)
    print(f"issued {who.name} in {bundle}", file=sys.stderr)
    if who.role == "router":
        names = ", ".join(i.name for i in authority.admitted()) or "nobody yet"
        print(f"the router admits: {names}", file=sys.stderr)
    elif "router" in authority.issued():
        print(
            f"the router's bundle predates {who.name}: issue it again and restart the router "
            "to admit it",
            file=sys.stderr,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
