"""``dualsim-router``: the Zenoh router of a multi-machine deployment, run from the Python
package (the same router implementation as Zenoh's own daemon).

It logs what it listens on, every link with the identity its client authenticated
as (a certificate's common name or a login), every dualsim role that announces itself
(workers and robots by their liveliness tokens) as it joins and leaves, and runs until
SIGINT or SIGTERM. Without access control it says loudly that it trusts its network.
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading

import zenoh

from models.errors import InputError
from models.wire.keys import ROOT
from runtime.cli import run_command
from runtime.logs import setup_logging
from runtime.process import stop_event
from runtime.sockets import announce
from runtime.zenoh_cli import add_zenoh_arguments, zenoh_options

PROG = "dualsim-router"
log = logging.getLogger("router")


def _on_token(sample: zenoh.Sample) -> None:
    joined = sample.kind == zenoh.SampleKind.PUT
    log.info("%s %s", "joined:" if joined else "left:", sample.key_expr)


def _on_link(event: zenoh.LinkEvent) -> None:
    link = event.link
    who = link.auth_identifier or "no certificate or login"
    if event.kind == zenoh.SampleKind.PUT:
        log.info("link from %s (%s)", link.dst, who)
    else:
        log.info("link closed: %s (%s)", link.dst, who)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Run the Zenoh router that every other role connects to as a client "
        "(profiles: dualsim-pki init).",
    )
    add_zenoh_arguments(parser, listen=True)
    parser.set_defaults(mode="router")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("router", args.verbose)
    stop = stop_event()
    return run_command(PROG, lambda: route(args, stop))


def route(args: argparse.Namespace, stop: threading.Event) -> int:
    config = zenoh_options(args).apply(zenoh.Config)
    try:
        session = zenoh.open(config)
    except zenoh.ZError as exc:
        raise InputError(f"cannot open the router's session: {exc}") from None
    with session:
        announce(log, "the router")
        if config.get_json("access_control/enabled") != "true":
            log.warning(
                "NO ACCESS CONTROL: every client that reaches this router may put heartbeats "
                "and e-stops, ask for executions and postures and serve any key; this router "
                "trusts its network (dualsim-pki issues the secure and lab profiles' rules)"
            )
        links = session.info.declare_link_events_listener(_on_link, history=True)
        tokens = session.liveliness().declare_subscriber(f"{ROOT}/**", _on_token, history=True)
        log.info("router %s up", session.zid())
        stop.wait()
        tokens.undeclare()
        links.undeclare()
    log.info("router stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
