"""Hold-to-run, the console's enabling device (ISO 10218): on a target that needs it, the
operator heartbeat goes out only while a person shows they are there.

The choice: **a held key's auto-repeats**, each one a confirmation that counts for
:data:`PRESENCE_WINDOW_S`. A terminal sends no key-up, only the first press and then
repeats after the keyboard's repeat delay (250-660 ms on common set-ups, X11's default
being the longest), at 2-30 repeats a second. A window of 1 s outlasts the longest
common delay, so a steady hold never lapses, and letting go is noticed within 1 s; the
bridge's dead-man then aborts the motion one heartbeat timeout later. (``--hold-window``
widens it for a link that delays keys in bursts, as a slow ssh does.) A confirmation
"at least every N s" would need a window of many seconds to be bearable and would let
a robot run on for all of them after the person has gone; the hold costs the operator
nothing but keeping a finger down, and tapping the key at least once a second works
too (on a terminal whose repeat is turned off). The key is not space, the e-stop; and
the confirmations are counted as the console handles the keys, so a console too stalled
to handle them lets go as well.

Like an enabling device, once released it stays released: a hold that lapsed during a
motion does not resume when the key comes back (the heartbeat would restart before the
bridge noticed the gap); the operator starts the motion again.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from models.vocab import Target

#: A confirmation (a key press or one of its auto-repeats) counts for this long (s).
PRESENCE_WINDOW_S = 1.0
#: The key the operator holds (bound in :mod:`tui.app`; said on screen).
PRESENCE_KEY = "h"
#: How long a motion waits for the operator to start holding before it is not sent (s).
START_WAIT_S = 10.0


def needs_presence(target: str, hold_on_mock: bool) -> bool:
    """A real NAO always needs a person holding; a mock only when asked (the demo runs
    on one key press, the console-alive dead-man is said on screen)."""
    return target != Target.MOCK or hold_on_mock


class Presence:
    """The operator's confirmations and whether the latest is recent enough."""

    def __init__(
        self, window_s: float = PRESENCE_WINDOW_S, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.window_s, self._clock = window_s, clock
        self._at: float | None = None
        self._cond = threading.Condition()

    def confirm(self) -> None:
        """The presence key was pressed, or repeated by the terminal."""
        with self._cond:
            self._at = self._clock()
            self._cond.notify_all()

    def present(self) -> bool:
        at = self._at
        return at is not None and self._clock() - at <= self.window_s

    def wait(self, timeout: float) -> bool:
        """Wait (a thread) until someone confirms; True if they are present."""
        with self._cond:
            return self._cond.wait_for(self.present, timeout)


@dataclass(frozen=True)
class Deadman:
    """What holds the target robot's dead-man, as the Robot view shows it."""

    #: Hold-to-run: the robot moves only while the operator holds the presence key;
    #: else the heartbeat flows while the console runs (a mock's default).
    presence: bool
    present: bool = False  # the key is held now
    waiting: bool = False  # a motion waits for the key to be held before it is sent
