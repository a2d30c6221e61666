"""Execution outcomes from any bridge (``dualsim/robot/*/outcome/*``) into the gate.

Zenoh's callback only queues the sample with its key; one thread decodes it and writes
the store, so a slow write never holds up Zenoh and a malformed message is logged, not
fatal. An outcome is believed only for the robot and execution of the key it came on
(the key is what access control guards) and only for a ticket the gate issued
(:meth:`evolver.gate.service.Gate.record_outcome`). Once an execution's final state is
stored, the bridge is told so on ``.../outcome-ack/<execution>`` (tagged with the ticket
key): until then it keeps the outcome on disk and sends it again. Whenever a bridge comes
up (its liveliness token, including those already there when the evolver starts) its
kept outcomes are asked for, so an outcome sent while the evolver was away still
reaches the store; repeats are ignored there, and acknowledged again.
"""

from __future__ import annotations

import logging
import queue
import threading

import zenoh

from evolver.gate.service import Gate
from models.errors import InputError
from models.vocab import FINAL_EXECUTION_STATES
from models.wire.keys import ROBOT_OUTCOME, ROBOT_OUTCOME_ACK, ROBOT_TOKEN
from models.wire.robot_protocol import Outcome
from runtime.inbox import consume

log = logging.getLogger("evolver.outcomes")
CATCH_UP_TIMEOUT_S = 5.0


class OutcomeListener:
    def __init__(self, session: zenoh.Session, gate: Gate) -> None:
        self.session, self.gate = session, gate
        self._inbox: queue.Queue[tuple[str, bytes]] = queue.Queue()
        self._bridges: queue.Queue[str] = queue.Queue()
        self._stop = threading.Event()
        self._subscriber = session.declare_subscriber(
            ROBOT_OUTCOME.wildcard(),
            lambda s: self._inbox.put((str(s.key_expr), s.payload.to_bytes())),
        )
        self._tokens = session.liveliness().declare_subscriber(
            ROBOT_TOKEN.wildcard(), self._on_token, history=True
        )
        self._threads = [
            threading.Thread(
                target=consume,
                args=(self._inbox, self._stop, self._record),
                name="outcomes",
                daemon=True,
            ),
            threading.Thread(
                target=consume,
                args=(self._bridges, self._stop, self._catch_up),
                name="outcomes-catch-up",
                daemon=True,
            ),
        ]
        for thread in self._threads:
            thread.start()

    def _on_token(self, sample: zenoh.Sample) -> None:
        try:
            robot = ROBOT_TOKEN.parse(str(sample.key_expr))["robot"]
        except InputError as exc:
            log.warning("ignoring a robot token: %s", exc)
            return
        if sample.kind == zenoh.SampleKind.PUT:
            log.info("the bridge of robot %s is up", robot)
            self._bridges.put(robot)
        else:
            log.warning("the bridge of robot %s went away", robot)

    def _catch_up(self, robot: str) -> None:
        """Ask a bridge that came up for the outcomes it keeps."""
        try:
            replies = self.session.get(
                ROBOT_OUTCOME.wildcard(robot=robot), timeout=CATCH_UP_TIMEOUT_S
            )
            for reply in replies:
                if reply.ok is not None:
                    self._inbox.put((str(reply.ok.key_expr), reply.ok.payload.to_bytes()))
        except zenoh.ZError as exc:
            log.warning("could not ask %s for its outcomes: %s", robot, exc)

    def _record(self, item: tuple[str, bytes]) -> None:
        key, payload = item
        try:
            on = ROBOT_OUTCOME.parse(key)
            o = Outcome.decode(payload)
            if o.execution != on["execution"]:
                raise InputError(f"it names execution {o.execution!r} but came on {key}")
            stored = self.gate.record_outcome(o, on["robot"])
            if stored in FINAL_EXECUTION_STATES:
                ack = self.gate.acknowledgement(on["robot"], o.execution)
                self.session.put(
                    ROBOT_OUTCOME_ACK.build(robot=on["robot"], execution=o.execution),
                    ack.encode(),
                    congestion_control=zenoh.CongestionControl.BLOCK,
                )
        except InputError as exc:
            log.warning("ignoring an outcome on %s: %s", key, exc)
        except Exception:  # the store must keep serving whatever a bridge sends
            log.exception("recording an outcome failed")

    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(CATCH_UP_TIMEOUT_S + 1)
        self._tokens.undeclare()
        self._subscriber.undeclare()
