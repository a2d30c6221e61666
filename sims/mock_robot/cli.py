"""``dualsim-mock-robot``: a NAOqi-protocol mock NAO on a physics "reality".

``--reality FILE|NAME`` picks the robot and floor: a reality file
(:mod:`models.task.reality`) or the name of a shipped one; the default is a healthy lab
NAO on a competition carpet. ``--scenario FILE`` replaces its perturbations (the
scenario JSON of ``dualsim-eval``).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys

import qi.logging

from models.errors import InputError
from models.task.reality import DEFAULT, reality, shipped
from models.task.scenario import Scenario
from runtime.cli import renamed, run_command
from runtime.logs import exit_now, setup_logging
from runtime.process import add_exit_with_parent, stop_event
from runtime.sockets import announce
from sims.mock_robot.server import MockRobot

PROG = "dualsim-mock-robot"

log = logging.getLogger("mock-robot")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-mock-robot",
        description="Serve a mock NAO (ALMotion, ALMemory, ALRobotPosture) over the NAOqi "
        "protocol, backed by a physics world running in real time.",
    )
    parser.add_argument(
        "--naoqi",
        default="tcp://127.0.0.1:9559",
        metavar="URL",
        help="the NAOqi URL to serve on, the one a bridge's --naoqi names (default %(default)s)",
    )
    renamed(parser, "--listen", "--naoqi URL", "a mock robot serves NAOqi, not Zenoh")
    parser.add_argument(
        "--reality",
        default=DEFAULT,
        metavar="FILE|NAME",
        help=f"the robot and floor: a reality file or one of {', '.join(shipped())} "
        "(default %(default)s)",
    )
    parser.add_argument("--seed", type=int, help="seed of the mass errors and noise (the file's)")
    parser.add_argument("--scenario", metavar="FILE", help="scenario JSON replacing the profile's")
    parser.add_argument(
        "--joint-noise",
        type=float,
        help="encoder noise, rad std (default: the reality's)",
    )
    parser.add_argument(
        "--imu-noise",
        type=float,
        help="IMU angle noise, rad std (default: the reality's)",
    )
    parser.add_argument(
        "--as-nao",
        action="store_true",
        help="answer as a NAO does (no Dualsim/Robot mark): for tests of a NAO's path",
    )
    parser.add_argument(
        "--status-every", type=float, default=600.0, help="log a status line every N s (600)"
    )
    add_exit_with_parent(parser)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("mock-robot", args.verbose)
    qi.logging.setLevel(qi.logging.INFO if args.verbose else qi.logging.WARNING)
    return exit_now(run_command(PROG, lambda: serve(args)))


def serve(args: argparse.Namespace) -> int:
    profile = reality(args.reality)
    if args.seed is not None:
        if args.seed < 0:
            raise InputError(f"--seed must be >= 0, got {args.seed}")
        profile = profile.with_seed(args.seed)
    if args.scenario:
        profile = dataclasses.replace(profile, scenario=Scenario.load(args.scenario))
    for flag, value in (("joint_noise", args.joint_noise), ("imu_noise", args.imu_noise)):
        if value is not None:
            if not 0.0 <= value <= 0.5:
                raise InputError(f"--{flag.replace('_', '-')} must be in [0, 0.5] rad")
            profile = dataclasses.replace(profile, **{flag: value})
    stop = stop_event(args.exit_with_parent)
    try:
        robot = MockRobot(profile, args.naoqi, as_nao=args.as_nao)
    except RuntimeError as exc:
        raise InputError(f"cannot listen on {args.naoqi}: {exc}") from None
    with robot:
        announce(log, "the mock robot")
        while not stop.wait(args.status_every):
            w = robot.world
            log.info("%d ticks, %d overruns, fallen: %s", w.ticks, w.overruns, w.snapshot.fallen)
    log.info("stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
