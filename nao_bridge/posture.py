"""Operator posture commands (``dualsim/robot/<name>/posture``): wake, rest, or go to a
NAOqi posture — from the floor too, which is how a fallen robot stands up again.

Only with an operator holding the dead-man, never during an execution or another posture
command, never while NAOqi is unreachable, and no faster than the bridge's posture
maximum; every command is logged with its operator. An e-stop stops a posture move as it
stops a motion (``killAll``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from models.wire.codec import MessageError
from models.wire.posture import PostureDone, PostureRequest
from models.wire.robot_protocol import Refused
from nao_bridge.naoqi import LinkDown, NaoqiError, NaoqiLink
from nao_bridge.safety import Refusal

log = logging.getLogger("bridge")


class PostureDesk:
    """``handle(payload)`` for the posture queryable. ``admit`` raises :class:`Refusal`
    unless the robot may take a posture command now and, if it may, marks it busy until
    ``release``."""

    def __init__(
        self,
        link: NaoqiLink,
        robot: str,
        max_speed: float,
        admit: Callable[[], None],
        release: Callable[[], None],
    ) -> None:
        self.link, self.robot, self.max_speed = link, robot, max_speed
        self._admit, self._release = admit, release

    def handle(self, payload: bytes | None) -> tuple[bool, bytes]:
        """(done?, reply payload) for one posture query; never raises."""
        try:
            request = self._checked(payload)
        except Refusal as refusal:
            log.warning("refused a posture command (%s): %s", refusal.code, refusal.reason)
            return False, Refused(refusal.code, refusal.reason).encode()
        try:
            who = request.operator or "an operator"
            log.info("%s: %s on %s", who, request.describe(), self.robot)
            reached = self._do(request)
            now = str(self.link.call(lambda s: s.posture.getPosture()))
        except LinkDown as exc:
            return False, Refused("disconnected", str(exc)).encode()
        except NaoqiError as exc:
            return False, Refused("internal", f"NAOqi refused: {exc}").encode()
        except Exception as exc:  # a bug must not end the bridge
            log.exception("posture command failed")
            return False, Refused("internal", f"{type(exc).__name__}: {exc}").encode()
        finally:
            self._release()
        log.info("%s: %s (now %s)", request.describe(), "done" if reached else "not reached", now)
        done = PostureDone(self.robot, request.command, request.posture, reached, now)
        return True, done.encode()

    def _checked(self, payload: bytes | None) -> PostureRequest:
        try:
            request = PostureRequest.decode(payload)
        except MessageError as exc:
            raise Refusal("malformed", str(exc)) from None
        if request.speed > self.max_speed:
            top = self.max_speed
            raise Refusal("speed", f"posture speed {request.speed:g} is above the bridge's {top:g}")
        self._admit()
        return request

    def _do(self, r: PostureRequest) -> bool:
        if r.command == "wake":
            self.link.call(lambda s: s.motion.wakeUp())
            return True
        if r.command == "rest":
            self.link.call(lambda s: s.motion.rest())
            return True
        return bool(self.link.call(lambda s: s.posture.goToPosture(r.posture, r.speed)))
