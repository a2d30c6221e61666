"""``dualsim-bridge``: the only door to the robot, between Zenoh and NAOqi.

``dualsim-bridge --naoqi tcp://127.0.0.1:9559 --robot mock1 --target mock --ticket-key
evolver.key`` drives the mock robot; a NAO 2.8+ wants ``--naoqi tcps://<ip>:9503
--naoqi-user nao --naoqi-token-file FILE``. Used ticket nonces are kept in
``<state-dir>/<robot>.nonces.json`` (the key's folder unless ``--state-dir``), so a
restarted bridge cannot honour a ticket twice; the execution under way is kept in
``<robot>.running.json`` there, so one cut short by a killed bridge is reported as
aborted when it restarts, final outcomes in ``<robot>.outcomes/`` until the evolver
acknowledges them, and every fall it saw in ``<robot>.falls``: executions are
refused while a joint is hotter than ``--max-joint-temperature`` or after
``--max-falls-per-hour`` falls in the last hour. A latched e-stop is kept in
``<robot>.estop`` until a console resets it. ``--target`` is checked against the robot
itself (the mock robot answers as the mock, a NAO as a NAO): a bridge whose robot
disagrees stops with an error, as does one started for a robot another bridge serves.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import qi.logging
import zenoh

from models.errors import InputError
from models.gate.tickets import load_key
from models.robot.identity import WrongRobot
from models.vocab import TARGETS
from models.wire.keys import ROBOT_TOKEN
from nao_bridge.bridge import Bridge
from nao_bridge.config import BridgeConfig
from nao_bridge.health import HealthLimits
from nao_bridge.naoqi import Credentials, NaoqiLink
from nao_bridge.player import PlayConfig
from nao_bridge.presence import refuse_if_served
from runtime.certified import certified
from runtime.cli import run_command
from runtime.logs import exit_now, setup_logging
from runtime.process import add_exit_with_parent, stop_event
from runtime.sockets import announce
from runtime.zenoh_cli import add_zenoh_arguments, zenoh_options

PROG = "dualsim-bridge"

log = logging.getLogger("bridge")
#: How often the main loop looks at the robot's answer to what it is (s).
WATCH_S = 0.2

#: (flag, attribute, lowest, highest) for every numeric setting.
RANGES = (
    ("--max-speed", "max_speed", 0.01, 1.0),
    ("--posture-max-speed", "posture_max_speed", 0.01, 1.0),
    ("--max-joint-speed", "max_joint_speed", 0.05, 1.0),
    ("--heartbeat-timeout", "heartbeat_timeout", 0.1, 10.0),
    ("--state-hz", "state_hz", 50.0, 500.0),
    ("--max-episode", "max_episode", 0.1, 60.0),
    ("--lead", "lead", 0.02, 0.5),
    ("--fall-tilt", "fall_tilt", 5.0, 90.0),
    ("--max-joint-temperature", "max_joint_temperature", 20.0, 100.0),
    ("--max-falls-per-hour", "max_falls_per_hour", 1, 1000),
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="dualsim-bridge",
        description="Publish a NAO's state on Zenoh and execute ticketed motions on it, "
        "slowed down and under the operator's dead-man.",
    )
    p.add_argument(
        "--naoqi",
        default="tcp://127.0.0.1:9559",
        metavar="URL",
        help="the robot's NAOqi URL (%(default)s; a mock robot's --naoqi)",
    )
    p.add_argument("--robot", required=True, help="robot name in the key space")
    p.add_argument("--target", choices=TARGETS, required=True, help="what this robot is")
    p.add_argument("--ticket-key", required=True, metavar="FILE", help="ticket key (hex)")
    p.add_argument(
        "--state-dir",
        metavar="DIR",
        help="where used nonces and the running execution are kept (the key's folder)",
    )
    p.add_argument("--naoqi-user", help="user for an authenticated NAOqi (2.8+)")
    p.add_argument("--naoqi-token-file", metavar="FILE", help="file holding that user's token")
    p.add_argument("--max-speed", type=float, default=0.5, help="highest speed factor (0.5)")
    p.add_argument(
        "--posture-max-speed",
        type=float,
        default=0.5,
        help="fastest operator posture command, fraction of the joints' maximum speed (0.5)",
    )
    p.add_argument(
        "--max-joint-speed",
        type=float,
        default=1.0,
        help="fraction of each joint's NAO speed limit a motion may reach (1.0)",
    )
    p.add_argument(
        "--heartbeat-timeout",
        type=float,
        default=1.0,
        help="abort when the operator heartbeat is silent this long, s (1.0)",
    )
    p.add_argument(
        "--on-stop",
        choices=("hold", "relax"),
        default="hold",
        help="after an e-stop or abort: hold the pose stiff, or relax (hold)",
    )
    p.add_argument("--state-hz", type=float, default=100.0, help="state messages per second (100)")
    p.add_argument(
        "--max-episode",
        type=float,
        default=5.0,
        help="the longest motion time a ticket may play, s (5: the paper's T); the robot "
        "plays what the ticket names: the gate's motion time and settle at its speed",
    )
    p.add_argument(
        "--lead",
        type=float,
        default=PlayConfig.lead_s,
        help="how far ahead on the timeline each streamed pose is, s: what the robot plays "
        f"on if the bridge dies ({PlayConfig.lead_s:g})",
    )
    p.add_argument(
        "--fall-tilt", type=float, default=45.0, help="torso tilt counted as a fall, deg (45)"
    )
    p.add_argument(
        "--max-joint-temperature",
        type=float,
        default=HealthLimits.max_temperature_c,
        help="refuse executions while a joint's motor is hotter, deg C "
        f"({HealthLimits.max_temperature_c:g}, estimated: below the motors' 85)",
    )
    p.add_argument(
        "--max-falls-per-hour",
        type=int,
        default=HealthLimits.max_falls_per_hour,
        help="refuse executions after this many falls in the last hour "
        f"({HealthLimits.max_falls_per_hour})",
    )
    add_exit_with_parent(p)
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    add_zenoh_arguments(p)
    return p


def configure(args: argparse.Namespace) -> tuple[BridgeConfig, Credentials | None]:
    for flag, attr, lo, hi in RANGES:
        value = getattr(args, attr)
        if not lo <= value <= hi:
            raise InputError(f"{flag} must be in [{lo:g}, {hi:g}], got {value:g}")
    ROBOT_TOKEN.build(robot=args.robot)  # a name that is one key chunk
    bundle = certified(zenoh_options(args))
    if bundle is not None and (bundle.role, bundle.robot) != ("bridge", args.robot):
        raise InputError(
            f"the Zenoh config is the bundle of {bundle.name}, not of the bridge of {args.robot}"
        )
    key = load_key(args.ticket_key)
    state_dir = Path(args.state_dir) if args.state_dir else Path(args.ticket_key).parent
    if not state_dir.is_dir():
        raise InputError(f"--state-dir {state_dir} is not a folder")
    if bool(args.naoqi_user) != bool(args.naoqi_token_file):
        raise InputError("--naoqi-user and --naoqi-token-file go together")
    credentials = (
        Credentials.from_file(args.naoqi_user, args.naoqi_token_file) if args.naoqi_user else None
    )
    config = BridgeConfig(
        robot=args.robot,
        target=args.target,
        key=key,
        nonces=state_dir / f"{args.robot}.nonces.json",
        journal=state_dir / f"{args.robot}.running.json",
        falls=state_dir / f"{args.robot}.falls",
        outbox=state_dir / f"{args.robot}.outcomes",
        latch=state_dir / f"{args.robot}.estop",
        health=HealthLimits(args.max_joint_temperature, args.max_falls_per_hour),
        max_speed=args.max_speed,
        posture_max_speed=args.posture_max_speed,
        joint_speed_fraction=args.max_joint_speed,
        heartbeat_timeout_s=args.heartbeat_timeout,
        state_hz=args.state_hz,
        max_episode_s=args.max_episode,
        fall_tilt_deg=args.fall_tilt,
        play=PlayConfig(
            lead_s=args.lead,
            relax_on_stop=args.on_stop == "relax",
        ),
    )
    return config, credentials


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("bridge", args.verbose)
    qi.logging.setLevel(qi.logging.INFO if args.verbose else qi.logging.WARNING)
    return exit_now(run_command(PROG, lambda: serve(args)))


def serve(args: argparse.Namespace) -> int:
    """Serve until stopped; refuse to start for a robot another bridge serves, and stop
    (exit 2) once the robot on ``--naoqi`` answers that it is not ``--target``."""
    config, credentials = configure(args)
    zconfig = zenoh_options(args).apply(zenoh.Config)
    stop = stop_event(args.exit_with_parent)
    link = NaoqiLink(args.naoqi, credentials, target=config.target)
    with zenoh.open(zconfig) as session:
        refuse_if_served(session, config.robot)
        announce(log, f"bridge of {config.robot}")
        link.start()
        try:
            bridge = Bridge(session, link, config)
            bridge.start()
            try:
                while not stop.wait(WATCH_S) and not link.refused.is_set():
                    pass
            finally:
                bridge.close()
        finally:
            link.close()
            log.info("stopped")
    if link.refused.is_set():
        raise WrongRobot(link.refused_why)
    return 0


if __name__ == "__main__":
    sys.exit(main())
