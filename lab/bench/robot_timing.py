"""``dualsim-lab bench robot``: the robot side's numbers: a NAOqi call through qi, the
state rate, an execute round trip, and e-stop to standstill, on the whole stack of
:mod:`tools.doubles.robot_stack`.

The e-stop latency runs from the moment the stop message is sent (an express put at top
priority, as the console sends it) to the first control tick at which every joint of the
mock robot is slower than ``STANDSTILL``, read from the physics itself (no sensor noise).
Each trial stops an arm swing at half speed (the sample kick moves too slowly for this)
while a joint moves faster than 0.5 rad/s, so it measures a real stop, not a robot that
was nearly still.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import qi
import qi.logging

from models.motion.keyframes import sample_kick
from models.wire.robot_protocol import Accepted
from sims.mock_robot.cli import exit_now
from tools.doubles.motions import arm_swing
from tools.doubles.robot_stack import RobotStack, wait_for
from tools.doubles.stop_timing import STANDSTILL, stop_timing

MOVING = 0.5


def _stats(values: list[float], unit: str) -> str:
    v = np.array(values)
    return (
        f"median {np.median(v):.2f} {unit}, p90 {np.percentile(v, 90):.2f}, max {v.max():.2f}"
        f" (n={len(v)})"
    )


def qi_round_trips(url: str, n: int) -> list[float]:
    session = qi.Session()
    session.connect(url)
    try:
        motion = session.service("ALMotion")
        out = []
        for _ in range(n):
            t0 = time.perf_counter()
            motion.getAngles("Body", True)
            out.append((time.perf_counter() - t0) * 1000)
        return out
    finally:
        session.close()


def state_rates(stack: RobotStack, seconds: int) -> list[float]:
    rates = []
    for _ in range(seconds):
        t0 = time.monotonic()
        time.sleep(1.0)
        rates.append(sum(1 for t in stack.state_times if t > t0) / (time.monotonic() - t0))
    return rates


def world_rates(stack: RobotStack, seconds: int) -> tuple[list[float], int]:
    """The mock world's control rate (Hz) over 1-s windows, and its overruns meanwhile."""
    assert stack.mock is not None
    world, rates = stack.mock.world, []
    overruns = world.overruns
    for _ in range(seconds):
        ticks, t0 = world.ticks, time.monotonic()
        time.sleep(1.0)
        rates.append((world.ticks - ticks) / (time.monotonic() - t0))
    return rates, world.overruns - overruns


def execute_round_trips(stack: RobotStack, n: int) -> list[float]:
    """Accepted replies (ms), each execution e-stopped at once so the next can start."""
    out = []
    for _ in range(n):
        stack.reset_robot()
        m = sample_kick()
        ticket = stack.ticket(m, 0.5)
        t0 = time.perf_counter()
        reply = stack.execute(m, 0.5, ticket)
        out.append((time.perf_counter() - t0) * 1000)
        if not isinstance(reply, Accepted):
            raise RuntimeError(f"the bridge refused: {reply.reason}")
        stack.estop("bench")
        stack.final_outcome(reply.execution)
    return out


def estop_trials(stack: RobotStack, n: int) -> tuple[list[float], list[float]]:
    assert stack.mock is not None
    world = stack.mock.world
    kills: list[float] = []
    stills: list[float] = []
    while len(stills) < n:
        stack.reset_robot()
        reply = stack.execute(arm_swing(), 0.5)
        if not isinstance(reply, Accepted):
            raise RuntimeError(f"the bridge refused: {reply.reason}")
        time.sleep(0.1 + 0.13 * len(stills) % 0.5)  # stop in different phases of the swing
        try:
            wait_for(lambda: world.fastest_joint() > MOVING, "a fast joint", 3.0)
        except TimeoutError:
            continue
        sent = time.monotonic()
        stack.estop("bench")
        stack.final_outcome(reply.execution)
        time.sleep(1.0)
        timing = stop_timing(world, sent)
        kills.append(timing.kill_ms)
        stills.append(timing.standstill_ms)
    return kills, stills


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-lab bench robot", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--trials", type=int, default=9, help="e-stop trials (default 9)")
    parser.add_argument(
        "--seconds",
        type=int,
        default=5,
        help="how long to measure the state and control rates, in 1-s windows (default 5)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    qi.logging.setLevel(qi.logging.ERROR)  # libqi logs to stdout, where the report goes
    with tempfile.TemporaryDirectory() as tmp, RobotStack(Path(tmp)) as stack:
        stack.heartbeats(True)
        print(f"qi getAngles round trip:  {_stats(qi_round_trips(stack.naoqi_url, 500), 'ms')}")
        print(f"state rate:               {_stats(state_rates(stack, args.seconds), 'Hz')}")
        rates, overruns = world_rates(stack, args.seconds)
        print(f"mock world control rate:  {_stats(rates, 'Hz')}, {overruns} overruns")
        print(f"execute round trip:       {_stats(execute_round_trips(stack, 5), 'ms')}")
        kills, stills = estop_trials(stack, args.trials)
        print(f"e-stop to killAll:        {_stats(kills, 'ms')}")
        print(
            f"e-stop to standstill:     {_stats(stills, 'ms')} "
            f"(every joint < {STANDSTILL} rad/s, from > {MOVING} rad/s)"
        )
    return exit_now(0)


if __name__ == "__main__":
    sys.exit(main())
