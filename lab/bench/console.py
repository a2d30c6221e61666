"""``dualsim-lab bench console``: how fast the console answers a key while evolution keeps
both cores busy, against the same console with nothing running, side by side in one run.

Each console runs in a real terminal (tmux, 120 x 36) and is read off the screen as an
operator would: a key switches between the Gate view and the Robot view, and the time is
from the key to the other view on screen. First the console alone (no evolver, no
bridge), then ``dualsim-tui --demo`` once its Gate view lists a candidate. The ratio of
the medians is the figure; the load average is printed beside it.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from runtime.cli import run_command
from runtime.zenoh_cli import free_endpoint

PROG = "dualsim-lab bench console"
BIN = Path(sys.executable).parent
ROW = re.compile(r"^ ?c\d{4}-[0-9a-f]{8}\s", re.M)


class Tmux:
    """One detached tmux session running ``command``; ended when closed."""

    def __init__(self, name: str, command: str) -> None:
        self.name = name
        shell = f"unset COLUMNS LINES; TERM=xterm-256color {command}"
        subprocess.run(
            ["tmux", "new-session", "-d", "-s", name, "-x", "120", "-y", "36", shell], check=True
        )

    def screen(self) -> str:
        done = subprocess.run(
            ["tmux", "capture-pane", "-p", "-t", self.name], capture_output=True, text=True
        )
        return done.stdout

    def key(self, key: str) -> None:
        subprocess.run(["tmux", "send-keys", "-t", self.name, key], check=True)

    def wait(self, seen: Callable[[str], object], what: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not seen(self.screen()):
            if time.monotonic() > deadline:
                raise RuntimeError(f"timed out after {timeout:g} s waiting for {what}")
            time.sleep(0.01)

    def close(self) -> None:
        self.key("q")
        time.sleep(2)
        subprocess.run(["tmux", "kill-session", "-t", self.name], stderr=subprocess.DEVNULL)


def switch_times(t: Tmux, n: int) -> list[float]:
    """Seconds from a view key to that view on screen, ``n`` times, alternating."""
    views = (("2", lambda s: "candidate" in s and "fitness" in s), ("3", lambda s: "Robot" in s))
    out = []
    for i in range(n):
        key, seen = views[i % 2]
        pressed = time.monotonic()
        t.key(key)
        t.wait(seen, f"view {key}", 30)
        out.append(time.monotonic() - pressed)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("--switches", type=int, default=20, help="view switches per console (20)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    def body() -> int:
        if shutil.which("tmux") is None:
            raise RuntimeError("needs tmux")
        tag = f"bench-console-{os.getpid()}"
        alone = Tmux(f"{tag}-alone", f"{BIN / 'dualsim-tui'} -e {free_endpoint()}")
        try:
            alone.wait(lambda s: "no evolver" in s, "the console", 60)
            idle = switch_times(alone, args.switches)
        finally:
            alone.close()
        folder = tempfile.mkdtemp(prefix="dualsim-bench-console-")
        demo = Tmux(f"{tag}-demo", f"{BIN / 'dualsim-tui'} --demo --demo-dir {folder}")
        try:
            demo.key("2")
            demo.wait(lambda s: ROW.search(s), "a candidate in the Gate view", 300)
            busy = switch_times(demo, args.switches)
            load = os.getloadavg()[0]
        finally:
            demo.close()
        for name, times in (("console alone", idle), ("demo running", busy)):
            print(
                f"{name:<14} key to screen: median {1000 * statistics.median(times):.0f} ms, "
                f"max {1000 * max(times):.0f} ms (n={len(times)})"
            )
        ratio = statistics.median(busy) / statistics.median(idle)
        print(f"demo / alone: {ratio:.2f}x the median, load average {load:.1f} on {os.cpu_count()}")
        return 0

    return run_command(PROG, body, (RuntimeError,))


if __name__ == "__main__":
    raise SystemExit(main())
