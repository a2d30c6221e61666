"""``dualsim-router``: the Zenoh router of a multi-machine deployment, run from the Python
package (the same router implementation as Zenoh's own daemon).

It logs every dualsim role that announces itself (workers and robots by their
liveliness tokens) as it joins and leaves, and runs until SIGINT or SIGTERM.
"""

from __future__ import annotations

import argparse
import logging
import sys

import zenoh

from models.errors import InputError
from models.wire.keys import ROOT
from runtime.logs import setup_logging
from runtime.process import stop_event
from runtime.zenoh_cli import add_zenoh_arguments, zenoh_options

PROG = "dualsim-router"
log = logging.getLogger("router")


def _on_token(sample: zenoh.Sample) -> None:
    joined = sample.kind == zenoh.SampleKind.PUT
    log.info("%s %s", "joined:" if joined else "left:", sample.key_expr)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Run the Zenoh router that every other role connects to as a client "
        "(profiles: dualsim-pki init).",
    )
    add_zenoh_arguments(parser, listen=True)
    parser.set_defaults(mode="router")
    parser.add_argument("-v", "--verbose", action="store_true")
    args = parser.parse_args(argv)
    setup_logging("router", args.verbose)
    stop = stop_event()
    try:
        config = zenoh_options(args).apply(zenoh.Config)
        session = zenoh.open(config)
    except (InputError, zenoh.ZError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    with session:
        tokens = session.liveliness().declare_subscriber(f"{ROOT}/**", _on_token, history=True)
        log.info("router %s up", session.zid())
        stop.wait()
        tokens.undeclare()
    log.info("router stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
