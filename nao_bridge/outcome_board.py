"""Execution outcomes on ``dualsim/robot/<name>/outcome/<execution>``.

Each is published as it is made (progress while the motion runs, then the final one,
sent with blocking congestion control so it is not dropped under load) and kept, the
last :data:`KEEP` executions, so that a store that was away can ask for them later:
a query on the key, or on ``.../outcome/*``, is answered with the latest of each.

A final outcome is also kept on disk, one file per execution in the board's folder,
written (and fsynced) before it is first sent, until the evolver acknowledges that it
stored it (:class:`models.wire.attested.OutcomeAck` on ``.../outcome-ack/<execution>``,
tagged with the ticket key, so nobody else can make the bridge forget one). Until then
it is sent again every :data:`RESEND_S`, and a restarted bridge loads and sends it again:
an outcome is neither lost with the bridge's memory nor with one dropped put.
"""

from __future__ import annotations

import collections
import logging
import threading
from pathlib import Path

import zenoh

from models.errors import InputError
from models.files import write_atomic
from models.wire.attested import OutcomeAck
from models.wire.keys import ROBOT_OUTCOME, ROBOT_OUTCOME_ACK

log = logging.getLogger("bridge")
KEEP = 100
#: How often final outcomes the evolver has not acknowledged are sent again (s).
RESEND_S = 2.0
SUFFIX = ".outcome"


class OutcomeBoard:
    def __init__(
        self, session: zenoh.Session, robot: str, key: bytes, folder: Path | None = None
    ) -> None:
        self.session, self.robot, self._key, self.folder = session, robot, key, folder
        self._lock = threading.Lock()
        self._latest: collections.OrderedDict[str, bytes] = collections.OrderedDict()
        #: Final outcomes not yet acknowledged: execution -> payload.
        self._unacked: dict[str, bytes] = {}
        self._declared: list = []
        self._closed = threading.Event()
        self._resender = threading.Thread(target=self._resend, name="outcomes", daemon=True)
        if folder is not None:
            folder.mkdir(parents=True, exist_ok=True)
            for path in sorted(folder.glob(f"*{SUFFIX}"), key=lambda p: p.stat().st_mtime):
                try:
                    payload = bytes.fromhex(path.read_text("utf-8"))
                except (OSError, ValueError) as exc:
                    log.warning("%s: an unreadable kept outcome was dropped (%s)", path, exc)
                    path.unlink(missing_ok=True)
                    continue
                self._unacked[path.name[: -len(SUFFIX)]] = payload
                self._latest[path.name[: -len(SUFFIX)]] = payload

    def start(self) -> None:
        self._declared = [
            self.session.declare_queryable(
                ROBOT_OUTCOME.wildcard(robot=self.robot), self._on_query
            ),
            self.session.declare_subscriber(
                ROBOT_OUTCOME_ACK.wildcard(robot=self.robot), self._on_ack
            ),
        ]
        self._resender.start()

    def close(self) -> None:
        self._closed.set()
        if self._resender.is_alive():
            self._resender.join(RESEND_S + 1)
        for item in reversed(self._declared):
            item.undeclare()

    def publish(self, execution: str, payload: bytes, final: bool = False) -> None:
        """Send an outcome; a final one is on disk before it is first sent."""
        if final and self.folder is not None:
            write_atomic(self.folder / f"{execution}{SUFFIX}", payload.hex())
        with self._lock:
            if final:
                self._unacked[execution] = payload
            self._latest[execution] = payload
            self._latest.move_to_end(execution)
            while len(self._latest) > KEEP:
                self._latest.popitem(last=False)
        self._put(execution, payload)

    def _put(self, execution: str, payload: bytes) -> None:
        self.session.put(
            ROBOT_OUTCOME.build(robot=self.robot, execution=execution),
            payload,
            congestion_control=zenoh.CongestionControl.BLOCK,
        )

    def _resend(self) -> None:
        while not self._closed.wait(RESEND_S):
            with self._lock:
                waiting = list(self._unacked.items())
            for execution, payload in waiting:
                try:
                    self._put(execution, payload)
                except zenoh.ZError as exc:
                    log.warning("could not send the outcome of %s again: %s", execution, exc)

    def _on_ack(self, sample: zenoh.Sample) -> None:
        """The evolver stored a final outcome: forget it (only for a tagged ack)."""
        try:
            execution = ROBOT_OUTCOME_ACK.parse(str(sample.key_expr))["execution"]
            ack = OutcomeAck.decode(sample.payload.to_bytes())
        except InputError as exc:  # a bad key or payload: nothing to forget
            log.warning("an outcome acknowledgement was ignored: %s", exc)
            return
        if not ack.proves(self._key, self.robot, execution):
            log.warning(
                "an acknowledgement of %s not tagged with the ticket key ignored", execution
            )
            return
        with self._lock:
            known = self._unacked.pop(execution, None) is not None
        if known and self.folder is not None:
            (self.folder / f"{execution}{SUFFIX}").unlink(missing_ok=True)
            log.info("the evolver stored the outcome of %s", execution)

    def _on_query(self, query: zenoh.Query) -> None:
        """Answered from the callback: a lookup in memory, it never blocks."""
        try:
            with self._lock:
                stored = list(self._latest.items())
            for execution, payload in stored:
                key = ROBOT_OUTCOME.build(robot=self.robot, execution=execution)
                if zenoh.KeyExpr(key).intersects(query.key_expr):
                    query.reply(key, payload)
        finally:
            query.drop()
