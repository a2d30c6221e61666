"""Operator posture commands (``dualsim/robot/<name>/posture``): wake, rest, or go to a
NAOqi posture — from the floor too, which is how a fallen robot stands up again.

A posture command moves the robot, so it is ticketed like an execution: a ticket signed
with the evolver's key for this robot, this command and posture and this speed, short
lived, used once (its nonce is claimed after every other check, before anything moves).
Only with an operator holding the dead-man, no e-stop latched, never during an execution
or another posture command, never while NAOqi is unreachable, and no faster than the
bridge's posture maximum: ``wake`` stiffens the robot where it stands (nothing moves),
``rest`` goes to Crouch at the request's speed, then relaxes. An e-stop or the operator
letting go of the dead-man stops a posture move part way (``killAll``, sent again until
the NAOqi call has ended, so a move it starts late is stopped too).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

from models.gate.tickets import PostureTicket, TicketError, verify_posture
from models.wire.codec import MessageError
from models.wire.posture import PostureDone, PostureRequest
from models.wire.robot_protocol import Refused
from nao_bridge.config import BridgeConfig
from nao_bridge.naoqi import LinkDown, NaoqiError, NaoqiLink
from nao_bridge.safety import Refusal

log = logging.getLogger("bridge")
#: How often a posture move under way looks at the e-stop and the dead-man (s).
WATCH_S = 0.02
#: How long a stopped posture call may take to end, the stop sent again meanwhile (s).
STOP_WAIT_S = 3.0
#: Wake: how long the stiffness takes to reach 1 (s), the joints held where they are.
WAKE_S = 1.0


class PostureDesk:
    """``handle(payload)`` for the posture queryable. ``admit(ticket)`` raises
    :class:`Refusal` unless the robot may take a posture command now and, if it may,
    uses the ticket up and marks the robot busy until ``release``; ``stop()`` says why a
    move under way must stop (None: it may go on)."""

    def __init__(
        self,
        link: NaoqiLink,
        config: BridgeConfig,
        admit: Callable[[PostureTicket], None],
        release: Callable[[], None],
        stop: Callable[[], Refusal | None],
    ) -> None:
        self.link, self.config = link, config
        self._admit, self._release, self._stop = admit, release, stop

    def handle(self, payload: bytes | None) -> tuple[bool, bytes]:
        """(done?, reply payload) for one posture query; never raises."""
        try:
            request = self._checked(payload)
        except Refusal as refusal:
            log.warning("refused a posture command (%s): %s", refusal.code, refusal.reason)
            return False, Refused(refusal.code, refusal.reason).encode()
        except Exception as exc:  # nothing has moved: say so and keep serving
            log.exception("posture command failed")
            return False, Refused("internal", f"{type(exc).__name__}: {exc}").encode()
        try:
            who = request.operator or "an operator"
            log.info("%s: %s on %s", who, request.describe(), self.config.robot)
            reached = self._do(request)
            now = str(self.link.call(lambda s: s.posture.getPosture()))
        except Refusal as refusal:
            log.warning("%s stopped: %s", request.describe(), refusal.reason)
            return False, Refused(refusal.code, refusal.reason).encode()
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
        done = PostureDone(self.config.robot, request.command, request.posture, reached, now)
        return True, done.encode()

    def _checked(self, payload: bytes | None) -> PostureRequest:
        """The request, once its ticket verified and the robot was admitted."""
        cfg = self.config
        try:
            r = PostureRequest.decode(payload)
        except MessageError as exc:
            raise Refusal("malformed", str(exc)) from None
        if r.speed > cfg.posture_max_speed:
            top = cfg.posture_max_speed
            raise Refusal("speed", f"posture speed {r.speed:g} is above the bridge's {top:g}")
        if r.ticket is None:
            raise Refusal("ticket", "a posture command needs a ticket from the evolver")
        try:
            verify_posture(cfg.key, r.ticket, cfg.robot, cfg.target, r.command, r.posture, r.speed)
        except TicketError as exc:
            raise Refusal("ticket", str(exc)) from None
        self._admit(r.ticket)
        return r

    def _do(self, r: PostureRequest) -> bool:
        if r.command == "wake":
            angles = self.link.call(lambda s: s.motion.getAngles("Body", True))
            self._watched(  # the commands to where the joints are, before they stiffen
                lambda s: s.motion.angleInterpolationWithSpeed("Body", angles, r.speed, _async=True)
            )
            self._watched(
                lambda s: s.motion.stiffnessInterpolation("Body", 1.0, WAKE_S, _async=True)
            )
            return True
        name = "Crouch" if r.command == "rest" else r.posture
        reached = bool(self._watched(lambda s: s.posture.goToPosture(name, r.speed, _async=True)))
        if r.command == "rest" and reached:
            self.link.call(lambda s: s.motion.setStiffnesses("Body", 0.0))
        return reached

    def _watched(self, start: Callable[[Any], Any]) -> Any:
        """Run one blocking NAOqi call, stopping the robot on an e-stop or when the
        dead-man is let go."""
        stop = self._stop()
        if stop is not None:
            raise Refusal(stop.code, f"stopped before it began: {stop.reason}")
        call = self.link.call(start)
        while True:
            finished = call.isFinished()  # before the check: a stop that ended it is seen
            stop = self._stop()
            if stop is not None:
                self._halt(call)
                raise Refusal(stop.code, f"stopped part way: {stop.reason}")
            if finished:
                break
            time.sleep(WATCH_S)
        self.link.check(call)
        return call.value()

    def _halt(self, call: Any) -> None:
        """killAll and stopMove until the call has ended (or ``STOP_WAIT_S`` passed)."""
        deadline = time.monotonic() + STOP_WAIT_S
        while True:
            self.link.call(lambda s: s.motion.killAll())
            self.link.call(lambda s: s.posture.stopMove())
            if call.isFinished() or time.monotonic() > deadline:
                break
            time.sleep(WATCH_S)
        if not call.isFinished():
            log.warning("the posture call had not ended %g s after the stop", STOP_WAIT_S)
