"""Execution outcomes on ``dualsim/robot/<name>/outcome/<execution>``.

Each is published as it is made (progress while the motion runs, then the final one,
sent with blocking congestion control so it is not dropped under load) and kept, the
last :data:`KEEP` executions, so that a store that was away can ask for them later:
a query on the key, or on ``.../outcome/*``, is answered with the latest of each.
"""

from __future__ import annotations

import collections
import threading

import zenoh

from models.wire.keys import ROBOT_OUTCOME

KEEP = 100


class OutcomeBoard:
    def __init__(self, session: zenoh.Session, robot: str) -> None:
        self.session, self.robot = session, robot
        self._lock = threading.Lock()
        self._latest: collections.OrderedDict[str, bytes] = collections.OrderedDict()
        self._queryable: zenoh.Queryable | None = None

    def start(self) -> None:
        self._queryable = self.session.declare_queryable(
            ROBOT_OUTCOME.wildcard(robot=self.robot), self._on_query
        )

    def close(self) -> None:
        if self._queryable is not None:
            self._queryable.undeclare()

    def publish(self, execution: str, payload: bytes) -> None:
        with self._lock:
            self._latest[execution] = payload
            self._latest.move_to_end(execution)
            while len(self._latest) > KEEP:
                self._latest.popitem(last=False)
        self.session.put(
            ROBOT_OUTCOME.build(robot=self.robot, execution=execution),
            payload,
            congestion_control=zenoh.CongestionControl.BLOCK,
        )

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
