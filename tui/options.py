"""``dualsim-tui``'s command line and the settings the app is built from."""

from __future__ import annotations

import argparse
import getpass
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from models.errors import InputError
from models.identity import Identity
from models.wire.keys import ROBOT_TOKEN, RUN_STATUS
from runtime.certified import certified
from runtime.cli import renamed
from runtime.zenoh_cli import ZenohOptions, add_zenoh_arguments, zenoh_options
from tui.presence import PRESENCE_KEY, PRESENCE_WINDOW_S

DEFAULT_SPEED = 0.25
MIN_SPEED = 0.05
#: A shorter window lapses between a press and the terminal's first repeat; a longer one
#: lets the robot run on that long after the operator let go.
MIN_HOLD_WINDOW_S, MAX_HOLD_WINDOW_S = 0.5, 5.0


@dataclass(frozen=True)
class ConsoleOptions:
    #: None: no Zenoh at all (snapshot tests feed the app constructed messages).
    zenoh: ZenohOptions | None = None
    run: str = ""
    robot: str = ""
    operator: str = "operator"
    speed: float = DEFAULT_SPEED
    demo: bool = False
    demo_dir: Path | None = None
    #: A mock robot needs hold-to-run too (a real NAO always does; see tui.presence).
    hold_on_mock: bool = False
    #: How long one press or auto-repeat of the presence key counts (s).
    hold_window_s: float = PRESENCE_WINDOW_S
    #: Test switch: False turns off the timers and animations, for stable snapshots.
    live: bool = True
    clock: Callable[[], float] = field(default=time.time)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="dualsim-tui",
        description="The operator console: the run, the gate, the robot; approve, execute "
        "slowed down, e-stop (space, from every view).",
    )
    p.add_argument("--demo", action="store_true", help="start the whole local stack and show it")
    p.add_argument("--demo-dir", type=Path, help="folder for the demo's files (default: new)")
    p.add_argument(
        "--run-id",
        dest="run",
        default="",
        help="the run to follow, by its id (default: the newest answering)",
    )
    renamed(p, "--run", "--run-id", "as dualsim-evolver run names a run")
    p.add_argument("--robot", default="", help="robot to target first (default: the first seen)")
    p.add_argument(
        "--operator",
        default="",
        help="name in the gate's records (default: the console bundle's operator, else $USER)",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=DEFAULT_SPEED,
        help=f"initial speed factor (default {DEFAULT_SPEED}, capped by the gate's maximum)",
    )
    p.add_argument(
        "--hold-on-mock",
        action="store_true",
        help=f"a mock robot moves only while {PRESENCE_KEY} is held too, as a real NAO always "
        "does (default: on a mock the dead-man is the console being alive)",
    )
    p.add_argument(
        "--hold-window",
        type=float,
        default=PRESENCE_WINDOW_S,
        help=f"how long one press or key repeat of {PRESENCE_KEY} counts, s (default "
        f"{PRESENCE_WINDOW_S:g}: above the usual keyboard repeat delays; longer for a link "
        "that delays keys)",
    )
    add_zenoh_arguments(p)
    return p


def parse(argv: list[str] | None = None) -> ConsoleOptions:
    args = build_parser().parse_args(argv)
    if not MIN_SPEED <= args.speed <= 1.0:
        raise InputError(f"--speed must be in [{MIN_SPEED}, 1], got {args.speed:g}")
    if args.run:
        RUN_STATUS.build(run=args.run)
    if args.robot:
        ROBOT_TOKEN.build(robot=args.robot)
    if not MIN_HOLD_WINDOW_S <= args.hold_window <= MAX_HOLD_WINDOW_S:
        raise InputError(
            f"--hold-window must be in [{MIN_HOLD_WINDOW_S:g}, {MAX_HOLD_WINDOW_S:g}] s, "
            f"got {args.hold_window:g}"
        )
    if args.demo_dir and not args.demo:
        raise InputError("--demo-dir goes with --demo")
    zenoh = zenoh_options(args)
    return ConsoleOptions(
        zenoh=zenoh,
        run=args.run,
        robot=args.robot,
        operator=_operator(args.operator, certified(zenoh)),
        speed=args.speed,
        demo=args.demo,
        demo_dir=args.demo_dir,
        hold_on_mock=args.hold_on_mock,
        hold_window_s=args.hold_window,
    )


def _operator(given: str, bundle: Identity | None) -> str:
    """The operator's name: the console bundle's when there is one (``--operator`` may
    only repeat it), else ``--operator``, else the login name."""
    if bundle is None:
        return given or _user()
    if bundle.role != "console":
        raise InputError(f"the Zenoh config is the bundle of {bundle.name}, not of a console")
    if given and given != bundle.operator:
        raise InputError(f"--operator {given}, but the console's bundle is {bundle.operator}'s")
    return bundle.operator


def _user() -> str:
    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return "operator"
