"""``dualsim-tui``: the operator console's command line, and the app factory the CLI and
the tests share (:mod:`tui.app` is the app)."""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from models.errors import InputError
from runtime.cli import run_command
from tui.app import DualsimApp
from tui.demo import DemoStack
from tui.operator import Operator
from tui.options import ConsoleOptions, parse

PROG = "dualsim-tui"


def make_app(options: ConsoleOptions, demo: DemoStack | None = None) -> DualsimApp:
    """The one factory of the console, for the command line and the tests: the operator's
    side (link, tickets, heartbeat) is built here and given to the app."""
    return DualsimApp(options, Operator(options), demo)


def run_demo(options: ConsoleOptions) -> int:
    folder = options.demo_dir or Path(tempfile.mkdtemp(prefix="dualsim-demo-"))
    if (folder / "demo.db").exists():
        raise InputError(f"{folder} already holds a demo run; give a new --demo-dir")
    print(f"dualsim-tui: starting the demo stack in {folder}", file=sys.stderr)
    with DemoStack(folder) as stack:
        app = make_app(
            replace(
                options,
                zenoh=stack.zenoh_options(),
                run=stack.run_id,
                robot=stack.settings.robot,
            ),
            demo=stack,
        )
        app.run()
        print("dualsim-tui: stopping the demo stack ...", file=sys.stderr)
    print(f"dualsim-tui: demo stopped; its files are in {folder}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_command(PROG, lambda: console(argv))


def need_terminal() -> None:
    """The console draws on a terminal and reads its keys: without one (stdin or stdout
    not a TTY, as under a pipe, cron or CI) Textual would spin forever."""
    missing = [name for name, f in (("stdin", sys.stdin), ("stdout", sys.stdout)) if not f.isatty()]
    if missing:
        raise InputError(
            f"the operator console needs a terminal, and {' and '.join(missing)} "
            f"{'is' if len(missing) == 1 else 'are'} not one; run it in a terminal (or tmux), "
            "or use dualsim-evolver and dualsim-gate for headless work"
        )


def console(argv: list[str] | None) -> int:
    options = parse(argv)
    need_terminal()
    if options.demo:
        return run_demo(options)
    make_app(options).run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
