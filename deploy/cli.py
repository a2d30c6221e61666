"""``dualsim-pki init DIR``: a lab CA, one certificate per role, one Zenoh config per role."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from deploy.profiles import write_profile
from runtime.cli import ExitCode, fail

PROG = "dualsim-pki"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="dualsim-pki",
        description="Create what a multi-machine deployment needs, in one directory to copy "
        "to every machine: a lab CA, a certificate per role (router, evolver, worker, "
        "bridge, console) and each role's Zenoh config file for the chosen profile.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    init = sub.add_parser("init", help="create the CA, certificates and configs")
    init.add_argument("directory", type=Path)
    init.add_argument(
        "--profile",
        choices=("secure", "lab"),
        default="secure",
        help="secure: mutual TLS + access control per role; lab: TLS + passwords",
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
    args = parser.parse_args(argv)
    host = args.router.split("/", 1)[-1].rsplit(":", 1)[0]
    if (args.directory / "ca-key.pem").exists():
        return fail(
            PROG, f"{args.directory} already holds a CA; use another directory", ExitCode.BAD_INPUT
        )
    files = write_profile(args.directory, args.profile, args.router, [host, *args.host])
    print(
        f"wrote the CA, 5 certificates and {len(files)} files to {args.directory} "
        f"({args.profile} profile, clients connect to {args.router})",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
