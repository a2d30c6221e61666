"""A detached tmux terminal the tests read as an operator would: what is on the screen,
keys sent to it."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

#: A watcher that ends the tmux session once its stdin reaches end of file: when the test
#: process that holds the other end ends, however it ends (tmux's server is no child of it).
WATCHER = (
    "import subprocess, sys; sys.stdin.buffer.read(); "
    "subprocess.run(['tmux', 'kill-session', '-t', sys.argv[1]], stderr=subprocess.DEVNULL)"
)


class Terminal:
    """One detached tmux session running ``command`` at 120 x 36."""

    def __init__(self, name: str, command: str, cwd: Path | None = None) -> None:
        self.name = name
        env = f"cd {cwd or Path.cwd()} && TERM=xterm-256color "
        # Without COLUMNS and LINES: Textual takes them over the terminal's own size, and
        # something in the test process's C environment sets them to 80 x 24.
        shell = f"unset COLUMNS LINES; {env}{command}; echo CONSOLE-EXITED $?; sleep 120"
        subprocess.run(
            ["tmux", "new-session", "-d", "-s", name, "-x", "120", "-y", "36", shell], check=True
        )
        self._watcher = subprocess.Popen(  # it must outlive the test process, not die with it
            [sys.executable, "-c", WATCHER, name],
            stdin=subprocess.PIPE,
            start_new_session=True,
            preexec_fn=None,
        )
        self.pid = int(self._tmux("display", "-p", "-t", name, "#{pane_pid}"))
        size = self._tmux("display", "-p", "-t", name, "#{window_width}x#{window_height}")
        assert size.strip() == "120x36", f"tmux made a {size.strip()} window"

    def _tmux(self, *args: str) -> str:
        return subprocess.run(["tmux", *args], capture_output=True, text=True, check=True).stdout

    def screen(self) -> str:
        return self._tmux("capture-pane", "-p", "-t", self.name)

    def keys(self, *keys: str) -> None:
        self._tmux("send-keys", "-t", self.name, *keys)

    def wait(self, predicate: Callable[[str], object], what: str, timeout: float = 60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = predicate(self.screen())
            if found:
                return found
            time.sleep(0.02)
        raise AssertionError(f"timed out waiting for {what}; the screen:\n{self.screen()}")

    def close(self) -> None:
        subprocess.run(["tmux", "kill-session", "-t", self.name], check=False)
        assert self._watcher.stdin is not None
        self._watcher.stdin.close()
        self._watcher.wait(10)
